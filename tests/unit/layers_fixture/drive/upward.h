// Planted for firmware.layers_selftest: drive/ must not include app/, nor the HAL contract (drive is hardware-free).
#include "app/frames.h"
#include "hal/hal.h"
#include "control/law.h"
