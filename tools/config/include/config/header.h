// The firmware's compile-time constants from a motor or board file: the text of
// generated/motor/motor_config.h and generated/board/board_config.h (doubles are for constexpr
// scaling only; the firmware uses no floating point at run time).
#pragma once

#include <string>

#include "config/board.h"
#include "config/motor.h"

namespace hinf::config {

std::string motor_header(const Motor& m);
std::string board_header(const Board& b);

// Shortest text that reads back as the same double, in Python's repr() style (0.00359, 1.1e-06,
// 170000000.0): a generated constant is the file's value exactly.
std::string repr(double v);

}  // namespace hinf::config
