// Host only: the robust law's API (control/robust_law.h) over the double-precision reference
// (ref_law.h), linked into `hil_ref` INSTEAD of firmware/control/robust_law.cpp. Everything around
// the law is the real firmware (start sequence, modulator, dead-time compensation, limits,
// protections); only RobustLaw::step/commit and the main loop's robust_schedule are replaced.
// This object defines every external symbol of robust_law.cpp, so the linker never takes that
// member of the control library.
//
// Environment: HINF_REF_TABLE  the tool's CSV (default: this build's generated robust table)
//              HINF_REF_OPTS   design options, "key=value,..." (ref_law.cpp parse_options)
//              HINF_REF_VTRACE per RUN period the voltage the law believes it applied, in the stationary
//                              frame at the middle of its interval (CSV: the ISR's hal::time_us(),
//                              v_alpha_V, v_beta_V), to set against `hil run --inverter-record`
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "units/per_unit.h"
#include "hal/hal.h"
#include "control/robust_law.h"
#include "motor/motor_config.h"
#include "ref_law.h"

namespace hinf::ctl {
namespace {

ref::Table g_table;
ref::RefLaw g_law;
bool g_ready = false;
std::FILE* g_vtrace = nullptr;
double g_theta_step = 0, g_w_step = 0, g_id_meas = 0, g_iq_meas = 0, g_idt_d = 0, g_idt_q = 0;  // the frame angle and speed of this period's step

void setup() {
  if (g_ready) return;
  try {
    const char* t = std::getenv("HINF_REF_TABLE");
    g_table.load(t != nullptr && *t != '\0' ? t : HINF_REF_DEFAULT_TABLE);
    const ref::Options o = ref::parse_options(std::getenv("HINF_REF_OPTS"));
    const ref::Motor m{motor::R_ohm, motor::L_H, motor::phi_Wb, motor::J_kgm2, motor::F_Nms, motor::KT_NmPerA, motor::pole_pairs};
    g_law.configure(m, 1.0 / static_cast<double>(pu::kPwmPeriodsPerSecond), &g_table, o);
    if (const char* tr = std::getenv("HINF_REF_TRACE"); tr != nullptr && *tr != '\0') {
      static std::FILE* f = std::fopen(tr, "w");
      if (f == nullptr) throw std::runtime_error(std::string("HINF_REF_TRACE: cannot write ") + tr);
      const char* dec = std::getenv("HINF_REF_TRACE_DEC");
      g_law.trace_to(f, dec != nullptr ? std::atoi(dec) : 20);
    }
    if (const char* vt = std::getenv("HINF_REF_VTRACE"); vt != nullptr && *vt != '\0') {
      g_vtrace = std::fopen(vt, "w");
      if (g_vtrace == nullptr) throw std::runtime_error(std::string("HINF_REF_VTRACE: cannot write ") + vt);
      std::fprintf(g_vtrace, "t_us,v_alpha_V,v_beta_V,theta,w_frame,i_d,i_q,idt_d,idt_q,v_d,v_q\n");
    }
    static bool said = false;
    if (!said) {
      std::fprintf(stderr, "hil_ref: robust law = double-precision reference, table %s, options '%s'\n", g_table.path().c_str(),
                   std::getenv("HINF_REF_OPTS") ? std::getenv("HINF_REF_OPTS") : "");
      said = true;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "hil_ref: %s\n", e.what());
    std::exit(2);
  }
  g_ready = true;
}

constexpr double kPuI = pu::kIBase_A / 2147483648.0;
constexpr double kPuV = pu::kVBase_V / 2147483648.0;

std::int32_t to_q31(double x) {
  const double r = std::nearbyint(x);
  return r >= 2147483647.0 ? 2147483647 : (r <= -2147483647.0 ? -2147483647 : static_cast<std::int32_t>(r));
}
std::uint64_t theta_bits(double theta_rad) {
  double turn = theta_rad / (2 * M_PI);
  turn -= std::floor(turn);
  return static_cast<std::uint64_t>(std::ldexp(turn, 63)) & 0x7FFFFFFFFFFFFFFFULL;
}

}  // namespace

// The main loop publishes the scheduling speed itself (word 0, Q16 rad/s); the reference
// interpolates its own double table at it in the ISR. Resolution 0: every change of omega* is
// published (the reference has no grid step).
std::int32_t robust_schedule(std::int32_t omega_Q16_radps, std::int32_t* work) {
  for (std::uint16_t e = 0; e < kRobustWorkWords; ++e) work[e] = 0;
  work[0] = omega_Q16_radps;
  return 0;
}
void robust_work_from_mantissas(const std::int32_t* /*interp*/, std::int32_t* work) {
  for (std::uint16_t e = 0; e < kRobustWorkWords; ++e) work[e] = 0;
}

LawOutput RobustLaw::step(const LawInput& in) {
  setup();
  if (g_ == nullptr) g_law.reset();  // first step after RobustLaw::reset (entering RUN)
  const std::int32_t w_e = static_cast<std::int32_t>(std::int64_t{in.ref.omega_Q16_radps} * motor::pole_pairs);
  if (in.gains == nullptr) {  // as the fixed-point law: feedforward only (never the case after init)
    g_ = nullptr;
    w_hat_ = w_e;
    return LawOutput{foc::DQ{0, 0}, theta_q32(), w_e};
  }
  ref::StepIn s;
  s.i_d = in.i_meas_pu.d * kPuI;
  s.i_q = in.i_meas_pu.q * kPuI;
  s.w_ref = in.ref.omega_Q16_radps / 65536.0;
  s.dw_ref = in.ref.domega_Q12_radps2 / 4096.0;
  s.d2w_ref = in.ref.d2omega_Q8_radps3 / 256.0;
  s.i_ref = in.i_ref.i_ref_pu * kPuI;
  s.di_ref = in.i_ref.di_ref_Q16_Aps / 65536.0;
  s.w_sched = in.gains[0] / 65536.0;
  s.v_max = in.v_max_pu * kPuV;
  const ref::StepOut o = g_law.step(s);
  g_theta_step = o.theta;
  g_id_meas = s.i_d;
  g_idt_d = o.i_dt_d;
  g_idt_q = o.i_dt_q;
  g_iq_meas = s.i_q;
  g_w_step = o.w_frame;
  g_ = in.gains;
  w_hat_ = to_q31(o.w_frame * 65536.0);
  u3_ = to_q31((o.w_frame - motor::pole_pairs * s.w_ref) * 65536.0);
  v_ff_ = foc::DQ{0, 0};
  LawOutput out{foc::DQ{to_q31(o.v_d / kPuV), to_q31(o.v_q / kPuV)}, theta_q32(), w_hat_};
  // the interval's predicted mean current for the dead-time compensation (not while the
  // identification's current loop acts: the observer's prediction assumes its own command)
  out.has_i_dt = !g_law.identifying();
  out.i_dt_pu = foc::DQ{to_q31(o.i_dt_d / kPuI), to_q31(o.i_dt_q / kPuI)};
  return out;
}

void RobustLaw::commit(foc::DQ v_applied_pu, bool limited) {
  if (g_ == nullptr) {
    s_.theta += static_cast<std::uint64_t>(std::llround(static_cast<double>(w_hat_) / 65536.0 / pu::kPwmPeriodsPerSecond /
                                                        (2 * M_PI) * 9223372036854775808.0));
    return;
  }
  g_law.commit(v_applied_pu.d * kPuV, v_applied_pu.q * kPuV, limited);
  if (g_vtrace != nullptr) {
    // the modulator's frame: the step's angle advanced to the middle of the interval the compare
    // values act over (drive/law_step.h kAdvancePeriods: 1.5 periods with the update at the peak)
    const double th = g_theta_step + 1.5 * g_w_step / pu::kPwmPeriodsPerSecond;
    const double vd = v_applied_pu.d * kPuV, vq = v_applied_pu.q * kPuV;
    std::fprintf(g_vtrace, "%u,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", static_cast<unsigned>(hal::time_us()), vd * std::cos(th) - vq * std::sin(th),
                 vd * std::sin(th) + vq * std::cos(th), g_theta_step, g_w_step, g_id_meas, g_iq_meas, g_idt_d, g_idt_q, vd, vq);
  }
  s_.theta = theta_bits(g_law.theta());
}

}  // namespace hinf::ctl
