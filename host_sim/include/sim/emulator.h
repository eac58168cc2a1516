// Cycle-by-cycle emulator: TIM1-like centre-aligned timer with preload and dead time, injected
// ADC triggered at the counter peak, break input, three-leg inverter with diodes, surface PMSM in
// the stationary alpha-beta frame with the true rotor angle, mechanics with load.
//
// Timing model (lock-step, never paced by the wall clock), one PWM period = 2 * ARR ticks:
//   t = 0 (valley): update event: the preload compare values become active.
//   edges: per leg, the reference falls at t = c and rises at t = 2 ARR - c (PWM mode 1,
//          high while counter < c); the switch that turns on does so dead_time ticks after the
//          reference edge (a pulse shorter than the dead time is swallowed, as on TIM1).
//   t = ARR (peak): the ADC samples all channels (true currents at that instant, through the
//          low-side shunt model), quantised at end of conversion.
//   t = ARR + conversion delay: end of conversion: JDR registers updated, the ISR is called.
// Between consecutive voltage changes the leg voltages are constant and the motor is integrated
// by an exponential integrator (exact for the electrical part at constant speed over the
// interval, speed from a predictor; mechanics second order, coupled through the torque). Edges
// are never quantised to a grid. A gate event that provably leaves its leg voltage unchanged
// (the diode already conducting in the direction of the switch that turns on, the current far
// enough from zero) does not split the interval. The ADC sample and the ISR are observation
// points inside a step: the sampled current is the cubic Hermite interpolant of the step's ends
// with their exact derivatives (error < 1e-7 A); if the ISR switches the bridge, the step is
// redone up to the ISR instant. Diode conduction during dead time (and with the switches off) is
// chosen by the current's sign and kept until the current crosses zero; the crossing is located
// inside the interval and the leg then floats (its current held at zero).
//
// The state is grouped by what it models (Plant, Timer, Inverter, Adc, Bus, Watchdog, FaultHooks,
// Records: plain member objects, so an access costs what a flat field did); the functions that
// step a period across them are Emulator's, in one translation unit (emulator.cpp) so that the
// exact step stays inlined into the event loop.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

#include "sim/config.h"

namespace hinf::sim {

struct SimError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class Gate : std::uint8_t { off, high, low };
enum class Diode : std::uint8_t { open, low, high };  // low: i > 0 through the low-side diode

struct PlantParams {
  double R_ohm, L_H, phi_Wb, J_kgm2, F_Nms, KT_NmPerA;
  int pole_pairs;
};

struct PlantState {
  double i_alpha_A = 0, i_beta_A = 0;  // amplitude-invariant (|i| = phase amplitude)
  double omega_rad_s = 0;              // mechanical speed
  double theta_rad = 0;                // mechanical angle, unwrapped
  double v_bus_V = 0;
  // energy accounting (J), integrated over the run
  double e_in_J = 0, e_cu_J = 0, e_fric_J = 0, e_load_J = 0;
};

struct EmulatorConfig {
  Board board;
  PlantParams motor;
  double f_pwm_Hz = 0;  // 0: board's
  bool dead_time_enabled = true;
  // bus
  BusModel bus = BusModel::ideal;
  double v_source_V = 48, r_source_ohm = 0, c_bus_F = 0;
  bool source_sinks = true;  // rc: false = the source cannot take current back
  // ADC errors
  double adc_noise_A_rms = 0, adc_offset_A = 0, adc_gain_error = 0;
  double adc_bus_noise_V_rms = 0;  // noise of the bus sample, bus volts
  std::uint64_t seed = 1;
  // input dead zone on the phase voltages (Fig. 6)
  double dead_zone_V = 0;
  DeadZoneKind dead_zone_kind = DeadZoneKind::dead_zone;
  // mechanics: free (load torque), locked (omega = 0) or driven (omega held at drive_omega)
  enum class Mech { free, locked, driven } mech = Mech::free;
  double drive_omega_rad_s = 0;
  double theta0_rad = 0, omega0_rad_s = 0;
  // hardware overcurrent comparator -> break (0 = board's i_trip_A, < 0 disables)
  double i_trip_A = 0;
};

// Called once per period with t at the period start; returns the load torque (N m) for the
// period and may scale R, L, F (piecewise constant per period).
struct PeriodInputs {
  double load_Nm = 0;
  double R_scale = 1, L_scale = 1, F_scale = 1;
  double w_d_A = 0, w_q_A = 0;  // measurement perturbation in the true rotor frame
};

class Emulator {
 public:
  explicit Emulator(const EmulatorConfig& cfg);

  // Hooks. isr: the firmware's end-of-conversion interrupt (hinf::app::isr_adc_eoc in `hil`).
  std::function<void()> isr;
  std::function<PeriodInputs(double t_s)> inputs;

  // One PWM period, valley to valley. Throws SimError if the plant state becomes non-finite.
  void step_period();
  void run_for(double seconds);

  // --- observation ---
  const PlantState& state() const { return plant_.x; }
  double t_s() const;                 // time at the current position
  std::uint64_t period_index() const { return timer_.period; }
  double Ts_s() const { return timer_.Ts; }
  std::uint16_t arr() const { return timer_.arr; }
  double theta_e_rad() const { return plant_.x.theta_rad * plant_.p.pole_pairs; }
  // cos and sin of the electrical angle (kept by the integrator; cheaper than std::cos/sin)
  double cos_theta_e() const { return plant_.ce; }
  double sin_theta_e() const { return plant_.se; }
  // electrical angle as a binary angle (one turn = 2^32), what an ideal encoder reads
  std::uint32_t theta_e_q32() const;
  std::array<double, 3> i_abc_A() const;
  double torque_Nm() const;
  double magnetic_energy_J() const;
  double kinetic_energy_J() const;
  // period averages of the applied phase voltage (alpha-beta), last completed period
  double v_alpha_avg_V() const { return rec_.v_avg[0]; }
  double v_beta_avg_V() const { return rec_.v_avg[1]; }
  // true currents at the last ADC trigger instant and its absolute time
  std::array<double, 3> i_abc_at_sample_A() const { return adc_.i_sample; }
  double t_sample_s() const { return adc_.t_sample; }
  double t_isr_s() const { return adc_.t_isr; }
  // true electrical angle at the last ISR instant (binary angle), i.e. what the encoder gave
  std::uint32_t theta_isr_q32() const { return adc_.theta_isr_q32; }
  // active compare values of the current period
  std::array<double, 3> active_compare() const { return timer_.ccr_active; }
  double peak_abs_phase_current_A() const { return rec_.peak_i; }
  bool break_event() const { return inv_.break_events > 0; }
  double break_time_s() const { return inv_.t_break; }
  std::uint32_t break_events() const { return inv_.break_events; }
  // external break input (fault injection): all switches off at once, latched
  void trigger_break();
  const PeriodInputs& current_inputs() const { return rec_.in; }

  // ---- inverter record (host diagnostic, off unless enabled; `hil run --inverter-record`) ----
  // The interval one set of compare values acts over (from the update that loads them to the
  // next: peak to peak with the update at the peak, valley to valley otherwise): the true leg
  // voltages' average and the leg currents at the switching edges, which is what a dead-time
  // compensation has to match.
  struct ActionInterval {
    double t_start_s = 0;           // absolute time of the interval's start
    bool gates_on = false;          // main output enabled over the whole interval
    double v_bus_V = 0;             // bus voltage at its start
    std::array<double, 3> compare{};  // active compare value per leg (ticks; high while counter < compare)
    std::array<double, 3> v_leg_avg_V{};  // true leg voltage (to the negative rail), interval average
    std::array<double, 3> i_off_high_A{};  // leg current when its high switch turns off (reference falls; NaN: no edge)
    std::array<double, 3> i_off_low_A{};   // leg current when its low switch turns off (reference rises; NaN: no edge)
    std::array<double, 3> i_mid_A{};       // leg current at the interval's middle (the counter extremum inside it)
  };
  void enable_interval_record(bool on) {
    ir_.on = on;
    ir_.next_off_high.fill(NAN);
    ir_.next_off_low.fill(NAN);
  }
  // The last completed interval (valid once one has completed: interval_records() > 0).
  const ActionInterval& last_interval() const { return ir_.done; }
  std::uint64_t interval_records() const { return ir_.n_done; }

  // ---- fault injection (host_sim/src/faults.cpp; README "Fault injection") ----
  // Phase terminal `leg` tied to +bus (rail_plus) or ground through r_ohm: while the leg's
  // switch on that rail or no switch conducts, the terminal sits at the rail (R_short << R); while
  // the opposite switch conducts, a shoot-through current V_bus / r_ohm flows through it, which the
  // break comparator sees (as desaturation detection or a bus shunt would). leg < 0: removed.
  void set_phase_short(int leg, bool rail_plus, double r_ohm);
  // Phase terminals `leg` and `leg2` tied together through r_ohm: while one leg's high switch and
  // the other's low switch conduct, V_bus / r_ohm flows through them (not through the motor, whose
  // terminals the switches hold), which the break comparator sees; the low-side shunt sees it only
  // outside the sample (at the counter peak both low switches conduct). leg < 0: removed.
  void set_phase_phase_short(int leg, int leg2, double r_ohm);
  // Encoder reading: mode 0 normal, 1 frozen at its last value (loss), 2 plus offset_q32 (glitch).
  void set_encoder_fault(int mode, std::uint32_t offset_q32);
  // Phase `leg` disconnected: its current is forced to zero, its terminal floats (leg < 0: none).
  void set_open_phase(int leg);
  // Source voltage (ideal bus: the bus voltage itself).
  void set_source_voltage(double v_V);
  double source_voltage() const { return bus_.v_source_V; }
  // Rotor held at its angle (omega = 0) or released.
  void set_locked(bool locked);
  // ADC channel 0..3 (i_a, i_b, i_c, v_bus): mode 0 normal, 1 stuck at `counts`, 2 + `counts`.
  void set_adc_fault(int channel, int mode, int counts);
  // Starts the after-injection records: peak currents, first gate-off, first crossing of the
  // watch level (|i_x| > level_A, 0 = none) by a phase current or a shoot-through.
  void mark(double watch_level_A);
  double peak_since_mark_A() const { return fh_.peak_mark; }
  double peak_switch_since_mark_A() const { return fh_.peak_sw_mark; }
  double t_gates_off_since_mark_s() const { return fh_.t_off_mark; }   // < 0: none
  double t_cross_since_mark_s() const { return fh_.t_cross_mark; }     // < 0: none
  bool gates_on() const { return inv_.moe; }
  // Emulated IWDG (hal/host registers): expired -> gates forced off at that period start.
  bool watchdog_fired() const { return wdg_.t_expired_s >= 0; }
  double watchdog_time_s() const { return wdg_.t_expired_s; }

 private:
  // ---- state, grouped by what it models (one object each; no indirection) ----
  // Motor: parameters (nominal and scaled for the period), the integrator's coefficients, the
  // state, the electrical angle's phasor, the mechanical mode.
  struct Plant {
    PlantParams p0, p;
    struct Coeffs {
      double R, a, inv_L, phi_over_L, inv_J, F, F_over_J, KT, pp, half_pp;
    } k{};
    double scales[3] = {NAN, NAN, NAN};  // R, L, F scales k and p were computed for (NaN: none yet)
    PlantState x;
    double ce = 1, se = 0;  // cos/sin of the electrical angle, rotated exactly per step
    EmulatorConfig::Mech mech = EmulatorConfig::Mech::free;
    double drive_omega_rad_s = 0;
    // p and k for the period's parameter scales: recomputed only when a scale changed (five
    // divisions; the same values otherwise, so caching changes no bit).
    void apply_scales(const PeriodInputs& in, double t_s) {
      if (!(in.R_scale == scales[0] && in.L_scale == scales[1] && in.F_scale == scales[2])) rescale(in, t_s);
    }
    void rescale(const PeriodInputs& in, double t_s);
  };
  // TIM1: the counter's period, the compare values of both halves, the reference level per leg,
  // the dead-time-delayed turn-ons, the period's gate events, the ADC trigger and EOC instants.
  struct Ev {
    double t;  // ticks from the period start
    std::int8_t leg;  // 0..2: gate event of that leg
    Gate gate;
  };
  struct Timer {
    std::uint16_t arr = 0;
    double tick_s = 0, Ts = 0, dt_ticks = 0, conv_ticks = 0;
    bool update_at_peak = true;  // RCR = 1: the new compare acts from the peak
    std::uint64_t period = 0;
    double t_in_period = 0;  // ticks
    double t_peak = 0, t_isr_ticks = 0;  // ADC trigger and end of conversion in the period (ticks)
    std::array<double, 3> ccr_active{};  // compare of the down-count half (from the peak; valley mode: whole period)
    std::array<double, 3> ccr_first{};   // compare of the up-count half (valley to peak)
    std::array<bool, 3> ref{};           // reference level (true = high requested)
    std::array<double, 3> pending_on{};  // ticks from the period start, < 0 none
    Ev ev[25];  // at most 8 per leg, plus the end-of-period sentinel
    int n_ev = 0;
    // The period's gate events from the compare values, in time order.
    void build_events();
  };
  // Inverter: gate commands from the timer, main output enable, diode conduction, floating legs,
  // the input dead zone / backlash, the hardware overcurrent break.
  struct Inverter {
    std::array<Gate, 3> gate_cmd{};  // gate state from the timer
    std::array<Diode, 3> diode{};
    bool open[3] = {false, false, false};  // floating legs of the current interval
    int n_open = 0;
    bool moe = false;
    double dead_zone_V = 0;
    DeadZoneKind dead_zone_kind = DeadZoneKind::dead_zone;
    std::array<double, 3> dz_state{};  // backlash memory
    double i_trip_A = 0;  // break comparator level, <= 0: none
    std::uint32_t break_events = 0;
    double t_break = -1;
  };
  // Leg voltages and current derivative of the pending interval, for skipping gate events that
  // change nothing (gate_event_changes_nothing); invalid once the interval is split.
  struct Pred {
    bool valid = false;
    double da = 0, db = 0, curv = 0;
    double v[3] = {0, 0, 0};
  };
  // ADC: shunt amplifier and bus divider to counts, the sensor errors and noise, the sample of
  // the period, the end of conversion (the ISR instant and the encoder angle there).
  struct Adc {
    double fs = 4095, vref_V = 0, counts_per_V = 0, amp_V_per_A = 0, amp_offset_V = 0, bus_divider = 0, shunt_ohm = 0;
    double noise_A_rms = 0, offset_A = 0, gain_error = 0, bus_noise_V_rms = 0;
    std::mt19937_64 rng;
    std::normal_distribution<double> gauss{0.0, 1.0};
    static constexpr int kGaussBatch = 64;
    std::array<double, kGaussBatch> gauss_buf{};
    int gauss_pos = kGaussBatch;
    std::array<std::uint16_t, 4> jdr_pending{};
    std::array<double, 3> i_sample{};
    double t_sample = 0, t_isr = 0;
    bool sampled = false, isr_done = false;
    std::uint32_t theta_isr_q32 = 0;
    double next_gauss();
    std::uint16_t quantise(double v_adc) const;
  };
  // DC bus source (the bus voltage itself is plant state: PlantState::v_bus_V).
  struct Bus {
    BusModel model = BusModel::ideal;
    double v_source_V = 48, r_source_ohm = 0, c_bus_F = 0;
    bool source_sinks = true;
  };
  // Emulated IWDG (the registers are hal/host's): when it expired.
  struct Watchdog {
    double t_expired_s = -1;
  };
  // Fault injection (faults.cpp drives these through the public setters) and its records since mark().
  struct FaultHooks {
    int short_leg = -1, open_leg = -1;
    int pp_leg = -1, pp_leg2 = -1;  // phase-to-phase short
    double r_pp = 1.0;
    int enc_mode = 0;
    std::uint32_t enc_offset_q32 = 0U, enc_frozen_q32 = 0U;
    bool short_plus = true;
    double r_short = 1.0;
    int adc_mode[4] = {0, 0, 0, 0}, adc_counts[4] = {0, 0, 0, 0};
    bool marked = false;
    double watch_A = 0, peak_mark = 0, peak_sw_mark = 0, t_off_mark = -1, t_cross_mark = -1;
    bool legs() const { return short_leg >= 0 || open_leg >= 0 || pp_leg >= 0; }
  };
  // What the runner reads per period: the period's inputs, the period-average voltage, the peak current.
  struct Records {
    PeriodInputs in;
    double v_int[2] = {0, 0};
    double v_avg[2] = {0, 0};
    double peak_i = 0;
  };

  // Inverter record (ActionInterval): the interval in progress and the last completed one.
  struct IntervalRecord {
    bool on = false;
    ActionInterval cur, done;
    std::uint64_t n_done = 0;
    bool open = false;     // cur is an interval in progress
    bool started = false;  // this period's update instant has passed
    // edges after the update instant applied before the integration reached it (events that
    // change nothing): they belong to the next interval
    std::array<double, 3> next_off_high{}, next_off_low{};
  };
  void interval_boundary();   // the update instant: closes the interval, opens the next
  void interval_edge(const Ev& ev);  // before on_gate(ev): the off edge's current

  void advance(double dt_ticks);
  void step_exact(PlantState& x, double h_s, const double v[3], double tl);
  void leg_voltages(double v[3]);
  void on_gate(int leg, Gate g);
  bool gate_event_changes_nothing(const Ev& ev);
  void set_moe(bool on);
  void enforce_open_legs();
  void update_event();
  void adc_sample_in_step(const PlantState& x0, double ce0, double se0, const double v[3], double tau, double h);
  void call_isr(double theta_m);
  void apply_break();
  void check_finite() const;
  void note_gates_off();
  bool shoot_through_check();

  Plant plant_;
  Timer timer_;
  Inverter inv_;
  Pred pred_;
  Adc adc_;
  Bus bus_;
  Watchdog wdg_;
  FaultHooks fh_;
  Records rec_;
  IntervalRecord ir_;
};

}  // namespace hinf::sim
