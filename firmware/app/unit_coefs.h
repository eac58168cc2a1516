// The integer units the probes (app.cpp) and the framed telemetry (frames.cpp) report in: one
// coefficient c = m 2^-shift per conversion, x * c rounded to nearest (|c| < 1). Q1.31 pu -> uA,
// Q1.31 pu -> mV, Q15.16 rad/s -> mrad/s, R_hat (Q1.31 of V_base / I_base) -> mohm, L_hat / L_motor
// (Q3.29) -> nH. Built at compile time (double).
#pragma once

#include "control/feedforward.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::app {

namespace unit_detail {
inline constexpr ctl::CoefBuild kPuToMicroamp = ctl::make_coef(pu::kIBase_A * 1e6 / 2147483648.0);
inline constexpr ctl::CoefBuild kPuToMillivolt = ctl::make_coef(pu::kVBase_V * 1e3 / 2147483648.0);
inline constexpr ctl::CoefBuild kQ16ToMilli = ctl::make_coef(1000.0 / 65536.0);
inline constexpr ctl::CoefBuild kPuOhmToMilliohm = ctl::make_coef(pu::kVBase_V / pu::kIBase_A * 1e3 / 2147483648.0);
inline constexpr ctl::CoefBuild kQ29ToNanohenry = ctl::make_coef(motor::L_H * 1e9 / 536870912.0);
static_assert(kPuToMicroamp.ok && kPuToMillivolt.ok && kQ16ToMilli.ok && kPuOhmToMilliohm.ok && kQ29ToNanohenry.ok,
              "probe and telemetry unit coefficients fit");
}  // namespace unit_detail

inline constexpr ctl::Coef kPuToMicroamp = unit_detail::kPuToMicroamp.c;
inline constexpr ctl::Coef kPuToMillivolt = unit_detail::kPuToMillivolt.c;
inline constexpr ctl::Coef kQ16ToMilli = unit_detail::kQ16ToMilli.c;
inline constexpr ctl::Coef kPuOhmToMilliohm = unit_detail::kPuOhmToMilliohm.c;
inline constexpr ctl::Coef kQ29ToNanohenry = unit_detail::kQ29ToNanohenry.c;

}  // namespace hinf::app
