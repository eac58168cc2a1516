#!/usr/bin/python3
"""hinfctl: host CLI for the hinf-drive framed protocol (firmware/proto/README.md).

Talks to the emulator (`hil run ... --tcp PORT` or `--pty`) or to a board's serial port.
Standard library only (serial ports through termios/os; no pyserial).

  hinfctl.py --port tcp:127.0.0.1:5555 status
  hinfctl.py --port /dev/ttyACM0 --baud 460800 speed 1500
  hinfctl.py --port tcp:127.0.0.1:5555 telemetry --rate 200 --duration 5 --csv run.csv

Exit status: 0 done; 1 the drive refused (error reply) or did not answer in time; 2 bad usage
or connection failure.
"""
import argparse
import csv
import math
import os
import random
import select
import socket
import sys
import termios
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import hinfproto as hp  # noqa: E402

RPM_TO_MRAD_S = 2 * math.pi / 60 * 1000.0


class CliError(Exception):
    pass


class Refused(Exception):
    pass


class Timeout(Exception):
    pass


class Link:
    """A byte stream to the drive: tcp:HOST:PORT or a serial device path."""

    def __init__(self, port, baud, timeout):
        self.timeout = timeout
        self.sock = None
        self.fd = None
        self.decoder = hp.Decoder()
        self.pending = []  # frames received but not consumed yet
        self.text = bytearray()
        self.seq = random.randrange(256)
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
        else:
            speed = getattr(termios, "B%d" % baud, None)
            if speed is None:
                raise CliError("--baud %d: not a baud rate termios knows" % baud)
            try:
                self.fd = os.open(port, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
            except OSError as e:
                raise CliError("--port %s: cannot open: %s" % (port, e))
            attr = termios.tcgetattr(self.fd)
            # raw 8N1, no flow control (cfmakeraw by hand)
            attr[0] &= ~(termios.IGNBRK | termios.BRKINT | termios.PARMRK | termios.ISTRIP | termios.INLCR |
                         termios.IGNCR | termios.ICRNL | termios.IXON | termios.IXOFF)
            attr[1] &= ~termios.OPOST
            attr[2] &= ~(termios.CSIZE | termios.PARENB | termios.CSTOPB | getattr(termios, "CRTSCTS", 0))
            attr[2] |= termios.CS8 | termios.CREAD | termios.CLOCAL
            attr[3] &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
            attr[4] = attr[5] = speed
            attr[6][termios.VMIN] = 0
            attr[6][termios.VTIME] = 0
            termios.tcsetattr(self.fd, termios.TCSANOW, attr)

    def close(self):
        if self.sock:
            self.sock.close()
        if self.fd is not None:
            os.close(self.fd)

    def write(self, data):
        end = time.monotonic() + self.timeout
        while data:
            if time.monotonic() > end:
                raise CliError("write timed out")
            try:
                n = self.sock.send(data) if self.sock else os.write(self.fd, data)
            except (BlockingIOError, InterruptedError):
                n = 0
            data = data[n:]
            if data:
                select.select([], [self.sock or self.fd], [], 0.05)

    def poll(self, wait_s):
        """Reads what arrives within wait_s; queues frames, keeps console text."""
        r, _, _ = select.select([self.sock or self.fd], [], [], max(wait_s, 0))
        if not r:
            return
        try:
            data = self.sock.recv(65536) if self.sock else os.read(self.fd, 65536)
        except (BlockingIOError, InterruptedError):
            return
        if self.sock and not data:
            raise CliError("the connection was closed by the other side")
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
                    detail = " (drive is %s)" % hp.STATE_TEXT[e["detail"]]
                raise Refused("refused: %s%s" % (e["text"], detail))


def status_text(s):
    return ("state %s fault %s ref %.1f rpm speed %.1f rpm n %d telemetry %s"
            % (hp.STATE_TEXT[s["state"]] if s["state"] < len(hp.STATE_TEXT) else s["state"],
               hp.FAULT_TEXT[s["fault"]] if s["fault"] < len(hp.FAULT_TEXT) else s["fault"],
               s["omega_ref_mrad_s"] / RPM_TO_MRAD_S, s["omega_hat_mrad_s"] / RPM_TO_MRAD_S, s["n_periods"],
               "off" if s["telemetry_decimation"] == 0 else "every %d periods" % s["telemetry_decimation"]))


def speed_mrad(args):
    v = args.value * 1000.0 if args.rad_s else args.value * RPM_TO_MRAD_S
    if not abs(v) <= hp.MAX_SPEED_MRAD_S:
        raise CliError("speed %g %s: outside +-%g rad/s" % (args.value, "rad/s" if args.rad_s else "rpm",
                                                           hp.MAX_SPEED_MRAD_S / 1000.0))
    return int(round(v))


def decimation_for(link, rate_hz, decimation):
    if decimation is not None:
        return decimation
    info = hp.unpack_info(link.request(hp.GET_INFO))
    d = int(round(info["f_pwm_Hz"] / rate_hz)) if rate_hz > 0 else 0
    if rate_hz > 0:
        d = max(d, info["min_telemetry_decimation"])
    return d


CSV_COLUMNS = ["t_s", "seq", "state", "fault", "i_d_A", "i_q_A", "v_d_V", "v_q_V", "omega_ref_rpm", "omega_hat_rpm",
               "theta_hat_rad", "v_bus_V", "angle_err_rad"]


def telemetry_rows(link, f_pwm, duration_s):
    """Yields CSV rows for duration_s seconds; counts lost frames by seq gaps."""
    end = time.monotonic() + duration_s
    last_seq = None
    link.lost = 0
    while True:
        f = link.next_frame(end)
        if f is None:
            return
        if f.type != hp.TELEMETRY or len(f.payload) != 42:
            continue
        if last_seq is not None:
            link.lost += (f.seq - last_seq - 1) & 0xFF
        last_seq = f.seq
        t = hp.unpack_telemetry(f.payload)
        ae = "" if t["angle_err_urad"] == hp.ANGLE_ERR_UNKNOWN else "%.6g" % (t["angle_err_urad"] * 1e-6)
        yield [
            "%.6f" % (t["period"] / f_pwm), f.seq, hp.STATE_TEXT[t["state"]] if t["state"] < 6 else t["state"], t["fault"],
            "%.6g" % (t["i_d_uA"] * 1e-6), "%.6g" % (t["i_q_uA"] * 1e-6), "%.6g" % (t["v_d_mV"] * 1e-3),
            "%.6g" % (t["v_q_mV"] * 1e-3), "%.6g" % (t["omega_ref_mrad_s"] / RPM_TO_MRAD_S),
            "%.6g" % (t["omega_hat_mrad_s"] / RPM_TO_MRAD_S), "%.6g" % (t["theta_hat_q32"] * 2 * math.pi / 2**32),
            "%.6g" % (t["v_bus_mV"] * 1e-3), ae]


def main(argv=None):
    ap = argparse.ArgumentParser(prog="hinfctl", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--port", required=True, help="tcp:HOST:PORT (the emulator) or a serial device (/dev/ttyACM0)")
    ap.add_argument("--baud", type=int, default=115200, help="serial baud rate (default 115200)")
    ap.add_argument("--timeout", type=float, default=2.0, help="reply timeout in seconds (default 2)")
    sub = ap.add_subparsers(dest="cmd", required=True)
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
    lp = sub.add_parser("live", help="live status line from the telemetry")
    lp.add_argument("--rate", type=float, default=50.0, help="telemetry frames per second (default 50)")
    lp.add_argument("--duration", type=float, default=0.0, help="seconds (0: until Ctrl-C)")
    wp = sub.add_parser("wait", help="wait until the drive reaches a state")
    wp.add_argument("state", choices=hp.STATE_TEXT)
    wp.add_argument("--within", type=float, default=5.0, help="seconds (default 5)")
    args = ap.parse_args(argv)
    if args.cmd == "telemetry" and args.rate is None and args.decimation is None:
        ap.error("telemetry: give --rate HZ or --decimation N")

    try:
        link = Link(args.port, args.baud, args.timeout)
    except CliError as e:
        print("hinfctl: %s" % e, file=sys.stderr)
        return 2
    try:
        return run(link, args)
    except (Refused, Timeout) as e:
        print("hinfctl %s: %s" % (args.cmd, e), file=sys.stderr)
        return 1
    except CliError as e:
        print("hinfctl %s: %s" % (args.cmd, e), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the output went to a pager / head that closed
        return 0
    finally:
        link.close()


def run(link, args):
    c = args.cmd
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
    elif c == "wait":
        end = time.monotonic() + args.within
        while True:
            s = hp.unpack_status(link.request(hp.GET_STATUS))
            if hp.STATE_TEXT[s["state"]] == args.state:
                print(status_text(s))
                return 0
            if time.monotonic() > end:
                raise Timeout("still %s after %.1f s (wanted %s)" % (hp.STATE_TEXT[s["state"]], args.within, args.state))
            time.sleep(0.02)
    elif c == "telemetry":
        info = hp.unpack_info(link.request(hp.GET_INFO))
        dec = decimation_for(link, args.rate or 0.0, args.decimation)
        link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(dec))
        if args.duration > 0 and dec > 0:
            out = open(args.csv, "w", newline="") if args.csv else sys.stdout
            try:
                w = csv.writer(out)
                w.writerow(CSV_COLUMNS)
                n = 0
                for row in telemetry_rows(link, float(info["f_pwm_Hz"]), args.duration):
                    w.writerow(row)
                    n += 1
            finally:
                if args.csv:
                    out.close()
            if not args.keep:
                link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(0))
            print("telemetry: %d frames (every %d periods), %d lost%s" % (n, dec, link.lost,
                                                                          ", " + args.csv if args.csv else ""),
                  file=sys.stderr)
        else:
            print("ok telemetry every %d periods" % dec if dec else "ok telemetry off")
    elif c == "live":
        info = hp.unpack_info(link.request(hp.GET_INFO))
        dec = decimation_for(link, args.rate, None)
        link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(dec))
        tty = sys.stdout.isatty()
        last = 0.0
        try:
            for row in telemetry_rows(link, float(info["f_pwm_Hz"]), args.duration if args.duration > 0 else 1e9):
                now = time.monotonic()
                if now - last < 0.1:
                    continue
                last = now
                line = ("t %9.3f s  %-10s fault %s  ref %8.1f rpm  speed %8.1f rpm  id %7.3f A  iq %7.3f A  bus %5.1f V"
                        % (float(row[0]), row[2], row[3], float(row[8]), float(row[9]), float(row[4]), float(row[5]),
                           float(row[11])))
                if row[12]:
                    line += "  angle err %+.4f rad" % float(row[12])
                print(("\r" + line) if tty else line, end="" if tty else "\n", flush=True)
        finally:
            if tty:
                print()
            link.request(hp.SET_TELEMETRY, hp.pack_set_telemetry(0))
    return 0


if __name__ == "__main__":
    sys.exit(main())
