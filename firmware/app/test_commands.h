// Test-only console commands (fault injection). The build links one of two implementations:
// app/test_commands.cpp (host and test builds, option HINF_TEST_COMMANDS=ON) or
// app/test_commands_off.cpp (the target image: no test command exists there). MAIN LOOP only.
#pragma once

namespace hinf::app {

// A test-only command (`inject table_bitflip <w> <b>`); true if `tok[0]` was one (reply sent).
bool test_command(char* const* tok, int nt);

}  // namespace hinf::app
