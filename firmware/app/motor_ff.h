// The feedforward coefficients of the compiled-in motor (motor/motor_config.h) in the app's
// per-unit bases (app/scaling.h). Compile time.
#pragma once

#include "app/scaling.h"
#include "control/feedforward.h"
#include "motor/motor_config.h"

namespace hinf::app {

// The compiled-in motor in the app's bases (also the dead-time current predictor's model, app.cpp).
inline constexpr ctl::FeedforwardParams kMotorParams{motor::R_ohm, motor::L_H,          motor::phi_Wb,
                                                     motor::F_Nms, motor::J_kgm2,       motor::KT_NmPerA,
                                                     motor::pole_pairs, kIBase_A,       kVBase_V};
inline constexpr ctl::FeedforwardCoeffs kFeedforward = ctl::make_feedforward_coeffs(kMotorParams);
static_assert(kFeedforward.ok, "feedforward coefficients of this motor and board fit the formats");

}  // namespace hinf::app
