#include "config/motor.h"

#include "config/reader.h"
#include "config/schemas.h"

namespace hinf::config {

Motor load_motor(const std::string& path) {
  const Document doc(path, motor_schema());
  const Table s = doc.table("motor");
  Motor m;
  m.file = path;
  m.name = s.text("name");
  m.R_ohm = s.number("R_ohm");
  m.L_H = s.number("L_H");
  m.phi_Wb = s.number("phi_Wb");
  m.pole_pairs = static_cast<int>(s.integer("pole_pairs"));
  m.F_Nms = s.number("F_Nms");
  m.J_kgm2 = s.number("J_kgm2");
  m.KT_defaulted = !s.has("KT_NmPerA");
  m.KT_NmPerA = m.KT_defaulted ? 1.5 * m.pole_pairs * m.phi_Wb : s.number("KT_NmPerA");  // kKtDefault
  return m;
}

}  // namespace hinf::config
