// The scenario's per-period inputs to the emulator (Emulator::inputs): load torque, motor
// parameter variations and the measurement perturbation (33)/(34).
#pragma once

#include "sim/config.h"
#include "sim/emulator.h"

namespace hinf::sim {

class ScenarioInputs {
 public:
  ScenarioInputs(const Scenario& sc, double Ts_s);
  // Inputs of the period starting at t_s (called once per period, in time order).
  PeriodInputs operator()(double t_s);

 private:
  PeriodInputs exact(double t_s) const;
  PeriodInputs gate_perturbation(PeriodInputs in);

  const Scenario& sc_;
  bool has_step_;
  double knot_dt_s_;
  double t0_ = -1, t1_ = -1;  // the knots around the present period
  PeriodInputs a_, b_;
  bool controlling_ = false;  // the firmware has enabled the bridge at least once
};

}  // namespace hinf::sim
