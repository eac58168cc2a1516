// Run-time table image and motor range check (image.h).
#include "image.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "control/gain_table.h"
#include "util/crc32.h"

namespace hinf::gains {

ctl::FeedforwardParams firmware_params(const Motor& m, const hinf::config::Board& b) {
  const double counts = static_cast<double>(1 << b.adc_bits);
  const double a_per_count = b.adc_vref_V / b.adc_full_scale() / (b.amp_gain * b.shunt_ohm);
  const double v_per_count = b.adc_vref_V / b.adc_full_scale() / b.bus_divider;
  return ctl::FeedforwardParams{m.R_ohm, m.L_H, m.phi_Wb, m.F_Nms, m.J_kgm2, m.KT_NmPerA, m.pole_pairs,
                                counts * a_per_count, counts * v_per_count};
}

namespace {

double& field(Motor& m, const std::string& p) {
  if (p == "R_ohm") return m.R_ohm;
  if (p == "L_H") return m.L_H;
  if (p == "phi_Wb") return m.phi_Wb;
  if (p == "J_kgm2") return m.J_kgm2;
  if (p == "F_Nms") return m.F_Nms;
  return m.KT_NmPerA;
}
const char* unit(const std::string& p) {
  if (p == "R_ohm") return "ohm";
  if (p == "L_H") return "H";
  if (p == "phi_Wb") return "Wb";
  if (p == "J_kgm2") return "kg m^2";
  if (p == "F_Nms") return "N m s";
  return "N m / A";
}
bool fits(const Motor& m, const hinf::config::Board& b) { return ctl::motor_fit(firmware_params(m, b), b.f_pwm_Hz).ok; }

}  // namespace

std::string motor_range_error(const Motor& m, const hinf::config::Board& b) {
  const ctl::MotorFit f = ctl::motor_fit(firmware_params(m, b), b.f_pwm_Hz);
  if (f.ok) return "";
  std::ostringstream o;
  o.precision(4);
  const std::string p = f.param;
  const bool single = p == "R_ohm" || p == "L_H" || p == "phi_Wb" || p == "J_kgm2" || p == "F_Nms" || p == "KT_NmPerA";
  if (!single) {
    o << "motor '" << m.name << "' (" << m.file << ") does not fit the firmware's fixed-point paths: " << f.why << " (" << p << ")";
    return o.str();
  }
  // the range of that constant with the others fixed (KT follows phi when it was defaulted):
  // 2400 log-spaced values over 1e-6 .. 1e6 of the motor's own value
  Motor t = m;
  const double v0 = field(t, p);
  double lo = 0, hi = 0;
  bool any = false;
  for (int k = 0; k <= 2400; ++k) {
    const double v = (v0 > 0 ? v0 : 1.0) * std::pow(10.0, -6.0 + 12.0 * k / 2400.0);
    field(t, p) = v;
    if (m.KT_defaulted && p == "phi_Wb") t.KT_NmPerA = 1.5 * t.pole_pairs * v;
    if (fits(t, b)) {
      if (!any) lo = v;
      hi = v;
      any = true;
    }
  }
  o << p << " = " << v0 << " " << unit(p) << " of motor '" << m.name << "' (" << m.file << ") is out of range: " << f.why;
  if (any) {
    o << "; the firmware's fixed-point paths hold " << p << " in [" << lo << ", " << hi << "] " << unit(p)
      << " with this motor's other constants (board '" << b.name << "')";
  } else {
    o << "; no value of " << p << " fits with this motor's other constants (board '" << b.name << "')";
  }
  return o.str();
}

std::string adapt_range_error(const Design& d, const hinf::config::Board& b) {
  if (!d.adapt.present) return "";
  double r_max = 0.0, inj_Hz = 0.0;
  for (const auto& [k, v] : d.adapt.constants) {
    if (k == "r_max") r_max = v;
    if (k == "r_inj_Hz") inj_Hz = v;
  }
  // the injection is a table over whole PWM periods (control/adapt_law.cpp kInj)
  const double n_inj = b.f_pwm_Hz / inj_Hz;
  if (!(inj_Hz > 0.0) || n_inj != std::round(n_inj) || n_inj < 8.0 || n_inj > 400.0) {
    std::ostringstream o;
    o << "design '" << d.name << "' (" << d.file << "): [adapt] r_inj_Hz = " << inj_Hz << " must divide the board's PWM frequency "
      << b.f_pwm_Hz << " Hz into 8 .. 400 whole periods (the law's injection table; board '" << b.name << "')";
    return o.str();
  }
  const ctl::FeedforwardParams f = firmware_params(d.motor, b);
  // the law's R_hat clamp r_max R in Q1.31 of V_base / I_base (control/adapt_law.cpp)
  const double r_hi_ohm = 0.99 * f.v_base_V / f.i_base_A;
  if (r_max * d.motor.R_ohm < r_hi_ohm) return "";
  std::ostringstream o;
  o.precision(4);
  o << "R_ohm = " << d.motor.R_ohm << " ohm of motor '" << d.motor.name << "' (" << d.motor.file
    << ") is out of range for design '" << d.name << "': its R estimate's clamp [adapt] r_max = " << r_max
    << " times R must stay below 0.99 V_base / I_base = " << r_hi_ohm << " ohm; the firmware's fixed-point paths hold R_ohm below "
    << r_hi_ohm / r_max << " ohm with this r_max (board '" << b.name << "')";
  return o.str();
}

namespace {
struct Writer {
  std::vector<std::uint8_t> b;
  void u8(std::uint8_t v) { b.push_back(v); }
  void u16(std::uint16_t v) { u8(static_cast<std::uint8_t>(v)), u8(static_cast<std::uint8_t>(v >> 8)); }
  void u32(std::uint32_t v) { u16(static_cast<std::uint16_t>(v)), u16(static_cast<std::uint16_t>(v >> 16)); }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void name(const std::string& s, std::size_t n) {
    for (std::size_t k = 0; k < n; ++k) u8(k < s.size() && k + 1 < n ? static_cast<std::uint8_t>(s[k]) : 0U);
  }
  void coef(ctl::Coef c) { i32(c.m), u32(c.shift); }
};
std::uint32_t scaled(double v, double unit) {
  const double x = std::round(v / unit);
  return x < 0 ? 0U : (x > 4294967295.0 ? 4294967295U : static_cast<std::uint32_t>(x));
}
}  // namespace

std::vector<std::uint8_t> write_image(const TableSpec& t, const Quantised& q, const Motor& m, const hinf::config::Board& bd) {
  Writer w;
  // header
  w.u32(kImageMagic);
  w.u16(kImageFormatVersion);
  w.u16(kImageHeaderBytes);
  w.u32(0U);  // total bytes, patched below
  w.name(t.design_name, 32);
  w.name(m.name, 32);
  w.u32(scaled(m.R_ohm, 1e-6));      // uohm
  w.u32(scaled(m.L_H, 1e-9));        // nH
  w.u32(scaled(m.phi_Wb, 1e-9));     // nWb
  w.u32(scaled(m.J_kgm2, 1e-12));    // 1e-12 kg m^2
  w.u32(scaled(m.F_Nms, 1e-12));     // 1e-12 N m s
  w.u32(scaled(m.KT_NmPerA, 1e-6));  // uN m / A
  w.u8(static_cast<std::uint8_t>(m.pole_pairs));
  w.u8(0U), w.u8(0U), w.u8(0U);
  w.u32(static_cast<std::uint32_t>(std::lround(bd.f_pwm_Hz)));  // PWM rate the coefficients are for
  // the motor's integer coefficients (control/motor_limits.h MotorCoeffs), in struct order
  const ctl::MotorCoeffs c = ctl::motor_coeffs(firmware_params(m, bd), bd.f_pwm_Hz);
  const ctl::FeedforwardCoeffs& f = c.ff;
  for (ctl::Coef x : {f.iref_per_w, f.iref_per_dw, f.di_per_dw, f.di_per_d2w, f.v_per_i, f.v_per_w, f.v_per_wi, f.v_per_di}) w.coef(x);
  for (ctl::Coef x : {c.kp.c, c.ki_ts16.c, c.kpw.c, c.kiw_ts16.c}) w.coef(x);
  w.i32(c.predictor.m_v), w.i32(c.predictor.m_v2), w.i32(c.predictor.m_r), w.u32(c.predictor.shift);
  w.coef(c.predictor.k_a), w.coef(c.predictor.k_e);
  // the gain table: the payload exactly as control/gain_table.h serialises it for its CRC, then its CRC
  const std::size_t np = q.grid_mantissa.size(), ne = q.shift.size();
  w.u32(ctl::kGainTableFormatVersion);
  w.u8(t.schedule);
  w.u16(static_cast<std::uint16_t>(np));
  w.u16(static_cast<std::uint16_t>(ne));
  w.u8(static_cast<std::uint8_t>(q.grid_shift));
  w.u32(q.sample_period_ns);
  w.u32(t.flags);
  for (char ch : t.design_name) w.u8(static_cast<std::uint8_t>(ch));
  w.u8(0U);
  for (std::int32_t g : q.grid_mantissa) w.i32(g);
  for (std::int8_t s : q.shift) w.u8(static_cast<std::uint8_t>(s));
  if (q.int16_storage) {
    for (std::int32_t b : q.base) w.i32(b);
    for (std::int16_t v : q.mantissa16) w.u16(static_cast<std::uint16_t>(v));
  } else {
    for (std::int32_t v : q.mantissa) w.i32(v);
  }
  w.u32(q.crc32);
  // total size, then the image CRC-32 over everything before it
  const auto total = static_cast<std::uint32_t>(w.b.size() + 4U);
  for (int k = 0; k < 4; ++k) w.b[8U + static_cast<std::size_t>(k)] = static_cast<std::uint8_t>(total >> (8 * k));
  w.u32(util::crc32(w.b.data(), w.b.size()));
  return w.b;
}

}  // namespace hinf::gains
