// Planted for firmware.layers_selftest: no firmware folder includes the emulator or leaves the tree.
#include "sim/emulator.h"
#include "../../host_sim/src/runner.h"
#include "board/board_config.h"
