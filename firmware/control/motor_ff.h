// The compiled-in motor (motor/motor_config.h) in the firmware's per-unit bases
// (units/per_unit.h) and its feedforward coefficients. Compile time.
#pragma once

#include "control/feedforward.h"
#include "motor/motor_config.h"
#include "units/per_unit.h"

namespace hinf::ctl {

// The motor the `pi` and `robust` designs, the alignment and the dead-time current predictor use.
inline constexpr FeedforwardParams kMotorParams{motor::R_ohm,  motor::L_H,    motor::phi_Wb,
                                                motor::F_Nms,  motor::J_kgm2, motor::KT_NmPerA,
                                                motor::pole_pairs, pu::kIBase_A, pu::kVBase_V};
inline constexpr FeedforwardCoeffs kMotorFeedforward = make_feedforward_coeffs(kMotorParams);
static_assert(kMotorFeedforward.ok, "feedforward coefficients of this motor and board fit the formats");

}  // namespace hinf::ctl
