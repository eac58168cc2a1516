// inverter.csv (`hil run --inverter-record`): one row per interval a set of compare values acts
// over (Emulator::ActionInterval): per leg the compare value, the true leg voltage's average, its
// difference from the ideal bridge's (bus * compare / ARR: what the dead time and the diodes
// changed, after whatever compensation the firmware put into the compare value), and the leg
// current at the high switch's and the low switch's turn-off edges and at the interval's middle.
// A host diagnostic of the inverter model; the trace and the metrics do not depend on it.
#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "sim/emulator.h"

namespace hinf::sim {

class InverterRecord {
 public:
  // Creates out_dir/inverter.csv with its header; throws ConfigError when it cannot be written.
  explicit InverterRecord(const std::string& out_dir);
  // After a period: the row of an interval completed in it (if any).
  void period(const Emulator& emu);
  void close() { csv_.close(); }

 private:
  std::ofstream csv_;
  std::uint64_t seen_ = 0;
};

}  // namespace hinf::sim
