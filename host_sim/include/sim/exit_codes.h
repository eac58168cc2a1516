// Exit status of the host programs (hil, hil_bench) and the scripts in tools/: the same code
// means the same thing everywhere (host_sim/README.md, "Exit status").
#pragma once

namespace hinf::sim::exit_code {

constexpr int ok = 0;
constexpr int internal = 1;      // an unexpected exception: a bug, please report it
constexpr int usage = 2;         // bad command line or input file, or the output not writable: nothing ran
constexpr int run_failed = 3;    // started but could not finish (non-finite plant state, the firmware refused a command)
constexpr int check_failed = 4;  // ran to the end, but the result differs from what is required (hil run: [expect])
constexpr int signal_base = 128;  // + the signal number: interrupted (SIGINT 130, SIGTERM 143), what ran was written

}  // namespace hinf::sim::exit_code
