// Planted for firmware.layers_selftest: foc/ sits below control/.
#include "control/law.h"
#include "fixed/q.h"
