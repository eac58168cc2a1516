// Motor files (config/motors/*.toml): the one loader, used by the emulator, the gain tool and
// the firmware's header generator (schema: config/schemas.h).
#pragma once

#include <string>

namespace hinf::config {

// KT_NmPerA when the file gives none (surface PMSM, Ld = Lq; the paper gives no value).
inline constexpr const char kKtDefault[] = "1.5 * pole_pairs * phi_Wb";

struct Motor {
  std::string file;
  std::string name;
  double R_ohm = 0, L_H = 0, phi_Wb = 0, F_Nms = 0, J_kgm2 = 0, KT_NmPerA = 0;
  int pole_pairs = 1;
  bool KT_defaulted = false;  // KT_NmPerA = kKtDefault
};

// Throws ConfigError naming file, line and key.
Motor load_motor(const std::string& path);

}  // namespace hinf::config
