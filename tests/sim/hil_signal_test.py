#!/usr/bin/python3
"""SIGINT / SIGTERM on `hil run` keep the results of what ran (host_sim/README.md, "Stopping a run").

usage: hil_signal_test.py --hil <hil> --src <source dir> --out <dir>

1. Unpaced: `hil run` of the Fig. 4 scenario (design pi, encoder angle) for 600 s of emulated
   time, SIGINT after 1 s of wall time (the run is far from its end).
2. Paced with a stream: `--tcp 0 --realtime 1`, SIGTERM 0.5 s after the port is printed.
Each: exit status 128 + the signal (130, 143); metrics.json parses, says "interrupted": true with
0 < duration_s < requested_duration_s = 600 and periods = duration_s / Ts; trace.csv ends with a
complete row, has every column in every row, one row per decimation periods that ran, and its
last t_s is within one decimation of duration_s; stderr says what ran.
Every wait is bounded.
"""
import argparse
import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

TS = 50e-6  # the board's 20 kHz PWM period
DECIMATION = 100


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def check(out, rc, err, sig, name):
    if rc != 128 + sig:
        fail("%s: exit status %d, expected %d: %s" % (name, rc, 128 + sig, err))
    if "interrupted by signal %d" % sig not in err:
        fail("%s: stderr does not say it was interrupted: %s" % (name, err))
    with open(os.path.join(out, "metrics.json")) as f:
        m = json.load(f)
    if m.get("interrupted") is not True or m.get("requested_duration_s") != 600:
        fail("%s: metrics.json: interrupted %r, requested_duration_s %r" % (name, m.get("interrupted"), m.get("requested_duration_s")))
    d = m["duration_s"]
    if not 0 < d < 600:
        fail("%s: duration_s %r" % (name, d))
    if abs(m["periods"] * TS - d) > 1e-9 * max(1.0, d):
        fail("%s: periods %d * Ts != duration_s %r" % (name, m["periods"], d))
    with open(os.path.join(out, "trace.csv"), newline="") as f:
        text = f.read()
    if not text.endswith("\n"):
        fail("%s: trace.csv does not end with a complete row" % name)
    rows = list(csv.reader(text.splitlines()))
    header, body = rows[0], rows[1:]
    if any(len(r) != len(header) for r in body):
        fail("%s: trace.csv has a row with a field count differing from the header's" % name)
    want_rows = (m["periods"] + DECIMATION - 1) // DECIMATION
    if len(body) != want_rows:
        fail("%s: %d trace rows, expected %d for %d periods" % (name, len(body), want_rows, m["periods"]))
    t_last = float(body[-1][header.index("t_s")])
    if not 0 <= d - t_last <= DECIMATION * TS * 1.001:
        fail("%s: last trace row at t = %r s, the run ended at %r s" % (name, t_last, d))
    print("ok (%s): exit %d, %.3f s of 600 s emulated, %d periods, %d trace rows" % (name, rc, d, m["periods"], len(body)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hil", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    scen = os.path.join(a.src, "config", "scenarios", "fig4_hinf_nominal.toml")
    base = [a.hil, "run", scen, "--design", "pi", "--angle", "true", "--duration", "600", "--no-plot",
            "--decimation", str(DECIMATION)]

    out = os.path.join(a.out, "sigint")
    p = subprocess.Popen(base + ["--out", out], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    if p.poll() is not None:
        fail("sigint: hil ended before the signal: %s" % p.stderr.read())
    p.send_signal(signal.SIGINT)
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        fail("sigint: hil did not stop within 20 s of SIGINT")
    check(out, p.returncode, err, signal.SIGINT, "sigint")

    out = os.path.join(a.out, "sigterm_tcp")
    p = subprocess.Popen(base + ["--tcp", "0", "--realtime", "1", "--out", out], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    try:
        line = p.stderr.readline()
        if not re.search(r"stream on tcp:127\.0\.0\.1:\d+", line):
            fail("sigterm_tcp: hil did not print its port: " + line)
        time.sleep(0.5)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        fail("sigterm_tcp: hil did not stop within 20 s of SIGTERM")
    check(out, p.returncode, line + err, signal.SIGTERM, "sigterm_tcp")


if __name__ == "__main__":
    main()
