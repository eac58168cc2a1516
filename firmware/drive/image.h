// The control designs this image carries: the build's image/image_config.h (CMake
// hinf_image_config, firmware/CMakeLists.txt). The host, the emulator and the QEMU replay carry
// every design; a board image the ones its hardware runs (hal/stm32g4/README.md). A design left
// out is `if constexpr`-ed away wherever the drive dispatches on the design (its law, RUN stage,
// scheduling and table are not in the image), and `design` refuses it.
#pragma once

#include "drive/state.h"
#include "image/image_config.h"

namespace hinf::drive {

constexpr bool in_image(Design d) {
  switch (d) {
    case Design::pi: return image::kPi;
    case Design::paper:
    case Design::paper_without_hinf: return image::kPaper;
    case Design::robust: return image::kRobust;
    case Design::robust_adapt: return image::kRobustAdapt;
  }
  return false;
}

// The power-on design without a position sensor (or without pi): the first sensorless design the
// image carries.
constexpr Design kSensorlessDefault =
    image::kRobust ? Design::robust : (image::kRobustAdapt ? Design::robust_adapt : Design::paper);
static_assert(image::kRobust || image::kRobustAdapt || image::kPaper || image::kPi, "an image carries a design");

}  // namespace hinf::drive
