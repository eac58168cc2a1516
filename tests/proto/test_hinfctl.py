#!/usr/bin/python3
"""tools/hinfctl.py and the telemetry part of tools/hinfproto.py without a drive.

usage: test_hinfctl.py
  1. telemetry by field name: the CSV columns, unit conversions, the unknown angle error, a
     longer frame (a firmware with one more field) read for the fields hinfproto knows;
  2. the frame size on the wire (59 bytes for the 50-byte telemetry payload) and the serial
     link's capacity: a rate above it warns on a serial port, not on a pty or TCP;
  3. every fault code of the firmware (firmware/drive/state.h) has a name in hinfproto;
  4. exit status 2 and a message (no traceback) for bad usage, no --port, a missing device.
Exits non-zero with a message on the first difference.
"""
import contextlib
import io
import os
import re
import struct
import subprocess
import sys

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools")
sys.path.insert(0, TOOLS)
import hinfctl  # noqa: E402
import hinfproto as hp  # noqa: E402


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


class FakeLink:
    def __init__(self, serial, port="/dev/ttyACM0"):
        self.ser = object() if serial else None
        self.port = port
        self.baud = 115200
        self.sent = []

    def is_pseudo_terminal(self):
        return self.port.startswith("/dev/pts/")

    def request(self, t, payload=b""):
        self.sent.append((t, payload))
        return b""


def warning_of(link, rate):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        dec = hinfctl.set_telemetry(link, {"f_pwm_Hz": 20000, "min_telemetry_decimation": 20}, rate, None)
    return dec, err.getvalue()


def main():
    if len(sys.argv) > 1:  # no arguments: --help says what it checks
        help_ = sys.argv[1:] in (["--help"], ["-h"])
        print(__doc__, file=sys.stdout if help_ else sys.stderr)
        sys.exit(0 if help_ else 2)
    # 1. by name
    expect = ["t_s", "i_d_A", "i_q_A", "v_d_V", "v_q_V", "omega_hat_rpm", "omega_ref_rpm", "theta_hat_rad", "v_bus_V",
              "state", "fault", "angle_err_rad", "r_hat_ohm", "l_hat_H"]
    if hp.telemetry_columns() != expect:
        fail("telemetry columns %s" % hp.telemetry_columns())
    raw = {"period": 40000, "i_d_uA": -1500, "i_q_uA": 250000, "v_d_mV": -120, "v_q_mV": 4500,
           "omega_hat_mrad_s": 104720, "omega_ref_mrad_s": 104720, "theta_hat_q32": 2**31, "v_bus_mV": 48000,
           "state": 3, "fault": 0, "angle_err_urad": hp.I32_UNKNOWN, "r_hat_mohm": 4300, "l_hat_nH": 3590000}
    p = hp.pack_telemetry(raw)
    row = hp.telemetry_row(hp.unpack_telemetry(p), 20000.0)
    checks = {"t_s": 2.0, "i_d_A": -1.5e-3, "i_q_A": 0.25, "v_d_V": -0.12, "v_q_V": 4.5, "omega_hat_rpm": 1000.0,
              "theta_hat_rad": 3.141592653589793, "v_bus_V": 48.0, "r_hat_ohm": 4.3, "l_hat_H": 3.59e-3}
    for k, v in checks.items():
        if abs(row[k] - v) > 1e-3 * max(1.0, abs(v)):  # 104720 mrad/s is 1000.0 rpm to 3e-6
            fail("%s = %r, expected %r" % (k, row[k], v))
    if row["angle_err_rad"] is not None or row["state"] != 3:
        fail("unknown angle error / state: %r %r" % (row["angle_err_rad"], row["state"]))
    longer = hp.unpack_telemetry(p + struct.pack("<i", 777))  # a field this module does not know yet
    if longer != hp.unpack_telemetry(p):
        fail("a longer frame is not read for its known fields")
    try:
        hp.unpack_telemetry(p[:-1])
        fail("a short telemetry payload was accepted")
    except ValueError:
        pass
    if not all(c in hinfctl.CSV_COLUMNS for c in ("seq", "omega_hat_rpm", "angle_err_rad")):
        fail("CSV columns %s" % hinfctl.CSV_COLUMNS)
    if [hinfctl.column_panel(c) for c in ("omega_enc_rpm", "i_ref_A", "v_d_V", "v_bus_V", "angle_err_rad")] != \
            ["speed", "current", "voltage", None, "angle"]:
        fail("plot panels by unit")

    # 2. wire size and the link's capacity: 59 bytes, 115200 / 10 / 59 = 195.3 frames/s
    if hp.wire_bytes(hp.TELEMETRY_BYTES) != 59 or len(hp.encode_frame(hp.TELEMETRY, 0, p)) != 59:
        fail("telemetry frame on the wire: %d bytes" % hp.wire_bytes(hp.TELEMETRY_BYTES))
    if hp.wire_bytes(hp.MAX_PAYLOAD) != 73:
        fail("largest frame %d bytes, firmware/proto says 73" % hp.wire_bytes(hp.MAX_PAYLOAD))
    dec, w = warning_of(FakeLink(True), 500)
    if dec != 40 or "about 195 frames/s" not in w or "--rate 195" not in w:
        fail("500 frames/s on 115200 baud: decimation %d, warning %r" % (dec, w))
    for link, rate in ((FakeLink(True), 150), (FakeLink(True, "/dev/pts/3"), 500), (FakeLink(False, "tcp:1:2"), 1000)):
        _, w = warning_of(link, rate)
        if w:
            fail("unexpected warning for %s at %g frames/s: %s" % (link.port, rate, w))

    # 3. every fault code of the firmware has a name in hinfproto (`status` prints it, not the number)
    with open(os.path.join(TOOLS, "..", "firmware", "drive", "state.h")) as f:
        src = f.read()
    body = src[src.index("enum class FaultCode"):]
    body = body[body.index("{") + 1:body.index("};")]
    codes = [int(m) for m in re.findall(r"=\s*(\d+)U?\s*,", body)]
    if codes != list(range(len(codes))) or len(hp.FAULT_TEXT) != len(codes):
        fail("FaultCode has %d codes (%s), hinfproto.FAULT_TEXT %d names" % (len(codes), codes, len(hp.FAULT_TEXT)))
    st = hinfctl.status_text({"state": 5, "fault": 12, "omega_ref_mrad_s": 0, "omega_hat_mrad_s": 0, "n_periods": 1,
                              "telemetry_decimation": 0})
    if "fault loss of synchronism" not in st:
        fail("status of fault 12: " + st)

    # 4. usage and connection errors: exit 2, one line, no traceback
    ctl = [sys.executable, os.path.join(TOOLS, "hinfctl.py")]
    for args, needle in ((["status"], "--port is required"), (["--port", "/dev/no_such_tty", "status"], "no such device"),
                         (["--port", "tcp:127.0.0.1:x", "status"], "expected tcp:HOST:PORT"),
                         (["--port", "tcp:127.0.0.1:1", "plot", "--window", "0"], "--window"), (["bogus"], "invalid choice")):
        r = subprocess.run(ctl + args, capture_output=True, text=True, timeout=30)
        if r.returncode != 2 or needle not in r.stderr or "Traceback" in r.stderr:
            fail("hinfctl %s: exit %d: %s" % (" ".join(args), r.returncode, r.stderr))
    r = subprocess.run(ctl + ["--help"], capture_output=True, text=True, timeout=30)
    if r.returncode != 0 or "Exit status" not in r.stdout:
        fail("hinfctl --help: exit %d" % r.returncode)
    print("ok: telemetry by name, 59-byte frames (195 frames/s at 115200 baud), %d fault names, usage errors exit 2"
          % len(hp.FAULT_TEXT))


if __name__ == "__main__":
    main()
