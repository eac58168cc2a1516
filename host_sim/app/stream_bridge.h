// `hil run --tcp <port> | --pty`: the firmware's HAL byte stream on a loopback TCP port
// (127.0.0.1, several clients) and/or a pseudo-terminal, paced against the wall clock so a
// client (tools/hinfctl.py, a terminal) can interact while the emulation runs.
//
//  * Output: every byte the firmware writes goes to every client. Telemetry frames get the
//    emulator's true angle error (theta - theta_hat at the latched ISR, microradians, while the
//    drive runs) written into their angle_err_urad field (re-encoded, same seq).
//  * Input: each client's bytes are forwarded to the firmware only in whole units (a console
//    line up to '\n', or a frame up to its closing 0x00; stream_units.h), so two clients never
//    interleave; a line longer than the firmware's is discarded whole and answered to its sender.
//    One client at a time controls the drive; the others may read and may always stop
//    (stream_units.h: Arbiter).
//  * Pacing: emulated time advances at `realtime` x the wall clock (0: as fast as possible);
//    sockets are serviced every millisecond of emulated time.
#pragma once

#include <memory>
#include <string>

#include "sim/runner.h"

namespace hinf::sim {

struct BridgeOptions {
  int tcp_port = -1;      // -1: no TCP; 0: an ephemeral port (printed)
  bool pty = false;
  double realtime = 1.0;  // emulated seconds per wall-clock second; 0 = unpaced
};

// Opens the listeners and prints "hil: stream on tcp:127.0.0.1:<port>" / "hil: stream on
// pty:<path>" on stderr. Throws ConfigError when a port or the pty cannot be opened.
std::unique_ptr<StreamBridge> make_stream_bridge(const BridgeOptions& o);

}  // namespace hinf::sim
