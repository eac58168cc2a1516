#!/usr/bin/python3
"""End to end: tools/hinfctl.py drives the emulator (`hil run --tcp 0`) through the framed protocol.

usage: e2e_test.py --hil <hil> --hinfctl <tools/hinfctl.py> --src <source dir> --out <dir> [--pty | --plot]

--plot: `hinfctl plot --headless` while a second hinfctl changes the speed from the scenario's
(31) to 300 rpm; the emulator is stopped once the speed follows: the plot exits 3 (connection
closed), the CSV has the telemetry columns, the reference changes and the speed follows, the
emulator's angle error is filled in, the PNG is rendered.

--pty: the short variant over a pseudo-terminal (hinfctl's serial-port path: termios, os.read):
info, status and 0.5 s of telemetry; asserts the replies and at least 20 telemetry rows.
Default (TCP):

hil runs the Fig. 4 scenario (PI law, encoder angle, load (32)) paced at real time and exposes
its byte stream on a free loopback port (port 0: the kernel picks it, hil prints it). The
scenario's setup commands start the drive at t = 0 (ASCII). Then, through hinfctl only:
stop, wait for idle, speed 300 rpm (the next start's target), start, wait for run, record
telemetry to CSV for 5 s while a second hinfctl process changes the speed to 600 rpm (once the
recorder has written its first rows).
Asserts: the CSV shows the reference at 300 rpm, then the change to 600 rpm with the measured
speed following; the drive reports no fault; the emulator filled in the angle error; a second
`start` while starting is refused with the bad_state code (exit 3).
Every wait is bounded.
"""
import argparse
import csv
import os
import re
import subprocess
import sys
import threading
import time


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog="usage and details: the module's docstring")
    ap.add_argument("--hil", required=True)
    ap.add_argument("--hinfctl", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--pty", action="store_true")
    ap.add_argument("--plot", action="store_true")
    a = ap.parse_args()
    if a.pty:
        return pty_test(a)
    if a.plot:
        return plot_test(a)
    os.makedirs(a.out, exist_ok=True)
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    # bad stream options: exit status 2 and a message naming the option
    for bad, needle in ((["--tcp", "70000"], "--tcp: expected a port number"),
                        (["--tcp", "x"], "--tcp: expected a port number"),
                        (["--realtime", "2"], "--realtime: only with --tcp or --pty"),
                        (["--tcp", "0", "--realtime", "-1"], "--realtime: expected a factor")):
        r = subprocess.run([a.hil, "run", scen, "--no-plot", "--out", os.path.join(a.out, "bad")] + bad,
                           capture_output=True, text=True, timeout=30)
        if r.returncode != 2 or needle not in r.stderr:
            fail("hil %s: expected exit 2 and '%s', got %d: %s" % (" ".join(bad), needle, r.returncode, r.stderr))
    # 30 s of emulated time at real time: far more than the test needs; it is stopped at the end
    hil = subprocess.Popen([a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "30", "--tcp", "0",
                            "--realtime", "1", "--no-plot", "--out", os.path.join(a.out, "run")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    port = []
    err_lines = []

    def read_stderr():
        for line in hil.stderr:
            err_lines.append(line)
            m = re.search(r"stream on (tcp:127\.0\.0\.1:\d+)", line)
            if m:
                port.append(m.group(1))

    threading.Thread(target=read_stderr, daemon=True).start()
    try:
        t0 = time.monotonic()
        while not port:
            if hil.poll() is not None or time.monotonic() - t0 > 20:
                fail("hil did not open its port: %s" % "".join(err_lines))
            time.sleep(0.01)
        ctl = [sys.executable, a.hinfctl, "--port", port[0], "--timeout", "3"]

        def run(*args, expect=0, timeout=20):
            r = subprocess.run(ctl + list(args), capture_output=True, text=True, timeout=timeout)
            if r.returncode != expect:
                fail("hinfctl %s: exit %d (expected %d): %s %s" % (" ".join(args), r.returncode, expect, r.stdout, r.stderr))
            return r.stdout + r.stderr

        run("wait", "run", "--within", "10")  # the scenario's own `run` (ASCII, at t = 0)
        run("stop")
        run("wait", "idle", "--within", "5")
        run("speed", "300")
        run("start")
        out = run("start", expect=3)  # already starting: refused with a code, nothing done
        if "bad_state" not in out:
            fail("second start: expected a bad_state error reply, got: " + out)
        run("wait", "run", "--within", "5")
        time.sleep(0.3)  # the 300 rpm ramp (jerk-limited, 1000 rad/s^2) ends well within 0.3 s
        csv_path = os.path.join(a.out, "telemetry.csv")
        if os.path.exists(csv_path):
            os.remove(csv_path)
        # 5 s: the second hinfctl (a new Python process) may take seconds to start on a loaded machine
        rec = subprocess.Popen(ctl + ["telemetry", "--rate", "200", "--duration", "5.0", "--csv", csv_path],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        # the command once the recorder's first block of rows is on disk (its 8 KiB buffer: ~80
        # rows, 0.4 s), not after a fixed sleep: on a loaded machine Python may take longer to start
        t0 = time.monotonic()
        while not (os.path.exists(csv_path) and os.path.getsize(csv_path) > 0):
            if rec.poll() is not None or time.monotonic() - t0 > 15:
                fail("the telemetry recorder wrote nothing: %s" % (rec.stderr.read() if rec.poll() is not None else ""))
            time.sleep(0.02)
        run("speed", "600")
        o, e = rec.communicate(timeout=20)
        if rec.returncode != 0:
            fail("telemetry recording: exit %d: %s %s" % (rec.returncode, o, e))
        status = run("status")
        counters = run("counters")
    finally:
        hil.terminate()
        try:
            hil.wait(timeout=10)
        except subprocess.TimeoutExpired:
            hil.kill()

    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    # 5 s at 200 frames/s = 1000 frames; >= 300 allows for the start-up of the recorder and for
    # hil falling behind real time on a loaded machine
    if len(rows) < 300:
        fail("only %d telemetry rows in %s" % (len(rows), csv_path))
    ref = [float(r["omega_ref_rpm"]) for r in rows]
    spd = [float(r["omega_hat_rpm"]) for r in rows]
    if any(r["state"] != "run" for r in rows) or any(r["fault"] != "0" for r in rows):
        fail("drive not running without fault throughout the recording")
    # before the change: the reference is 300 rpm (to the mrad/s of the frame, 0.01 rpm)
    if abs(ref[0] - 300) > 0.01:
        fail("first reference %.3f rpm, expected 300" % ref[0])
    # after: 600 rpm reached (the move takes 300 rpm / (1000 rad/s^2) ~ 31 ms + jerk phases)
    if abs(ref[-1] - 600) > 0.01:
        fail("last reference %.3f rpm, expected 600" % ref[-1])
    k_change = next(k for k, v in enumerate(ref) if v > 300.5)
    if k_change < 40:  # the command came after the first block of rows was written (~80)
        fail("the reference changed %.2f s into the recording, before the command" % (k_change / 200.0))
    # the measured speed follows (the PI law against the load (32): ~25 rpm tracking error)
    tail = spd[-40:]
    if not all(abs(v - 600) < 60 for v in tail):
        fail("speed does not follow 600 rpm at the end: %s" % tail[-5:])
    head = spd[:k_change]
    if not all(abs(v - 300) < 60 for v in head):
        fail("speed not near 300 rpm before the change")
    # the emulator's bridge fills in the true angle error. With the encoder angle the firmware's
    # theta_hat is the true angle at the ISR instant: 0 up to the urad rounding. 1e-4 rad is far
    # below what a bridge matching the wrong ISR period would show (one period at 300 rpm:
    # 31.4 rad/s * 50 us = 1.6e-3 rad)
    ae = [r["angle_err_rad"] for r in rows]
    if any(v == "" for v in ae) or max(abs(float(v)) for v in ae) > 1e-4:
        fail("angle error column missing or above 1e-4 rad with the encoder angle")
    if "state run" not in status:
        fail("status after the test: " + status)
    m = re.search(r"frames_ok\s+(\d+)", counters)
    if not m or int(m.group(1)) < 10:
        fail("counters: " + counters)
    print("ok: %d telemetry rows; reference 300 -> 600 rpm at %.2f s; speed at the end %.1f rpm; %s"
          % (len(rows), k_change / 200.0, tail[-1], status.strip()))


def start_hil(a, name, *extra):
    """hil on the Fig. 4 scenario (PI law, encoder angle) paced at real time, its stream on a free
    loopback port; returns (process, tcp:127.0.0.1:PORT)."""
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    hil = subprocess.Popen([a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "30", "--tcp", "0",
                            "--no-plot", "--out", os.path.join(a.out, name)] + list(extra),
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    line = hil.stderr.readline()
    m = re.search(r"stream on (tcp:127\.0\.0\.1:\d+)", line)
    if not m:
        hil.kill()
        fail("hil did not open its port: " + line)
    return hil, m.group(1)


def stop_hil(hil):
    hil.terminate()
    try:
        hil.wait(timeout=10)
    except subprocess.TimeoutExpired:
        hil.kill()


def rows_of(path):
    try:
        with open(path) as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def plot_test(a):
    """`hinfctl plot --headless` (no --duration: until the stream ends) against the emulator, with
    a speed command (to 300 rpm) sent by a second hinfctl while it plots; once the CSV shows the
    speed at 300 rpm for 0.2 s, hil is stopped (SIGTERM): the plot says the connection closed,
    exits 3 and has written the PNG and the CSV of what it showed."""
    os.makedirs(a.out, exist_ok=True)
    csv_path, png_path = os.path.join(a.out, "plot.csv"), os.path.join(a.out, "plot.png")
    for f in (csv_path, png_path):
        if os.path.exists(f):
            os.remove(f)
    hil, port = start_hil(a, "run_plot")
    plot = None
    try:
        ctl = [sys.executable, a.hinfctl, "--port", port, "--timeout", "3"]
        r = subprocess.run(ctl + ["wait", "run", "--within", "10"], capture_output=True, text=True, timeout=20)
        if r.returncode != 0:
            fail("wait run: %s %s" % (r.stdout, r.stderr))
        plot = subprocess.Popen(ctl + ["plot", "--rate", "100", "--window", "2", "--headless", "--csv", csv_path,
                                       "--png", png_path],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        def wait_for(what, ok):  # polls the plot's CSV (it is flushed every row); bounded
            t0 = time.monotonic()
            while not ok(rows_of(csv_path)):
                if plot.poll() is not None or time.monotonic() - t0 > 30:
                    fail("hinfctl plot: %s not seen within 30 s: %s" % (what, plot.stderr.read() if plot.poll() is not None
                                                                         else ""))
                time.sleep(0.05)

        wait_for("0.3 s of telemetry", lambda rs: len(rs) > 30)  # matplotlib loads first
        r = subprocess.run(ctl + ["speed", "300"], capture_output=True, text=True, timeout=20)
        if r.returncode != 0:
            fail("speed 300: %s %s" % (r.stdout, r.stderr))
        # the speed follows (the PI law against the load (32): ~25 rpm tracking error): 20 rows
        wait_for("the speed at 300 rpm for 0.2 s", lambda rs: len(rs) > 20 and all(
            abs(float(x["omega_ref_rpm"]) - 300) < 0.01 and abs(float(x["omega_hat_rpm"]) - 300) < 60 for x in rs[-20:]))
    finally:
        stop_hil(hil)
    o, e = plot.communicate(timeout=30)
    if plot.returncode != 3 or "connection was closed" not in e or "Traceback" in e:
        fail("hinfctl plot after hil stopped: exit %d (expected 3): %s %s" % (plot.returncode, o, e))
    with open(csv_path) as f:
        reader = csv.DictReader(f)
        rows = list(reader)
        cols = reader.fieldnames
    need = ["t_s", "seq", "state", "fault", "i_d_A", "i_q_A", "v_d_V", "v_q_V", "omega_hat_rpm", "omega_ref_rpm",
            "v_bus_V", "angle_err_rad"]
    if any(c not in cols for c in need):
        fail("plot CSV columns %s lack some of %s" % (cols, need))
    if len(rows) < 50:  # at least the 0.3 s before and the 0.2 s after the command
        fail("plot CSV: %d rows" % len(rows))
    ref = [float(r["omega_ref_rpm"]) for r in rows]
    spd = [float(r["omega_hat_rpm"]) for r in rows]
    if any(r["state"] != "run" or r["fault"] != "0" for r in rows):
        fail("drive not running without fault throughout the plot")
    # before the command: the scenario's (31) (0 after its 10 s): the change to 300 rpm is in the plot
    if abs(ref[0] - 300) < 1:
        fail("the first plotted reference is already the command's 300 rpm: %s" % ref[:3])
    if abs(ref[-1] - 300) > 0.01:
        fail("last reference %.3f rpm, expected 300 (the command)" % ref[-1])
    if any(r["angle_err_rad"] == "" for r in rows):
        fail("the emulator's angle error is missing")
    with open(png_path, "rb") as f:
        png = f.read()
    if not png.startswith(b"\x89PNG\r\n\x1a\n") or len(png) < 20000:
        fail("%s: not a rendered PNG (%d bytes)" % (png_path, len(png)))
    print("ok (plot): %d rows, reference %.0f, then %.0f rpm, speed at the end %.1f rpm, PNG %d bytes"
          % (len(rows), ref[0], ref[-1], spd[-1], len(png)))


def pty_test(a):
    os.makedirs(a.out, exist_ok=True)
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    hil = subprocess.Popen([a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "30", "--pty",
                            "--no-plot", "--out", os.path.join(a.out, "run_pty")],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        line = hil.stderr.readline()
        m = re.search(r"stream on pty:(\S+)", line)
        if not m:
            fail("hil --pty did not print its pty: " + line)
        ctl = [sys.executable, a.hinfctl, "--port", m.group(1), "--baud", "115200", "--timeout", "3"]
        info = subprocess.run(ctl + ["info"], capture_output=True, text=True, timeout=20)
        if info.returncode != 0 or "protocol 1" not in info.stdout or "f_pwm 20000 Hz" not in info.stdout:
            fail("info over the pty: %s %s" % (info.stdout, info.stderr))
        st = subprocess.run(ctl + ["wait", "run", "--within", "10"], capture_output=True, text=True, timeout=20)
        if st.returncode != 0:
            fail("wait run over the pty: %s %s" % (st.stdout, st.stderr))
        csv_path = os.path.join(a.out, "telemetry_pty.csv")
        t = subprocess.run(ctl + ["telemetry", "--rate", "100", "--duration", "0.5", "--csv", csv_path], capture_output=True,
                           text=True, timeout=20)
        if t.returncode != 0:
            fail("telemetry over the pty: %s %s" % (t.stdout, t.stderr))
    finally:
        hil.terminate()
        try:
            hil.wait(timeout=10)
        except subprocess.TimeoutExpired:
            hil.kill()
    with open(csv_path) as f:
        rows = list(csv.DictReader(f))
    # 0.5 s at 100 frames/s = 50 rows; >= 20 leaves room for a slow start of the reader
    if len(rows) < 20 or any(r["state"] != "run" for r in rows):
        fail("pty telemetry: %d rows" % len(rows))
    # something that is not a serial port: exit 2, a message naming it, no traceback
    r = subprocess.run([sys.executable, a.hinfctl, "--port", os.devnull, "status"], capture_output=True, text=True,
                       timeout=20)
    if r.returncode != 2 or "not a serial port" not in r.stderr or "Traceback" in r.stderr:
        fail("hinfctl --port %s: exit %d: %s" % (os.devnull, r.returncode, r.stderr))
    r = subprocess.run([sys.executable, a.hinfctl, "ports"], capture_output=True, text=True, timeout=20)
    if r.returncode != 0:
        fail("hinfctl ports: exit %d: %s" % (r.returncode, r.stderr))
    print("ok (pty): info, wait run, %d telemetry rows; %s refused as not a serial port; ports listed"
          % (len(rows), os.devnull))


if __name__ == "__main__":
    main()
