// The emulator's fault names (host_sim/include/sim/fault_names.h: scenario [expect] fault, run
// outcomes) are the firmware's one fault table (firmware/drive/state.cpp), code by code.
#include <gtest/gtest.h>

#include <string>

#include "drive/state.h"
#include "sim/fault_names.h"

TEST(FaultNames, EmulatorAndFirmwareNameEveryCodeAlike) {
  ASSERT_EQ(hinf::sim::kFaultNameCount, hinf::drive::kFaultCodeCount);
  for (std::uint8_t k = 0; k < hinf::drive::kFaultCodeCount; ++k) {
    EXPECT_EQ(hinf::sim::fault_name(k), hinf::drive::fault_name(static_cast<hinf::drive::FaultCode>(k))) << "code " << int{k};
  }
  EXPECT_EQ(std::string(hinf::drive::fault_name(static_cast<hinf::drive::FaultCode>(200))), "unknown");
}
