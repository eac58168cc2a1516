// Every config file kind's keys, units, ranges, defaults and meaning. Ranges bound every physical
// input on both sides (a value outside is a typo or a wrong unit, not a motor); design weights
// are only bounded below.
#include "config/schemas.h"

#include "config/motor.h"
#include "control/gain_table.h"

namespace hinf::config {
namespace {

// The speed unit of a profile's numbers: one spelling in every file kind.
Key speed_unit(const std::string& doc) {
  Key k = choice("unit", {"rpm", "rad/s"}, doc);
  k.old_spellings = {{"rad_s", "rad/s"}};
  return k;
}

Schema make_motor() {
  Section m{"motor", "the motor (surface PMSM, Ld = Lq)", true, false, {
      text("name", "motor name (reports, the firmware's id)"),
      number("R_ohm", "ohm", gt(0).le(1e3), "stator phase resistance"),
      number("L_H", "H", gt(0).le(10), "stator inductance"),
      number("phi_Wb", "Wb", gt(0).le(10), "permanent-magnet flux linkage"),
      integer("pole_pairs", "", within(1, 64), "pole pairs"),
      number("F_Nms", "N m s", gt(0).le(10), "viscous friction"),
      number("J_kgm2", "kg m^2", gt(0).le(100), "rotor inertia"),
      number("KT_NmPerA", "N m/A", gt(0).le(100), "torque constant").derived(std::string(kKtDefault)),
  }, "", {}};
  return Schema{"motor", "Motor files (`config/motors/*.toml`)", {m}};
}

Schema make_board() {
  const double arr_max = 65535;
  return Schema{"board", "Board files (`config/boards/*.toml`)", {
      {"board", "the board", true, false, {text("name", "board name (the firmware's board id)")}, "", {}},
      {"timer", "the PWM timer (TIM1, centre-aligned)", true, false, {
          number("f_timer_Hz", "Hz", gt(0).le(1e9), "timer kernel clock"),
          number("f_pwm_Hz", "Hz", gt(0).le(1e6),
                 "PWM frequency = sample rate; f_timer_Hz / (2 f_pwm_Hz) must be an integer auto-reload value 16.." +
                     std::to_string(static_cast<int>(arr_max))),
          number("dead_time_ns", "ns", within(0, 1e5), "dead time inserted by the timer (< 5 % of the PWM period)"),
          choice("update_event", {"peak", "valley"},
                 "compare preload transfer: at the counter peak (RCR = 1: a value computed from sample k acts from "
                 "k+1 to k+2, the laws' one-period delay) or at every peak and valley (RCR = 0)"),
      }, "", {}},
      {"adc", "the ADC (injected channels i_a, i_b, i_c, v_bus)", true, false, {
          integer("bits", "", within(8, 16), "ADC resolution"),
          number("vref_V", "V", gt(0).le(10), "ADC reference voltage"),
          number("conversion_delay_ns", "ns", within(0, 1e6),
                 "trigger to the end of the injected sequence (< 40 % of the PWM period)"),
      }, "", {}},
      {"current_sense", "phase current sensing: v_adc = amp_offset_V + amp_gain * shunt_ohm * i (i > 0 into the motor)", true, false, {
          number("shunt_ohm", "ohm", gt(0).le(10), "shunt resistance"),
          number("amp_gain", "", gt(0).le(1e3), "amplifier gain (V/V)"),
          number("amp_offset_V", "V", gt(0).le(10), "amplifier output at zero current (< vref_V)"),
      }, "", {}},
      {"bus_sense", "bus voltage sensing: v_adc = divider * v_bus", true, false, {
          number("divider", "", gt(0).le(1), "V_adc / V_bus (v_bus_max_V must not saturate the ADC)"),
      }, "", {}},
      {"limits", "the protections' limits", true, false, {
          number("v_bus_nominal_V", "V", gt(0).le(1e3), "nominal bus voltage (v_bus_min_V < nominal < v_bus_max_V)"),
          number("v_bus_max_V", "V", gt(0).le(1e3), "overvoltage limit"),
          number("v_bus_min_V", "V", within(0, 1e3), "undervoltage limit"),
          number("i_trip_A", "A", gt(0).le(1e3), "hardware overcurrent trip (break input); below the measurable range"),
          number("i_max_A", "A", gt(0).le(1e3), "software current limit (<= i_trip_A)"),
      }, "", {}},
      {"protection", "what the power stage offers the protections, and the speed limits", true, false, {
          boolean("hardware_overcurrent",
                  "a hardware overcurrent path exists (comparator -> break input at i_trip_A); without one a phase short the "
                  "low-side shunts cannot see is found by the software checks only"),
          boolean("run_without_hardware_overcurrent",
                  "accept `run` on a board without the hardware overcurrent path (the software checks only)").or_bool(false),
          number("speed_max_rpm", "rpm", gt(0).le(1e6), "largest speed command accepted (either direction)"),
          number("overspeed_rpm", "rpm", gt(0).le(1e6), "overspeed fault above this speed (> speed_max_rpm)"),
          number("regen_limit_start_V", "V", gt(0).le(1e3),
                 "bus voltage above which the regenerative (braking) current is limited: from i_max_A here down to zero at "
                 "regen_limit_full_V (v_bus_nominal_V < start)"),
          number("regen_limit_full_V", "V", gt(0).le(1e3),
                 "bus voltage of no regenerative current (start < full < v_bus_max_V)"),
          choice("safe_state", {"gates_off", "active_short"},
                 "state of the bridge in a fault that is not an overcurrent: all switches off, or the three low-side "
                 "switches on (active short: the motor brakes on its short-circuit current instead of rectifying into the "
                 "bus; only if that current stays below i_trip_A)").or_text("gates_off"),
      }, "", {}},
  }};
}

Schema make_design() {
  const double max_points = ctl::kGainTableMaxPoints;
  const Variant paper{"paper", "the paper's observer-compensator (Section 6)", {
      number("gamma", "", gt(0), "attenuation level gamma"),
      number("epsilon", "", ge(0), "epsilon of the Riccati equation (24)"),
      number("kd_radps", "rad/s", within(0, 1e7), "d-axis current-loop gain"),
      number("kq_radps", "rad/s", within(0, 1e7), "q-axis current-loop gain"),
      number("rho", "", gt(0), "state weight rho of (24), the same for every state").optional("one of rho, rho_weights"),
      numbers("rho_weights", "", gt(0), "state weights [id, iq - i*, w - w*], instead of rho").optional("one of rho, rho_weights"),
  }};
  const Variant robust{"robust", "the sensorless design in the controller's own frame", {
      number("gamma", "", ge(0), "attenuation level (0: the large-gamma LQG/H2 limit)").or_default(0),
      number("lambda_d_per_s", "1/s", gt(0).le(1e6), "decay rate of the load acceleration d: d' = -lambda_d d"),
      numbers("W_process", "", ge(0), "process noise intensities [a, b, x3, delta, d] (continuous time)"),
      number("meas_noise_A", "A", gt(0).le(100), "current measurement noise (std per axis)"),
      number("q_ab", "", gt(0), "state weight: current errors"),
      number("q_x3", "", gt(0), "state weight: speed error"),
      number("q_delta", "", gt(0), "state weight: frame angle error"),
      number("q_theta", "", gt(0), "state weight: delta + x5 = theta - theta*"),
      number("r_nu", "", gt(0), "input weight: voltage feedback / L"),
      number("r_u3", "", gt(0), "input weight: frame-rate correction"),
      number("hold_current_A", "A", within(0, 1e3), "d-axis holding current I0 at low speed"),
      number("hold_full_radps", "rad/s", within(0, 1e4), "I0 is full up to this speed"),
      number("hold_zero_radps", "rad/s", gt(0).le(1e4), "I0 has tapered (raised cosine) to run_current_A at this speed (> hold_full_radps)"),
      number("run_current_A", "A", within(0, 1e3), "d-axis current floor at every speed (<= hold_current_A)").or_default(0),
      number("design_R_ohm", "ohm", within(0, 1e3), "the model's resistance (the law compensates (R_hat - design_R_ohm) i in volts with its estimate R_hat)").optional("the motor's R_ohm"),
      number("emf_start_radps", "rad/s", within(0, 1e4), "the back-EMF angle term enters above this speed"),
      number("emf_full_radps", "rad/s", gt(0).le(1e4), "... and is full from this speed (> emf_start_radps)"),
  }};
  return Schema{"design", "Design files (`config/designs/*.toml`, read by `tools/hinf_gains`)", {
      {"design", "what is designed, for which motor", true, false, {
          text("name", "design name, 1..31 characters [A-Za-z0-9_] (the table's C++ name)"),
          choice("family", {"paper", "robust"}, "controller family (selects the [controller] keys)"),
          path("motor", "the motor file"),
      }, "", {}},
      {"controller", "the controller's parameters (keys by design.family)", true, false, {}, "design.family", {paper, robust}},
      {"reference", "speed reference, piecewise linear (optional for robust; the grid must cover it)", false, false, {
          speed_unit("unit of omega"),
          numbers("t_s", "s", within(0, 3600), "breakpoint times, strictly increasing (at least 2)"),
          numbers("omega", "", within(-1e5, 1e5), "speed at each breakpoint, in unit"),
      }, "", {}},
      {"grid", "the scheduling grid: min/max/points, edges/steps, or from_reference/margin/points", true, false, {
          choice("variable", {"i_star_A", "omega_star_radps"}, "scheduling variable: i_star_A (paper) or omega_star_radps (robust)"),
          number("min", "", within(-1e6, 1e6), "lowest grid value (A or rad/s)").optional("for a uniform grid"),
          number("max", "", within(-1e6, 1e6), "highest grid value").optional("for a uniform grid"),
          integer("points", "", within(2, max_points), "number of grid points").optional("for a uniform grid or from_reference"),
          numbers("edges", "", within(-1e6, 1e6), "segment edges, strictly increasing").optional("for a piecewise uniform grid"),
          numbers("steps", "", gt(0).le(1e6), "grid step of each segment").optional("for a piecewise uniform grid"),
          boolean("from_reference", "true: the grid spans the reference's i* or omega*").optional("for a grid from the reference"),
          number("margin", "", within(0, 10), "margin on each side, as a fraction of the span").optional("for a grid from the reference"),
          number("interp_budget", "", gt(0).lt(1), "interpolation error budget, a fraction of each entry's range (the tool refines the grid until it is met)").or_default(1e-3),
          integer("max_points", "", within(2, max_points), "cap on the refined grid (the table format's limit)").or_default(max_points),
      }, "", {}},
      {"firmware", "the firmware loop the table is for", true, false, {
          number("f_sample_Hz", "Hz", within(1e3, 1e6), "sample rate of the control loop (the table's sample period)"),
          integer("computation_delay_periods", "", within(0, 1), "computation delay in periods").or_default(1),
          choice("discrete_check", {"require", "report"},
                 "a discrete loop that is not stable: an error (require), or reported and the table written without the stable flag (report)").or_text("require"),
      }, "", {}},
      {"table", "the fixed-point table format", false, false, {
          integer("mantissa_bits", "", within(8, 32), "mantissa bits per entry, sign included").or_default(32),
          integer("headroom_bits", "", within(0, 8), "headroom bits above each entry's largest magnitude").or_default(1),
      }, "", {}},
      {"adapt", "the adaptive law's tuning (robust family; the firmware's robust_adapt law, control/adapt_law.h): written into the generated header", false, false, {
          number("r_inj_A", "A", gt(0).le(10), "R estimator: amplitude of the d-current injection").or_default(0.1),
          number("r_inj_Hz", "Hz", gt(0).le(5000), "R estimator: frequency of the injection").or_default(400),
          number("r_tau_s", "s", gt(0).le(100), "R estimator: time constant of its update").or_default(0.1),
          number("r_filt_s", "s", gt(0).le(1), "R estimator: first-order low-pass of the voltage residual and the current").or_default(0.0001),
          number("r_min", "", gt(0).le(1), "R_hat clamp, low, a multiple of the motor's R").or_default(0.5),
          number("r_max", "", ge(1).le(10), "R_hat clamp, high, a multiple of the motor's R").or_default(2.5),
          number("l_tau_s", "s", gt(0).le(100), "L tracker: time constant (second order, critically damped)").or_default(0.04),
          number("l_start_s", "s", within(0, 10), "L tracker: the first l_start_s of RUN use l_tau_start_s").or_default(0.05),
          number("l_tau_start_s", "s", gt(0).le(100), "L tracker: its time constant at the start").or_default(0.005),
          number("l_dither_A", "A", gt(0).le(1), "L tracker: the d-axis dither, current change per period (pseudo-random signs)").or_default(0.004),
          number("l_min", "", gt(0).le(1), "L_hat clamp, low, a multiple of the motor's L").or_default(0.33),
          number("l_max", "", ge(1).le(10), "L_hat clamp, high, a multiple of the motor's L").or_default(3.0),
          number("l_margin", "", gt(0).le(2), "the law's inductance L_ctrl = l_margin L_hat").or_default(0.97),
          number("start_id_s", "s", within(0, 10), "start-up identification of R and L at standstill (0: none)").or_default(0.1),
          number("i_lim_A", "A", within(0, 1000), "current limit on the predicted current (0: none)").or_default(1.6),
          number("gov_tau_s", "s", gt(0).le(10), "reference governor: time constant toward the estimated speed while limited").or_default(0.005),
          number("gov_acc_radps2", "rad/s^2", gt(0).le(1e7), "reference governor: largest return acceleration to omega*").or_default(5000),
          number("gov_u3_per_s", "1/s", within(0, 1e6), "while limited: u3 = p x3 + gov_u3_per_s delta (0: the LQR's u3)").or_default(300),
          number("stop_hold_A", "A", within(0, 1000), "holding current below hold_zero_radps once the reference has been above it (reversals, stops; 0: hold_current_A)").or_default(0),
          number("dt_offset_band_A", "A", within(0, 1), "dead-time compensation: current offset estimate, the zone around a phase current's zero (0: no estimate)").or_default(0),
          number("dt_offset_gain", "", within(0, 1), "... its gain per period (A of estimate per A of innovation at the zone's centre)").or_default(0.3),
          number("dt_offset_max_A", "A", within(0, 1), "... its clamp per axis").or_default(0.05),
          number("dt_offset_min_radps", "rad/s", within(0, 1e4), "... below this reference speed it decays instead").or_default(1),
          number("dt_offset_leak_s", "s", gt(0).le(100), "... its decay time constant there (rounded to a power of two of PWM periods)").or_default(0.025),
      }, "", {}},
      {"robustness", "the declared uncertainty box (robust family; tools/hinf_gains/README.md \"Robustness\")", false, false, {
          numbers("R_scale", "", gt(0).le(10), "the plant's R as multiples of the motor's [low, high], low <= 1 <= high"),
          numbers("L_scale", "", gt(0).le(10), "the plant's L as multiples of the motor's [low, high], low <= 1 <= high"),
          number("R_hat_error", "", within(0, 1).lt(1), "the R estimate's error band |R_hat - R| / R (0: no estimator)").or_default(0),
          numbers("L_hat_band", "", gt(0).le(10), "the law's inductance over the plant's [low, high] when it estimates L").optional("no L estimator"),
          choice("check", {"require", "report"}, "a box not tolerated: an error (require) or reported").or_text("report"),
      }, "", {}},
  }};
}

Schema make_scenario() {
  const Key t_s = number("t_s", "s", within(0, 3600), "injection time (before scenario.duration_s)");
  const Key phase = choice("phase", {"a", "b", "c"}, "the phase");
  const Key duration = number("duration_s", "s", within(0, 3600), "how long (0: to the end of the run)").or_default(0);
  const Key value_V = number("value_V", "V", gt(0).le(1e3), "source voltage to reach (<= the bus sensing range vref_V / divider)");
  const Key ramp = number("ramp_s", "s", within(0, 3600), "ramp time (0: a step)").or_default(0);
  const Key channel = choice("channel", {"i_a", "i_b", "i_c", "v_bus"}, "the ADC channel");
  const std::vector<Variant> faults = {
      {"phase_short_to_bus", "the phase terminal tied to a rail through r_short_ohm", {
          t_s, phase, choice("rail", {"plus", "minus"}, "+bus or ground"),
          number("r_short_ohm", "ohm", gt(0).le(1e3), "short resistance (<= the motor's R_ohm / 4)")}},
      {"open_phase", "the phase disconnected", {t_s, phase}},
      {"bus_sag", "the source voltage goes down to value_V", {t_s, value_V, ramp, duration}},
      {"bus_surge", "the source voltage goes up to value_V", {t_s, value_V, ramp, duration}},
      {"locked_rotor", "the rotor held (omega = 0)", {t_s, duration}},
      {"load_step", "extra load torque", {t_s, number("value_Nm", "N m", within(-10, 10), "extra load torque"), duration}},
      {"adc_stuck", "the channel reads counts", {t_s, channel, integer("counts", "", within(-65535, 65535), "ADC reading (0..full scale)")}},
      {"adc_offset", "the channel reads its count + counts", {t_s, channel, integer("counts", "", within(-65535, 65535), "offset (within +-full scale)")}},
      {"table_corrupt", "a bit of the gain-table header flipped before the boot check", {
          integer("header_word", "", within(0, 3), "0 format_version, 1 sample_period_ns, 2 flags, 3 crc32").or_default(3),
          integer("bit", "", within(0, 31), "the bit").or_default(0)}},
      {"main_loop_hang", "the firmware's main loop no longer called (watchdog)", {t_s}},
      {"command_timeout", "the host stops sending keep-alives", {t_s, integer("keepalive_ms", "ms", within(1, 60000), "keep-alive timeout sent to the firmware")}},
      {"phase_short", "two phase terminals tied through r_short_ohm", {
          t_s, phase, choice("phase2", {"a", "b", "c"}, "the other phase (not phase)"),
          number("r_short_ohm", "ohm", gt(0).le(1e3), "short resistance")}},
      {"adc_drift", "the channel reads its count + counts_per_s * (t - t_s)", {
          t_s, channel, number("counts_per_s", "1/s", within(-1e7, 1e7), "drift rate, ADC counts per second")}},
      {"encoder_glitch", "the encoder reads angle_deg more (electrical)", {
          t_s, number("angle_deg", "deg", within(-360, 360), "added to the reading"),
          number("duration_s", "s", gt(0).le(3600), "how long").or_default(50e-6)}},
      {"encoder_loss", "the encoder reading frozen (angle_source true)", {t_s}},
  };
  std::vector<std::string> kinds;
  for (const Variant& v : faults) kinds.push_back(v.value);
  const std::string rc = "required for model = 'rc'";
  return Schema{"scenario", "Scenario files (`config/scenarios/*.toml`, read by `hil`)", {
      {"scenario", "the run", true, false, {
          text("name", "run name (the report's subfolder)"),
          text("description", "one line for the report").or_text(""),
          integer("figure", "", within(0, 99), "paper figure number (0: none)").or_default(0),
          number("duration_s", "s", gt(0).le(3600), "emulated time"),
          path("motor", "motor file (config/motors)"),
          path("board", "board file (config/boards); must be the board compiled into the firmware"),
          text("design", "design passed to the firmware (`--design` overrides)").or_text("paper"),
          choice("angle_source", {"estimated", "true"}, "angle given to the firmware: sensorless, or the encoder").or_text("estimated"),
          integer("seed", "", ge(0), "ADC noise seed").or_default(1),
          choice("safe_state", {"board", "gates_off", "active_short"},
                 "the firmware's safe state of a non-current fault: the board file's, or this one (command `safe_state`)").or_text("board"),
          texts("set", "firmware parameters set before `run`, each \"<name> <value>\" (console `set`; `hinfctl params` "
                       "lists them); a name or value the firmware refuses stops the run (exit 3)").optional("none"),
      }, "", {}},
      {"reference", "the speed reference", true, false, {
          choice("profile", {"paper31", "constant", "zero", "segments"},
                 "paper31: the piecewise-linear (31); segments: the [[segment]] list").or_text("paper31"),
          speed_unit("unit of the profile's numbers (the paper does not state it)"),
          number("value", "", within(-1e5, 1e5), "constant speed, in unit").optional("required for profile = 'constant'"),
          number("scale", "", within(-1e3, 1e3), "multiplies the profile (paper31, constant)").or_default(1),
          number("accel_max", "unit/s", gt(0).le(1e6), "acceleration limit of every ramp").optional("required for profile = 'segments'"),
          number("jerk_max", "unit/s^2", gt(0).le(1e8), "jerk limit of every ramp").optional("required for profile = 'segments'"),
      }, "", {}},
      {"segment", "one piece of a profile = 'segments' reference, in file order from t = 0 at rest (keys by kind)", false, true,
       {choice("kind", {"hold", "ramp"}, "hold the speed for a while, or ramp to a new one")}, "kind", {
          {"hold", "keep the present speed", {number("duration_s", "s", gt(0).le(3600), "how long")}},
          {"ramp", "a jerk-limited move (reference.accel_max, reference.jerk_max) to a speed; lasts as long as the limits make it",
           {number("to", "", within(-1e5, 1e5), "the speed to reach, in reference.unit")}},
      }},
      {"load", "a load torque term (opposing when positive); several [[load]] entries add up (keys by kind)", false, true,
       {choice("kind", {"constant", "step", "ramp", "sine", "speed_proportional"}, "the term")}, "kind", {
          {"constant", "T = value_Nm", {number("value_Nm", "N m", within(-10, 10), "torque")}},
          {"step", "T = value_Nm from t_s on", {number("value_Nm", "N m", within(-10, 10), "torque"),
                                                   number("t_s", "s", within(0, 3600), "step time").or_default(0)}},
          {"ramp", "T rises linearly from 0 at t_s to value_Nm at t_s + duration_s, then stays",
           {number("value_Nm", "N m", within(-10, 10), "torque reached"), number("t_s", "s", within(0, 3600), "start time").or_default(0),
            number("duration_s", "s", gt(0).le(3600), "rise time")}},
          {"sine", "T = amplitude_Nm sin(2 pi freq_Hz t)", {number("amplitude_Nm", "N m", within(-10, 10), "amplitude"),
                                                             number("freq_Hz", "Hz", within(0, 1e4), "frequency")}},
          {"speed_proportional", "T = k_Nms omega (mechanical rad/s; a fan or a pump near its operating point), from the speed at each period's start",
           {number("k_Nms", "N m s", within(-1, 1), "torque per rad/s")}},
      }},
      {"measurement", "what the current sensors add", false, false, {
          choice("perturbation", {"none", "eq33", "eq34"}, "w_d = w_q of (33) (vanishing) or (34)").or_text("none"),
          number("snr_dB", "dB", within(-100, 200), "noise std = signal_rms_A / 10^(snr_dB/20)").optional("none (noise_A_rms)"),
          number("signal_rms_A", "A", gt(0).le(1e3), "signal level snr_dB refers to").optional("required with snr_dB"),
          number("noise_A_rms", "A", within(0, 1e3), "Gaussian noise std (not with snr_dB)").or_default(0),
          number("offset_A", "A", within(-1e3, 1e3), "offset of every current sensor").or_default(0),
          number("gain_error", "", gt(-0.5).lt(0.5), "relative gain error of every current sensor").or_default(0),
          number("bus_noise_V_rms", "V", within(0, 10), "Gaussian noise std of the bus-voltage sample (bus volts; ~1 ADC count "
                                                          "= 0.3 V on the default board)").or_default(0),
      }, "", {}},
      {"inverter", "the inverter model", false, false, {
          number("dead_zone_V", "V", within(0, 1e3), "input dead zone on the phase voltages").or_default(0),
          choice("dead_zone_kind", {"dead_zone", "backlash"}, "dead zone, or backlash of width 2 dead_zone_V").or_text("dead_zone"),
          boolean("dead_time", "false: no dead time (validation only)").or_bool(true),
          boolean("break_comparator", "false: the board's hardware overcurrent break is absent").or_bool(true),
      }, "", {}},
      {"bus", "the bus source", false, false, {
          choice("model", {"ideal", "rc"}, "ideal source, or series resistance and bus capacitor").or_text("ideal"),
          number("v_source_V", "V", gt(0).le(1e3), "source voltage (<= the board's v_bus_max_V)").derived("the board's v_bus_nominal_V"),
          number("r_source_ohm", "ohm", gt(0).le(1e3), "series resistance").optional(rc),
          number("c_bus_F", "F", gt(0).le(10), "bus capacitor").optional(rc),
          boolean("source_sinks", "rc: the source takes current back (false: a supply that cannot sink, e.g. behind a diode: "
                                  "regeneration charges only c_bus_F)").or_bool(true),
      }, "", {}},
      {"initial", "the plant's initial state", false, false, {
          number("theta_rad", "rad", any(), "rotor angle (mechanical)").or_default(0),
          number("omega_rad_s", "rad/s", within(-1e4, 1e4), "speed (mechanical)").or_default(0),
      }, "", {}},
      {"variation", "a motor parameter varying in time: p = p0 (1 + a f(t - t0)) for t >= t0", false, true, {
          choice("param", {"R_ohm", "L_H", "F_Nms"}, "the parameter"),
          choice("shape", {"exp_rise", "sine", "step"}, "f: 1 - exp(-t/tau), sin(2 pi freq t), or 1"),
          number("amplitude", "", gt(-0.95).lt(0.95), "relative amplitude a (+0.4 = +40 %)"),
          number("tau_s", "s", gt(0).le(3600), "exp_rise time constant").or_default(1),
          number("freq_Hz", "Hz", gt(0).le(1e4), "sine frequency").or_default(1),
          number("t0_s", "s", within(0, 3600), "start time").or_default(0),
      }, "", {}},
      {"fault", "an injected fault (keys by kind)", false, true, {choice("kind", kinds, "the fault")}, "kind", faults},
      {"output", "the trace and the metrics", false, false, {
          integer("decimation", "", within(1, 1e6), "a trace row every n PWM periods").or_default(20),
          number("settle_time_s", "s", within(0, 3600), "metrics maxima over t >= this (< duration_s)").or_default(0.5),
      }, "", {}},
      {"expect", "the outcome the run should have (`hil run` exits 4 when it differs)", false, false, {
          texts("fault", "the fault the run ends in, or a list of them (any of them): none, or a fault name of the "
                         "firmware or the emulator (host_sim/include/sim/fault_names.h)").or_text("none"),
      }, "", {}},
      {"target", "the project's own target (`hil report`'s pass/fail column, bands of the plot)", false, false, {
          number("max_speed_err_rpm", "rpm", ge(0), "max speed error after the settle time").optional("no target"),
          number("max_abs_angle_err_rad", "rad", ge(0), "max |theta - theta_hat| after the settle time").optional("no target"),
          number("max_voltage_limited_pct", "%", within(0, 100), "periods at the voltage limit after the settle time").optional("no target"),
          text("design", "the design the target is for").optional("every design"),
          choice("angle_source", {"estimated", "true"}, "the angle source the target is for").optional("both"),
          text("text", "where the target comes from").or_text(""),
      }, "", {}},
      {"paper", "the paper's reported values, for `hil report`", false, false, {
          number("max_abs_id_A", "A", ge(0), "max |i_d|").optional("not reported"),
          number("max_abs_iq_err_A", "A", ge(0), "max |i_q - i*|").optional("not reported"),
          number("max_speed_err_rpm", "rpm", ge(0), "max speed error").optional("not reported"),
          text("text", "what the paper says").or_text(""),
      }, "", {}},
  }};
}

std::string type_name(const Key& k) {
  switch (k.type) {
    case Type::number: return "number";
    case Type::integer: return "integer";
    case Type::boolean: return "true/false";
    case Type::text: return "string";
    case Type::path: return "path";
    case Type::numbers: return "array of numbers";
    case Type::texts: return "string or array of strings";
    case Type::choice: {
      std::string r;
      for (const auto& c : k.choices) r += (r.empty() ? "" : " \\| ") + ("`\"" + c + "\"`");
      return r;
    }
  }
  return "";
}

// A cell of a markdown table: a '|' of the text (|i_d|) would end the cell.
std::string cell(const std::string& text) {
  std::string r;
  for (char c : text) r += c == '|' ? std::string("\\|") : std::string(1, c);
  return r;
}

void key_rows(std::string& o, const std::vector<Key>& keys) {
  for (const Key& k : keys) {
    const std::string r = k.range.text(k.unit, k.type == Type::integer);
    o += "| `" + k.name + "` | " + type_name(k) + " | " + (r.empty() ? k.unit : r) + " | " + cell(k.default_shown()) + " | " + cell(k.doc) + " |\n";
  }
}

}  // namespace

const Schema& motor_schema() {
  static const Schema s = make_motor();
  return s;
}
const Schema& board_schema() {
  static const Schema s = make_board();
  return s;
}
const Schema& design_schema() {
  static const Schema s = make_design();
  return s;
}
const Schema& scenario_schema() {
  static const Schema s = make_scenario();
  return s;
}

const Schema* schema_of(const std::string& kind) {
  for (const Schema* s : {&motor_schema(), &board_schema(), &design_schema(), &scenario_schema()}) {
    if (s->kind == kind) return s;
  }
  return nullptr;
}

std::string keys_markdown(const Schema& s) {
  std::string o = "| key | type | range | default | meaning |\n|---|---|---|---|---|\n";
  for (const Section& sec : s.sections) {
    const std::string name = sec.array ? "`[[" + sec.name + "]]`" : "`[" + sec.name + "]`";
    o += "| " + name + " | | | " + (sec.required ? "required" : "optional") + " | " + cell(sec.doc) + " |\n";
    key_rows(o, sec.keys);
    for (const Variant& v : sec.variants) {
      const std::string sel = sec.selector_inside() ? sec.selector : sec.selector.substr(sec.selector.find('.') + 1);
      o += "| " + name + " " + sel + " = `\"" + v.value + "\"` | | | | " + cell(v.doc) + " |\n";
      key_rows(o, v.keys);
    }
  }
  return o;
}

}  // namespace hinf::config
