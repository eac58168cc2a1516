// Planted for firmware.layers_selftest: no firmware folder includes a HAL back end.
#include "hal_host/registers.h"
#include <cstdint>
