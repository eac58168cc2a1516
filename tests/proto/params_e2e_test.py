"""End to end: named parameters through tools/hinfctl.py against the emulator (`hil run --tcp 0
--flash FILE`): dump to TOML, restore (bad files refused with the file, the parameter and its
range, nothing sent), save to the emulated flash, and a second emulator process (a power cycle)
that boots with the saved values; speed_max refuses a faster speed command; `fault` names the
latched fault. (A power cut in the middle of a save: tests/unit/params_test.cpp.)

usage: params_e2e_test.py --hil <hil> --hinfctl <tools/hinfctl.py> --src <source dir> --out <dir>
"""
import argparse
import os
import re
import subprocess
import sys
import threading
import time


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def start_hil(a, flash, name):
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    hil = subprocess.Popen([a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "30", "--tcp", "0",
                            "--realtime", "1", "--no-plot", "--flash", flash, "--out", os.path.join(a.out, name)],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    port, lines = [], []

    def read():
        for line in hil.stderr:
            lines.append(line)
            m = re.search(r"stream on (tcp:127\.0\.0\.1:\d+)", line)
            if m:
                port.append(m.group(1))

    threading.Thread(target=read, daemon=True).start()
    t0 = time.monotonic()
    while not port:
        if hil.poll() is not None or time.monotonic() - t0 > 20:
            fail("hil did not open its port: %s" % "".join(lines))
        time.sleep(0.01)
    return hil, port[0]


def stop_hil(hil):
    hil.terminate()
    try:
        hil.wait(timeout=10)
    except subprocess.TimeoutExpired:
        hil.kill()


def main():
    ap = argparse.ArgumentParser()
    for k in ("--hil", "--hinfctl", "--src", "--out"):
        ap.add_argument(k, required=True)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    flash = os.path.join(a.out, "flash.bin")
    if os.path.exists(flash):
        os.remove(flash)

    def ctl(port, *args, expect=0):
        r = subprocess.run([sys.executable, a.hinfctl, "--port", port, "--timeout", "3"] + list(args),
                           capture_output=True, text=True, timeout=30)
        if r.returncode != expect:
            fail("hinfctl %s: exit %d (expected %d): %s %s" % (" ".join(args), r.returncode, expect, r.stdout, r.stderr))
        return r.stdout + r.stderr

    def write(name, text):
        p = os.path.join(a.out, name)
        with open(p, "w") as f:
            f.write(text)
        return p

    hil, port = start_hil(a, flash, "run1")
    try:
        ctl(port, "wait", "run", "--within", "10")  # the scenario's own `run`
        ctl(port, "stop")
        ctl(port, "wait", "idle", "--within", "5")
        dump = ctl(port, "dump")
        if "accel_max = 1000.0  # rad/s^2, range [0.1, 524287.0], default 1000.0" not in dump:
            fail("dump of the defaults: " + dump)
        if "# current_max = 1.600  # A, read-only" not in dump:
            fail("dump lists the read-only values as comments: " + dump)
        write("defaults.toml", dump)
        # bad files: exit 2 naming the file, the parameter and the range; nothing sent
        bad = write("bad.toml", "[params]\naccel_max = 1e9\n")
        out = ctl(port, "restore", bad, expect=2)
        if "bad.toml: accel_max = 1000000000.0 outside [0.1, 524287.0] rad/s^2" not in out:
            fail("out-of-range restore: " + out)
        out = ctl(port, "restore", write("typo.toml", "[params]\naccel_mx = 5\n"), expect=2)
        if "typo.toml: unknown parameter 'accel_mx'" not in out:
            fail("unknown-parameter restore: " + out)
        out = ctl(port, "restore", write("ro.toml", "[params]\ncurrent_max = 2\n"), expect=2)
        if "current_max is read-only" not in out:
            fail("read-only restore: " + out)
        if "accel_max 1000.0 rad/s^2" not in ctl(port, "get", "accel_max"):
            fail("a refused restore changed a value")
        good = write("drive.toml", "[params]\naccel_max = 500.0\njerk_max = 20000\nspeed_max = 200.0\n"
                                   "deadtime_comp = \"on\"\n")
        out = ctl(port, "restore", good, "--save")
        if "ok set speed_max 200.0 rad/s" not in out or "ok save (flash copy 0, seq 1)" not in out:
            fail("restore --save: " + out)
        out = ctl(port, "speed", "3000", expect=3)  # 314 rad/s > speed_max: the drive refuses (exit 3)
        if "out_of_range" not in out:
            fail("speed above speed_max: " + out)
        ctl(port, "speed", "1000")
        out = ctl(port, "fault")
        if not out.startswith("latched none; last fault none"):
            fail("fault: " + out)
    finally:
        stop_hil(hil)

    # a second emulator over the same flash file: the firmware boots with the saved values
    hil, port = start_hil(a, flash, "run2")
    try:
        ctl(port, "wait", "run", "--within", "10")
        ctl(port, "stop")
        ctl(port, "wait", "idle", "--within", "5")
        dump = ctl(port, "dump")
        for want in ("accel_max = 500.0", "jerk_max = 20000", "speed_max = 200.0"):
            if want not in dump:
                fail("after the restart, expected '%s' in: %s" % (want, dump))
        ctl(port, "restore", os.path.join(a.out, "defaults.toml"), "--save")
        if "accel_max = 1000.0" not in ctl(port, "dump"):
            fail("restoring the defaults")
    finally:
        stop_hil(hil)
    print("ok: dump, 3 bad files refused, restore + save, speed_max enforced, restart with the saved values")


if __name__ == "__main__":
    main()
