// Console `info` (what is on the board: firmware version, git hash, build date, board, design,
// motor, the gain tables' CRCs) and `help` (the console commands). MAIN LOOP only.
#pragma once

#include "app/app_state.h"

namespace hinf::app {

// true if tok[0] was `info` or `help` (reply sent).
bool info_command(const App& a, char* const* tok, int nt);

}  // namespace hinf::app
