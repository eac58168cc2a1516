// Motor identification, the main loop's side (identify.cpp): the command `identify <pole_pairs>`
// (console) and the framed `identify` request start it from idle; every step posts one
// excitation to the ISR (drive/ident_state.h), waits for its window's sums and computes from
// them in block floating point (fixed/bfp.h). Reports progress lines `identify: ...`, one
// `identify result <key> <value> +- <uncertainty>` per parameter and `ok identify done`, or
// `err identify: <why>` (a step failed its plausibility check, a fault or `stop` ended it):
// then no result is kept. MAIN LOOP only.
#pragma once

#include <cstdint>

#include "fixed/bfp.h"

namespace hinf::app {

struct App;

// The last successful identification (valid = false until one completes; a failed run clears it).
struct IdentResult {
  bool valid = false;
  int pole_pairs = 0;
  fx::Bfp R_ohm, dR_ohm, v0_V, Ld_H, dLd_H, Lq_H, dLq_H, phi_Wb, dphi_Wb, J_kgm2, dJ_kgm2, F_Nms, dF_Nms;
  bool salient = false;
};

enum class IdentStart : std::uint8_t { ok = 0U, bad_state = 1U, bad_pole_pairs = 2U };

// Starts an identification (idle only, pole pairs 1..50).
IdentStart identify_start(App& a, int pole_pairs);
bool identify_running();
const IdentResult& identify_result();
// 0 idle, else the step in progress (1..identify_steps()).
int identify_step();
int identify_steps();
// The result in integer units for the framed reply: R, dR uohm; Ld, dLd, Lq, dLq nH; phi, dphi nWb;
// J, dJ 1e-12 kg m^2; F, dF 1e-12 N m s; v0 uV; (the uncertainties as magnitudes), saturated to int32.
void identify_result_units(std::int32_t out[13]);
// The main loop's share: takes the finished window, computes, posts the next step, reports.
void identify_background(App& a);

}  // namespace hinf::app
