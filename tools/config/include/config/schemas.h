// The one definition of every config file kind: config/motors, config/boards, config/designs,
// config/scenarios (keys, types, units, ranges, defaults, what each means). Every reader checks
// its files against these; config/README.md shows them (`hinf_config keys KIND`).
#pragma once

#include <string>

#include "config/reader.h"

namespace hinf::config {

const Schema& motor_schema();
const Schema& board_schema();
const Schema& design_schema();
const Schema& scenario_schema();
// By kind ("motor", "board", "design", "scenario"); nullptr when there is none.
const Schema* schema_of(const std::string& kind);

// The key reference of a schema as a markdown table (config/README.md).
std::string keys_markdown(const Schema& s);

}  // namespace hinf::config
