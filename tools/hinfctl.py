#!/usr/bin/python3
"""hinfctl: host CLI for the hinf-drive framed protocol (firmware/proto/README.md).

Talks to the emulator (`hil run ... --tcp PORT` or `--pty`) or to a board's serial port (pyserial,
Debian python3-serial; the firmware's UART runs 115200 baud 8N1).

  hinfctl ports
  hinfctl --port tcp:127.0.0.1:5555 status
  hinfctl --port /dev/ttyACM0 speed 1500
  hinfctl --port tcp:127.0.0.1:5555 telemetry --rate 200 --duration 5 --csv run.csv
  hinfctl --port tcp:127.0.0.1:5555 plot --rate 100 --window 5
  hinfctl --port tcp:127.0.0.1:5555 dump > drive.toml       # the named parameters, SI units
  hinfctl --port tcp:127.0.0.1:5555 restore drive.toml --save
  hinfctl --port /dev/ttyACM0 identify --pole-pairs 7 --out motor.toml

Exit status: 0 done; 1 internal error; 2 bad usage, no connection (no such port, not a serial
port); 3 the drive refused (error reply, its code printed), did not answer within --timeout, or
closed the connection (`telemetry` and `plot` write the files of what arrived);
4 a check failed (`wait`: the state was not reached in time); 128 + N interrupted by signal N
(130: Ctrl-C; `telemetry` and `plot` still write their files).
"""
import argparse
import csv
import math
import os
import random
import select
import socket
import sys
import time

# the codec: next to this file (the source tree), or installed in <prefix>/lib/hinf-drive
_here = os.path.dirname(os.path.realpath(__file__))
sys.path[:0] = [_here, os.path.join(_here, "..", "lib", "hinf-drive")]
import hinfproto as hp  # noqa: E402

RPM_TO_MRAD_S = 2 * math.pi / 60 * 1000.0
BAUD = 115200  # the firmware's UART (hal/stm32g4: kBaud)
EXIT_OK, EXIT_INTERNAL, EXIT_USAGE, EXIT_RUN_FAILED, EXIT_CHECK_FAILED = 0, 1, 2, 3, 4


class CliError(Exception):
    """Bad usage or no connection (exit 2)."""


class LinkClosed(Exception):
    """The drive's end closed the connection while a command ran (exit 3; `telemetry` and `plot`
    write the files of what arrived first)."""


class Refused(Exception):
    """An error reply (exit 3)."""


class Timeout(Exception):
    """No reply, no telemetry (exit 3)."""


class CheckFailed(Exception):
    """The drive answered, but not what was asked for (exit 4)."""


def import_serial():
    try:
        import serial  # noqa: F401
        import serial.tools.list_ports  # noqa: F401
    except ImportError as e:
        raise CliError("pyserial is not importable (%s): install Debian's python3-serial and run hinfctl with "
                       "/usr/bin/python3" % e)
    return serial


class Link:
    """A byte stream to the drive: tcp:HOST:PORT, or a serial device (pyserial)."""

    def __init__(self, port, baud, timeout):
        self.timeout = timeout
        self.port = port
        self.baud = baud
        self.sock = None
        self.ser = None
        self.decoder = hp.Decoder()
        self.pending = []  # frames received but not consumed yet
        self.text = bytearray()
        self.seq = random.randrange(256)
        self.lost = 0
        self.long_frames = 0  # telemetry with more fields than hinfproto knows
        if port.startswith("tcp:"):
            try:
                _, host, p = port.split(":")
                self.sock = socket.create_connection((host, int(p)), timeout=timeout)
            except ValueError:
                raise CliError("--port %s: expected tcp:HOST:PORT" % port)
            except OSError as e:
                raise CliError("--port %s: cannot connect: %s" % (port, e))
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.sock.setblocking(False)
            return
        serial = import_serial()
        if not os.path.exists(port):
            raise CliError("--port %s: no such device (serial ports here: %s)" % (port, ", ".join(
                p.device for p in serial.tools.list_ports.comports()) or "none; try `hinfctl ports`"))
        try:
            # raw 8N1, no flow control, non-blocking reads (select on its descriptor)
            self.ser = serial.Serial(port, baudrate=baud, bytesize=8, parity="N", stopbits=1, timeout=0,
                                     write_timeout=timeout, xonxoff=False, rtscts=False)
        except ValueError as e:
            raise CliError("--baud %d: %s" % (baud, e))
        except serial.SerialException as e:
            raise CliError("--port %s: not a serial port, or it cannot be opened (%s)" % (port, e))

    def is_pseudo_terminal(self):
        return self.ser is not None and os.path.realpath(self.port).startswith("/dev/pts/")

    def close(self):
        if self.sock:
            self.sock.close()
        if self.ser:
            self.ser.close()

    def fileno(self):
        return self.sock.fileno() if self.sock else self.ser.fileno()

    def write(self, data):
        end = time.monotonic() + self.timeout
        while data:
            if time.monotonic() > end:
                raise Timeout("write timed out after %.1f s" % self.timeout)
            try:
                n = self.sock.send(data) if self.sock else self.ser.write(data)
            except (BlockingIOError, InterruptedError):
                n = 0
            except OSError as e:
                raise CliError("--port %s: write failed: %s" % (self.port, e))
            data = data[n or 0:]
            if data:
                select.select([], [self.fileno()], [], 0.05)

    def poll(self, wait_s):
        """Reads what arrives within wait_s; queues frames, keeps console text."""
        r, _, _ = select.select([self.fileno()], [], [], max(wait_s, 0))
        if not r:
            return
        try:
            data = self.sock.recv(65536) if self.sock else self.ser.read(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            raise LinkClosed("--port %s: read failed: %s" % (self.port, e))
        if self.sock and not data:
            raise LinkClosed("the connection was closed by the other side")
        for ev in self.decoder.feed(data):
            if ev[0] == "frame":
                self.pending.append(ev[1])
            elif ev[0] == "text":
                self.text.append(ev[1])

    def next_frame(self, until):
        while not self.pending:
            left = until - time.monotonic()
            if left <= 0:
                return None
            self.poll(min(left, 0.1))
        return self.pending.pop(0)

    def request(self, msg_type, payload=b""):
        """Sends a request, returns the response payload; raises Refused on an error reply."""
        self.seq = (self.seq + 1) & 0xFF
        seq = self.seq
        self.write(hp.encode_frame(msg_type, seq, payload))
        until = time.monotonic() + self.timeout
        while True:
            f = self.next_frame(until)
            if f is None:
                raise Timeout("no reply to request 0x%02x within %.1f s" % (msg_type, self.timeout))
            if f.seq != seq:
                continue
            if f.type == (msg_type | hp.RESPONSE_BIT):
                return f.payload
            if f.type == hp.ERROR and len(f.payload) == 3 and f.payload[0] == msg_type:
                e = hp.unpack_error(f.payload)
                detail = ""
                if e["code"] == 5 and e["detail"] < len(hp.STATE_TEXT):
                    detail = " (drive is %s)" % state_text(e["detail"])
                raise Refused("refused: %s%s" % (e["text"], detail))


def state_text(code):
    return hp.STATE_TEXT[code] if code < len(hp.STATE_TEXT) else str(code)


def status_text(s):
    return ("state %s fault %s ref %.1f rpm speed %.1f rpm n %d telemetry %s"
            % (state_text(s["state"]),
               hp.FAULT_TEXT[s["fault"]] if s["fault"] < len(hp.FAULT_TEXT) else s["fault"],
               s["omega_ref_mrad_s"] / RPM_TO_MRAD_S, s["omega_hat_mrad_s"] / RPM_TO_MRAD_S, s["n_periods"],
               "off" if s["telemetry_decimation"] == 0 else "every %d periods" % s["telemetry_decimation"]))


def speed_mrad(args):
    v = args.value * 1000.0 if args.rad_s else args.value * RPM_TO_MRAD_S
    if not abs(v) <= hp.MAX_SPEED_MRAD_S:
        raise CliError("speed %g %s: outside +-%g rad/s" % (args.value, "rad/s" if args.rad_s else "rpm",
                                                           hp.MAX_SPEED_MRAD_S / 1000.0))
    return int(round(v))


def set_telemetry(link, info, rate_hz, decimation):
    """Sets the telemetry rate (frames per emulated/real second, or every N periods) and returns
    the decimation; warns when a serial link cannot carry that many frames."""
    if decimation is None:
        decimation = int(round(info["f_pwm_Hz"] / rate_hz)) if rate_hz > 0 else 0
        if rate_hz > 0:
            decimation = max(decimation, info["min_telemetry_decimation"])
    if decimation > 0 and link.ser is not None and not link.is_pseudo_terminal():
        frames_s = info["f_pwm_Hz"] / decimation
        nbytes = hp.wire_bytes(hp.TELEMETRY_BYTES)
        capacity = link.baud / 10.0 / nbytes  # 8N1: 10 bits per byte
        if frames_s > capacity:
            print("hinfctl: warning: %.0f telemetry frames/s of %d bytes need %.0f baud; the link at %d baud carries "
                  "about %.0f frames/s: frames will be lost (counted by the sequence gaps); ask for --rate %d or less"
                  % (frames_s, nbytes, frames_s * nbytes * 10, link.baud, capacity, int(capacity)), file=sys.stderr)
    link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(decimation))
    return decimation


# telemetry CSV: time, sequence number, state, fault, then every other frame field by name
CSV_COLUMNS = ["t_s", "seq", "state", "fault"] + [c for c in hp.telemetry_columns() if c not in ("t_s", "state", "fault")]


def telemetry_rows(link, f_pwm, until, idle_s=None):
    """Yields {column: value} per telemetry frame until `until` (monotonic time); with idle_s,
    yields None whenever idle_s passes without a frame (a caller that redraws). Counts lost
    frames by sequence gaps."""
    last_seq = None
    while True:
        now = time.monotonic()
        if now >= until:
            return
        f = link.next_frame(min(until, now + idle_s) if idle_s else until)
        if f is None:
            if idle_s and time.monotonic() < until:
                yield None
                continue
            return
        if f.type != hp.TELEMETRY:
            continue
        if len(f.payload) < hp.TELEMETRY_BYTES:
            continue  # not a frame of this protocol version's layout
        link.long_frames += len(f.payload) > hp.TELEMETRY_BYTES
        if last_seq is not None:
            link.lost += (f.seq - last_seq - 1) & 0xFF
        last_seq = f.seq
        row = hp.telemetry_row(hp.unpack_telemetry(f.payload), f_pwm)
        row["seq"] = f.seq
        row["state"] = state_text(row["state"])
        yield row


def csv_cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return "%.6g" % v
    return v


def default_name(ext):
    return time.strftime("hinfctl-plot-%Y%m%d-%H%M%S") + ext


# ---- live plot --------------------------------------------------------------------------------

def column_panel(col):
    """The panel a telemetry column is drawn on (by its name's unit), or None."""
    if col.endswith("_rpm"):
        return "speed"
    if col.endswith("_A"):
        return "current"
    if col.endswith("_V") and col != "v_bus_V":
        return "voltage"
    if col.endswith("_err_rad"):
        return "angle"
    return None


LABELS = {"omega_ref_rpm": "ω* (reference)", "omega_hat_rpm": r"$\hat\omega$ (the drive's: encoder or estimate)",
          "omega_rpm": "ω (encoder)",
          "i_d_A": "i_d", "i_q_A": "i_q", "i_ref_A": "i*", "v_d_V": "v_d", "v_q_V": "v_q",
          "angle_err_rad": r"$\theta - \hat\theta$ (emulator)"}


class LivePlot:
    """Four panels over a rolling window: speeds (rpm), currents (A), voltages (V, with the
    inverter's linear limit v_bus/sqrt(3)), angle error (rad, where the emulator knows it). Every
    telemetry column goes to the panel its unit names (column_panel), so a field the firmware
    adds to the frame appears without a change here."""

    def __init__(self, plt, window_s, title):
        self.plt = plt
        self.window = window_s
        self.fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
        self.ax = dict(zip(("speed", "current", "voltage", "angle"), axes))
        for name, unit in (("speed", "speed (rpm)"), ("current", "current (A)"), ("voltage", "voltage (V)"),
                           ("angle", "angle error (rad)")):
            self.ax[name].set_ylabel(unit)
            self.ax[name].grid(True, lw=0.3)
        self.ax["angle"].set_xlabel("t (s, drive time)")
        self.fig.suptitle(title, fontsize=10)
        self.lines = {}
        self.rows = []

    def add(self, row):
        self.rows.append(row)
        t0 = row["t_s"] - self.window
        k = 0
        while k < len(self.rows) and self.rows[k]["t_s"] < t0:
            k += 1
        if k:
            del self.rows[:k]

    def _line(self, key, panel, **style):
        if key not in self.lines:
            (self.lines[key],) = self.ax[panel].plot([], [], lw=0.9, label=LABELS.get(key, key), **style)
            self.ax[panel].legend(loc="upper left", fontsize=7)
        return self.lines[key]

    def draw(self):
        if not self.rows:
            return
        t = [r["t_s"] for r in self.rows]
        nan = float("nan")
        for col in self.rows[-1]:
            panel = column_panel(col)
            if panel is None or all(r.get(col) is None for r in self.rows):
                continue
            style = {"ls": "--", "color": "k"} if col == "omega_ref_rpm" else {}
            self._line(col, panel, **style).set_data(t, [nan if r.get(col) is None else r[col] for r in self.rows])
        if "v_bus_V" in self.rows[-1]:
            self._line("limit v_bus/√3", "voltage", ls="--", color="tab:red").set_data(
                t, [r["v_bus_V"] / math.sqrt(3) for r in self.rows])
        for a in self.ax.values():
            a.relim()
            a.autoscale_view()
        self.ax["speed"].set_xlim(max(t[0], t[-1] - self.window), max(t[-1], t[0] + 1e-3))
        self.fig.tight_layout(rect=(0, 0, 1, 0.97))  # the tick labels change with the data


def run_plot(link, args, info):
    headless = args.headless or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    try:
        import matplotlib

        if headless:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        raise CliError("plot: matplotlib is not importable (%s): install Debian's python3-matplotlib and run hinfctl "
                       "with /usr/bin/python3" % e)
    csv_path = args.csv or default_name(".csv")
    png_path = args.png or (os.path.splitext(csv_path)[0] + ".png" if headless else None)
    f_pwm = float(info["f_pwm_Hz"])
    lp = LivePlot(plt, args.window, "hinfctl plot: %s (%s, f_pwm %d Hz)" % (args.port, info["name"], info["f_pwm_Hz"]))
    if not headless:
        plt.ion()
        plt.show(block=False)
    dec = set_telemetry(link, info, args.rate, None)
    n = 0
    interrupted = False
    closed = None
    until = time.monotonic() + (args.duration if args.duration > 0 else 1e9)
    with open(csv_path, "w", newline="") as out:
        w = csv.writer(out)
        w.writerow(CSV_COLUMNS)
        last_draw = 0.0
        try:
            for row in telemetry_rows(link, f_pwm, until, idle_s=0.05):
                if row is not None:
                    w.writerow([csv_cell(row.get(c)) for c in CSV_COLUMNS])
                    out.flush()  # the file follows the plot (a reader may tail it)
                    lp.add(row)
                    n += 1
                now = time.monotonic()
                if not headless and now - last_draw > 0.1:
                    last_draw = now
                    if not plt.fignum_exists(lp.fig.number):
                        break  # the window was closed
                    lp.draw()
                    lp.fig.canvas.draw_idle()
                    lp.fig.canvas.flush_events()
        except KeyboardInterrupt:
            interrupted = True
        except LinkClosed as e:  # the drive or the emulator went away: the plot of what came
            closed = e
    try:
        if closed is None:
            link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(0))
    except (Refused, Timeout, CliError, LinkClosed):
        pass  # the files matter more than switching the stream off
    lp.draw()
    if png_path:
        lp.fig.savefig(png_path, dpi=100)
    print("plot: %d frames (every %d periods), %d lost; %s%s" % (n, dec, link.lost, csv_path,
                                                               ", " + png_path if png_path else ""), file=sys.stderr)
    if closed is not None:
        raise LinkClosed("%s after %d frames (the files are written)" % (closed, n))
    if interrupted:
        return 128 + 2
    if n == 0:
        raise Timeout("no telemetry frame arrived (is the drive's stream reaching %s?)" % args.port)
    return EXIT_OK


# ---- named parameters ------------------------------------------------------------------------

def read_params(link):
    """Every named parameter of the drive (param_info by index)."""
    first = hp.unpack_param_info(link.request(hp.PARAM_INFO, hp.pack_param_info(0)))
    out = [first]
    for k in range(1, first["count"]):
        out.append(hp.unpack_param_info(link.request(hp.PARAM_INFO, hp.pack_param_info(k))))
    return out


def param_text(p, counts):
    """A value of parameter p in its unit ("on"/"off" for a switch)."""
    if p["flags"] & hp.PARAM_ON_OFF:
        return "on" if counts else "off"
    return "%.*f" % (p["decimals"], counts / 10 ** p["decimals"])


def param_counts(p, value, where):
    """A user value (number, or on/off for a switch) -> counts; CliError naming where and the range."""
    rng = "[%s, %s] %s" % (param_text(p, p["min"]), param_text(p, p["max"]), p["unit"])
    if p["flags"] & hp.PARAM_ON_OFF:
        v = {"on": 1, "off": 0, "1": 1, "0": 0, "true": 1, "false": 0}.get(str(value).lower())
        if v is None:
            raise CliError("%s: %s = %r: expected on or off" % (where, p["name"], value))
        return v
    try:
        if isinstance(value, bool):
            raise ValueError
        c = int(round(float(value) * 10 ** p["decimals"]))
    except (TypeError, ValueError):
        raise CliError("%s: %s = %r: expected a number in %s" % (where, p["name"], value, rng))
    if not p["min"] <= c <= p["max"]:
        raise CliError("%s: %s = %s outside %s" % (where, p["name"], value, rng))
    return c


def find_param(params, name, where):
    for p in params:
        if p["name"] == name:
            return p
    raise CliError("%s: unknown parameter '%s' (the drive has: %s)" % (where, name, ", ".join(q["name"] for q in params)))


def set_param(link, p, counts):
    try:
        return hp.unpack_param_set(link.request(hp.PARAM_SET, hp.pack_param_set(p["index"], counts)))["value"]
    except Refused as e:
        raise Refused("%s: %s" % (p["name"], e))


def dump_toml(params, info):
    lines = ["# hinf-drive parameters (hinfctl dump; firmware %s, protocol %d). Values in SI units;" % (info["name"],
                                                                                                     info["version"]),
             "# `hinfctl restore <file> [--save]` sets them. Read-only values (fixed by the build) are comments.",
             "[params]"]
    for p in params:
        rng = "[%s, %s]" % (param_text(p, p["min"]), param_text(p, p["max"]))
        v = param_text(p, p["value"])
        v = '"%s"' % v if p["flags"] & hp.PARAM_ON_OFF else v
        note = "%s, range %s, default %s" % (p["unit"], rng, param_text(p, p["default"]))
        if p["flags"] & hp.PARAM_READ_ONLY:
            lines.append("# %s = %s  # %s, read-only" % (p["name"], v, p["unit"]))
        else:
            lines.append("%s = %s  # %s" % (p["name"], v, note))
    return "\n".join(lines) + "\n"


def restore(link, path, save):
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        raise CliError("restore needs Python 3.11 (tomllib)")
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except OSError as e:
        raise CliError("%s: %s" % (path, e.strerror))
    except tomllib.TOMLDecodeError as e:
        raise CliError("%s: not TOML: %s" % (path, e))
    table = doc.get("params")
    extra = [k for k in doc if k != "params"]
    if not isinstance(table, dict) or extra:
        raise CliError("%s: expected one [params] table%s" % (path, " (found: %s)" % ", ".join(extra) if extra else ""))
    params = read_params(link)
    todo = []
    for name, value in table.items():  # every value checked before anything is sent
        p = find_param(params, name, path)
        if p["flags"] & hp.PARAM_READ_ONLY:
            raise CliError("%s: %s is read-only on the drive (fixed by the build)" % (path, name))
        todo.append((p, param_counts(p, value, path)))
    for p, c in todo:
        got = set_param(link, p, c)
        print("ok set %s %s %s" % (p["name"], param_text(p, got), "" if p["flags"] & hp.PARAM_ON_OFF else p["unit"]))
    if save:
        s = hp.unpack_param_save(link.request(hp.PARAM_SAVE))
        print("ok save (flash copy %d, seq %d)" % (s["copy"], s["seq"]))
    print("restored %d parameters from %s" % (len(todo), path), file=sys.stderr)


def fault_text(f):
    s = ("latched %s; last fault %s (%s) detail %d, state before %s, n %d, i_a %.3f A, i_b %.3f A, i_c %.3f A, "
         "bus %.2f V, speed %.1f rpm")
    return s % (f["latched_name"], f["name"], f["text"], f["detail"],
                hp.STATE_TEXT[f["state_before"]] if f["state_before"] < len(hp.STATE_TEXT) else f["state_before"],
                f["n_periods"], f["i_a_uA"] * 1e-6, f["i_b_uA"] * 1e-6, f["i_c_uA"] * 1e-6, f["v_bus_mV"] * 1e-3,
                f["omega_mrad_s"] / RPM_TO_MRAD_S)



# ---- command line -----------------------------------------------------------------------------

def build_parser():
    ap = argparse.ArgumentParser(prog="hinfctl", description=__doc__.split("\n\n")[0] + "\n\n" + __doc__.split("\n\n")[1],
                                 epilog=__doc__.split("\n\n")[-1], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--port", help="tcp:HOST:PORT (the emulator), or a serial device (/dev/ttyACM0; `hinfctl ports`)")
    ap.add_argument("--baud", type=int, default=BAUD, help="serial baud rate (default %d, the firmware's)" % BAUD)
    ap.add_argument("--timeout", type=float, default=2.0, help="reply timeout in seconds (default 2)")
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    sub.add_parser("ports", help="list the serial ports (no --port needed)")
    sub.add_parser("info", help="protocol version, PWM rate, firmware name")
    sub.add_parser("start", help="start the drive (as the console's `run`)")
    sub.add_parser("stop", help="stop the drive")
    sub.add_parser("clear", help="clear a latched fault")
    sub.add_parser("estop", help="emergency stop: gates off at the next period (any client may send it)")
    kp = sub.add_parser("keepalive", help="command keep-alive: fault the drive if no valid frame within <ms> (0 = off)")
    kp.add_argument("ms", type=int)
    sp = sub.add_parser("speed", help="set the speed: a jerk-limited move while running, else the next start's target")
    sp.add_argument("value", type=float, help="speed in rpm (or rad/s with --rad-s)")
    sp.add_argument("--rad-s", action="store_true", help="the value is in rad/s")
    rp = sub.add_parser("ref", help="select the reference profile (idle or fault only)")
    rp.add_argument("profile", choices=["zero", "paper31-rpm", "paper31-rad_s", "constant"])
    rp.add_argument("value", type=float, nargs="?", default=None,
                    help="paper31: scale (default 1); constant: speed in rpm")
    sub.add_parser("status", help="state, fault, reference and speed")
    sub.add_parser("params", help="parameters (PWM rate, motor, limits, reference configuration)")
    sub.add_parser("counters", help="rejected frames per reason and other protocol counters")
    tp = sub.add_parser("telemetry", help="set the telemetry rate; record it to CSV for a while")
    tp.add_argument("--rate", type=float, default=None, help="frames per second (0 = off)")
    tp.add_argument("--decimation", type=int, default=None, help="one frame every N PWM periods (0 = off)")
    tp.add_argument("--duration", type=float, default=0.0, help="record for S seconds (0: only set the rate)")
    tp.add_argument("--csv", default=None, help="CSV file to write (default: stdout)")
    tp.add_argument("--keep", action="store_true", help="leave telemetry on at the end (default: off)")
    pp = sub.add_parser("plot", help="live plot of the telemetry (rolling window) and a CSV of what it showed",
                        description="Draws speed (ω*, ω̂, ω with an encoder field), currents (i_d, i_q, i* when the "
                                    "frame has them), voltages (v_d, v_q, v_bus/√3) and the angle error (where the "
                                    "emulator fills it in) as the telemetry streams; every frame goes to the CSV. "
                                    "Without a display (or with --headless) it draws once at the end into the PNG. "
                                    "Ends after --duration, when the window is closed, or on Ctrl-C (files written).")
    pp.add_argument("--rate", type=float, default=100.0, help="telemetry frames per second (default 100)")
    pp.add_argument("--window", type=float, default=5.0, help="seconds shown (default 5)")
    pp.add_argument("--duration", type=float, default=0.0, help="seconds (0: until the window closes or Ctrl-C)")
    pp.add_argument("--csv", default=None, help="CSV of every frame shown (default hinfctl-plot-<time>.csv)")
    pp.add_argument("--png", default=None, help="save the figure at the end (headless: default the CSV's name .png)")
    pp.add_argument("--headless", action="store_true", help="no window (matplotlib Agg): only the files")
    lp = sub.add_parser("live", help="live status line from the telemetry")
    lp.add_argument("--rate", type=float, default=50.0, help="telemetry frames per second (default 50)")
    lp.add_argument("--duration", type=float, default=0.0, help="seconds (0: until Ctrl-C)")
    ip = sub.add_parser("identify", help="measure the connected motor (idle only) and write its motor file")
    ip.add_argument("--pole-pairs", type=int, required=True, help="pole pairs of the motor (1..50)")
    ip.add_argument("--out", required=True, help="motor file to write (config/motors format)")
    ip.add_argument("--within", type=float, default=600.0, help="seconds to wait for the result (default 600)")
    sub.add_parser("dump", help="the named parameters as TOML (stdout), for `restore`")
    rs = sub.add_parser("restore", help="set the parameters of a TOML file written by `dump`")
    rs.add_argument("file", help="TOML file with a [params] table")
    rs.add_argument("--save", action="store_true", help="then save them to the drive's flash")
    gp = sub.add_parser("get", help="one named parameter")
    gp.add_argument("name")
    st = sub.add_parser("set", help="set one named parameter (SI units, as `params` lists them)")
    st.add_argument("name")
    st.add_argument("value", help="number, or on/off")
    sub.add_parser("save", help="save the parameters to the drive's flash (idle only)")
    sub.add_parser("fault", help="the latched fault and the last fault's snapshot, by name")
    wp = sub.add_parser("wait", help="wait until the drive reaches a state (exit 4 if it does not in time)")
    wp.add_argument("state", choices=hp.STATE_TEXT)
    wp.add_argument("--within", type=float, default=5.0, help="seconds (default 5)")
    return ap


def main(argv=None):
    ap = build_parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as e:  # argparse: 0 for --help, 2 for a usage error (message printed)
        return e.code if isinstance(e.code, int) else EXIT_USAGE
    if args.cmd == "telemetry" and args.rate is None and args.decimation is None:
        print("hinfctl telemetry: give --rate HZ or --decimation N", file=sys.stderr)
        return EXIT_USAGE
    for name in ("rate", "window", "duration", "within", "timeout"):
        v = getattr(args, name, None)
        positive = name in ("window", "timeout")
        if v is not None and not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
            print("hinfctl %s: --%s: expected a %s number, got %g" % (args.cmd, name, "positive" if positive else
                                                                       "non-negative", v), file=sys.stderr)
            return EXIT_USAGE
    try:
        if args.cmd == "ports":
            return list_ports()
        if not args.port:
            raise CliError("--port is required for `%s` (tcp:HOST:PORT or a serial device; `hinfctl ports`)" % args.cmd)
        link = Link(args.port, args.baud, args.timeout)
    except CliError as e:
        print("hinfctl: %s" % e, file=sys.stderr)
        return EXIT_USAGE
    try:
        return run(link, args)
    except (Refused, Timeout, LinkClosed) as e:
        print("hinfctl %s: %s" % (args.cmd, e), file=sys.stderr)
        return EXIT_RUN_FAILED
    except CheckFailed as e:
        print("hinfctl %s: %s" % (args.cmd, e), file=sys.stderr)
        return EXIT_CHECK_FAILED
    except CliError as e:
        print("hinfctl %s: %s" % (args.cmd, e), file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 128 + 2
    except BrokenPipeError:  # the output went to a pager / head that closed
        return EXIT_OK
    except Exception as e:  # a bug: say so, with what happened
        print("hinfctl %s: internal error: %s: %s" % (args.cmd, type(e).__name__, e), file=sys.stderr)
        return EXIT_INTERNAL
    finally:
        link.close()


def list_ports():
    serial = import_serial()
    ports = sorted(serial.tools.list_ports.comports(), key=lambda p: p.device)
    if not ports:
        print("no serial ports found (a board's ST-LINK appears as /dev/ttyACM<n>; the emulator: hil run --tcp/--pty)")
    for p in ports:
        print("%-16s %s%s" % (p.device, p.description, "  [%s]" % p.hwid if p.hwid and p.hwid != "n/a" else ""))
    return EXIT_OK
def text_lines(link, until):
    """Console lines (the firmware's text on the shared stream) as they arrive, until the deadline."""
    while time.monotonic() < until:
        link.poll(0.1)
        while b"\n" in link.text:
            line, _, rest = bytes(link.text).partition(b"\n")
            link.text = bytearray(rest)
            yield line.decode("ascii", "replace").strip()


def identify(link, args):
    """`identify <p>` on the console (firmware/app/identify.h): progress to stderr, the results into
    a motor file (written only when the firmware reports `ok identify done`)."""
    if not 1 <= args.pole_pairs <= 50:
        raise CliError("identify: --pole-pairs must be 1..50")
    link.text.clear()
    link.write(b"identify %d\n" % args.pole_pairs)
    res = {}
    for line in text_lines(link, time.monotonic() + args.within):
        if line.startswith("identify result "):
            f = line.split()
            res[f[2]] = (float(f[3]), float(f[5]))
        elif line.startswith("ok identify done"):
            salient = " salient" in line and "not salient" not in line
            write_motor_file(args.out, res, args.pole_pairs, salient)
            print("hinfctl identify: wrote %s" % args.out, file=sys.stderr)
            return 0
        elif line.startswith("err"):
            raise Refused(line)
        if line:
            print(line, file=sys.stderr)
    raise Timeout("no result within %.0f s" % args.within)


def write_motor_file(path, r, p, salient):
    need = ("R_ohm", "Ld_H", "Lq_H", "phi_Wb", "J_kgm2", "F_Nms")
    missing = [k for k in need if k not in r]
    if missing:
        raise Refused("identify: the firmware reported no %s" % ", ".join(missing))
    L = 0.5 * (r["Ld_H"][0] + r["Lq_H"][0])
    name = os.path.splitext(os.path.basename(path))[0]
    text = ("# Identified by the firmware (`identify %d` over hinfctl, firmware/app/identify.h).\n"
            "# Uncertainties (the firmware's own, statistical): %s\n"
            "# %s\n# KT_NmPerA is not measured: readers use 1.5 * pole_pairs * phi_Wb.\n"
            "[motor]\nname = \"%s\"\nR_ohm = %.6g\nL_H = %.6g\nphi_Wb = %.6g\npole_pairs = %d\nF_Nms = %.6g\nJ_kgm2 = %.6g\n"
            % (p, ", ".join("%s +- %.3g" % (k, abs(r[k][1])) for k in need),
               "SALIENT: Ld and Lq differ by more than 5 %; L_H is their mean" if salient else "Not salient: L_H is the mean of Ld and Lq",
               name, r["R_ohm"][0], L, r["phi_Wb"][0], p, r["F_Nms"][0], r["J_kgm2"][0]))
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def run(link, args):
    c = args.cmd
    if c == "identify":
        return identify(link, args)
    if c == "info":
        i = hp.unpack_info(link.request(hp.GET_INFO))
        print("protocol %d, firmware %s, f_pwm %d Hz, pole pairs %d, telemetry every >= %d periods"
              % (i["version"], i["name"], i["f_pwm_Hz"], i["pole_pairs"], i["min_telemetry_decimation"]))
    elif c in ("start", "stop", "clear", "estop"):
        link.request({"start": hp.START, "stop": hp.STOP, "clear": hp.CLEAR_FAULTS, "estop": hp.EMERGENCY_STOP}[c])
    elif c == "keepalive":
        link.request(hp.KEEPALIVE, hp.pack_keepalive(args.ms))
        print("ok " + c)
    elif c == "speed":
        link.request(hp.SET_SPEED, hp.pack_i32(speed_mrad(args)))
        print("ok speed %g %s" % (args.value, "rad/s" if args.rad_s else "rpm"))
    elif c == "ref":
        if args.profile == "zero":
            payload = hp.pack_select_ref(hp.REF_ZERO, 0)
        elif args.profile == "constant":
            if args.value is None:
                raise CliError("ref constant: give the speed in rpm")
            payload = hp.pack_select_ref(hp.REF_CONSTANT, int(round(args.value * RPM_TO_MRAD_S)))
        else:
            scale = 1.0 if args.value is None else args.value
            if not abs(scale) <= 127:
                raise CliError("ref %s: scale %g outside [-127, 127]" % (args.profile, scale))
            prof = hp.REF_PAPER31_RPM if args.profile == "paper31-rpm" else hp.REF_PAPER31_RAD_S
            payload = hp.pack_select_ref(prof, int(round(scale * 2**24)))
        link.request(hp.SELECT_REF, payload)
        print("ok ref " + args.profile)
    elif c == "status":
        print(status_text(hp.unpack_status(link.request(hp.GET_STATUS))))
    elif c == "params":
        for k, v in hp.unpack_params(link.request(hp.GET_PARAMS)).items():
            print("%-24s %s" % (k, v))
    elif c == "counters":
        for k, v in hp.unpack_counters(link.request(hp.GET_COUNTERS)).items():
            print("%-20s %d" % (k, v))
    elif c == "dump":
        info = hp.unpack_info(link.request(hp.GET_INFO))
        sys.stdout.write(dump_toml(read_params(link), info))
    elif c == "restore":
        restore(link, args.file, args.save)
    elif c in ("get", "set"):
        p = find_param(read_params(link), args.name, c)
        v = p["value"] if c == "get" else set_param(link, p, param_counts(p, args.value, "set"))
        print("%s %s %s" % (p["name"], param_text(p, v), "" if p["flags"] & hp.PARAM_ON_OFF else p["unit"]))
    elif c == "save":
        s = hp.unpack_param_save(link.request(hp.PARAM_SAVE))
        print("ok save (flash copy %d, seq %d, %d bytes)" % (s["copy"], s["seq"], s["length"]))
    elif c == "fault":
        print(fault_text(hp.unpack_fault(link.request(hp.GET_FAULT))))
    elif c == "wait":
        end = time.monotonic() + args.within
        while True:
            s = hp.unpack_status(link.request(hp.GET_STATUS))
            if state_text(s["state"]) == args.state:
                print(status_text(s))
                return EXIT_OK
            if time.monotonic() > end:
                raise CheckFailed("still %s after %.1f s (wanted %s)" % (state_text(s["state"]), args.within, args.state))
            time.sleep(0.02)
    elif c == "telemetry":
        info = hp.unpack_info(link.request(hp.GET_INFO))
        dec = set_telemetry(link, info, args.rate or 0.0, args.decimation)
        if args.duration > 0 and dec > 0:
            out = open(args.csv, "w", newline="") if args.csv else sys.stdout
            n = 0
            interrupted = False
            try:
                w = csv.writer(out)
                w.writerow(CSV_COLUMNS)
                closed = None
                try:
                    for row in telemetry_rows(link, float(info["f_pwm_Hz"]), time.monotonic() + args.duration):
                        w.writerow([csv_cell(row.get(k)) for k in CSV_COLUMNS])
                        n += 1
                except KeyboardInterrupt:
                    interrupted = True
                except LinkClosed as e:
                    closed = e
            finally:
                if args.csv:
                    out.close()
            if not args.keep and closed is None:
                link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(0))
            print("telemetry: %d frames (every %d periods), %d lost%s" % (n, dec, link.lost,
                                                                          ", " + args.csv if args.csv else ""),
                  file=sys.stderr)
            if closed is not None:
                raise LinkClosed("%s after %d frames (written)" % (closed, n))
            if interrupted:
                return 128 + 2
            if n == 0:
                raise Timeout("no telemetry frame arrived within %.1f s" % args.duration)
        else:
            print("ok telemetry every %d periods" % dec if dec else "ok telemetry off")
    elif c == "plot":
        return run_plot(link, args, hp.unpack_info(link.request(hp.GET_INFO)))
    elif c == "live":
        info = hp.unpack_info(link.request(hp.GET_INFO))
        set_telemetry(link, info, args.rate, None)
        tty = sys.stdout.isatty()
        last = 0.0
        try:
            for row in telemetry_rows(link, float(info["f_pwm_Hz"]),
                                      time.monotonic() + (args.duration if args.duration > 0 else 1e9)):
                now = time.monotonic()
                if now - last < 0.1:
                    continue
                last = now
                line = ("t %9.3f s  %-10s fault %s  ref %8.1f rpm  speed %8.1f rpm  id %7.3f A  iq %7.3f A  bus %5.1f V"
                        % (row["t_s"], row["state"], row["fault"], row["omega_ref_rpm"], row["omega_hat_rpm"],
                           row["i_d_A"], row["i_q_A"], row["v_bus_V"]))
                if row.get("angle_err_rad") is not None:
                    line += "  angle err %+.4f rad" % row["angle_err_rad"]
                print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
        finally:
            if tty:
                print()
            link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(0))
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
