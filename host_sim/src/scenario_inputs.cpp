// Scenario inputs per period (see scenario_inputs.h).
#include "scenario_inputs.h"

#include <cmath>

#include "hal_host/registers.h"

namespace hinf::sim {

// The scenario inputs are smooth and slow (<= 5 Hz) unless they contain a step: then they are
// evaluated exactly every period. Smooth inputs are evaluated exactly every 8 periods (400 us
// at 20 kHz) and interpolated linearly in between: relative error <= (2 pi f 8 Ts)^2 / 8
// = 2e-5 for the 5 Hz load (32); it saves the library calls of every period.
ScenarioInputs::ScenarioInputs(const Scenario& sc, double Ts_s) : sc_(sc), knot_dt_s_(8 * Ts_s) {
  bool has_step = sc.load == LoadKind::step;
  for (const Variation& v : sc.variations) has_step = has_step || v.shape == VarShape::step;
  has_step_ = has_step;
}

PeriodInputs ScenarioInputs::exact(double t) const {
  const Scenario& sc = sc_;
  PeriodInputs in;
  in.load_Nm = load_torque_Nm(sc, t);
  in.R_scale = variation_factor(sc, VarParam::R_ohm, t);
  in.L_scale = variation_factor(sc, VarParam::L_H, t);
  in.F_scale = variation_factor(sc, VarParam::F_Nms, t);
  if (sc.perturbation == Perturbation::eq33) {
    in.w_d_A = in.w_q_A = 1e-2 * std::cos(0.1 * M_PI * t) * std::exp(-2 * t);
  } else if (sc.perturbation == Perturbation::eq34) {
    in.w_d_A = in.w_q_A = 1e-2 * std::cos(M_PI * t);
  }
  return in;
}

// The measurement perturbation (33)/(34) is the paper's disturbance of the compensator's input:
// it acts from the first time the firmware enables the bridge, i.e. after its offset
// calibration (gates off), which would otherwise learn its 10 mA as a sensor offset and keep it
// as a permanent current-measurement error (~17 rpm per 10 mA).
PeriodInputs ScenarioInputs::gate_perturbation(PeriodInputs in) {
  controlling_ = controlling_ || hal::host::regs().moe;
  if (!controlling_) in.w_d_A = in.w_q_A = 0.0;
  return in;
}

PeriodInputs ScenarioInputs::operator()(double t) {
  if (has_step_) return gate_perturbation(exact(t));
  if (!(t >= t0_ && t < t1_ - 1e-12)) {
    const bool next = std::fabs(t - t1_) < 1e-9;  // the usual case: continue from the last knot
    a_ = next ? b_ : exact(t);
    t0_ = t;
    t1_ = t + knot_dt_s_;
    b_ = exact(t1_);
  }
  const double f = (t - t0_) / knot_dt_s_;
  PeriodInputs in;
  in.load_Nm = a_.load_Nm + f * (b_.load_Nm - a_.load_Nm);
  in.R_scale = a_.R_scale + f * (b_.R_scale - a_.R_scale);
  in.L_scale = a_.L_scale + f * (b_.L_scale - a_.L_scale);
  in.F_scale = a_.F_scale + f * (b_.F_scale - a_.F_scale);
  in.w_d_A = a_.w_d_A + f * (b_.w_d_A - a_.w_d_A);
  in.w_q_A = a_.w_q_A + f * (b_.w_q_A - a_.w_q_A);
  return gate_perturbation(in);
}

}  // namespace hinf::sim
