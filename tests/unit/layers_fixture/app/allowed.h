// firmware.layers_selftest: app/ may include every lower layer and the HAL contract (not counted).
#include <atomic>
#include "drive/step.h"
#include "hal/hal.h"
#include "proto/proto.h"
#include "allowed.h"
