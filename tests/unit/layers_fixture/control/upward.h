// Planted for firmware.layers_selftest: control/ must not include app/ or drive/.
#include "app/app_state.h"
#include "drive/step.h"
#include "control/law.h"
