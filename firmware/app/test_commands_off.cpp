// The target image's test_commands.h: no test-only command (HINF_TEST_COMMANDS=OFF). MAIN LOOP.
#include "app/test_commands.h"

namespace hinf::app {

bool test_command(char* const*, int) { return false; }

}  // namespace hinf::app
