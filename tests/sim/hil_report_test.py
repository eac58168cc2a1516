#!/usr/bin/python3
"""hil report end to end: progress "run k of N", report.md's verdicts, each run's plot.

usage: hil_report_test.py --hil <hil> --src <source dir> --out <dir>

Two short scenarios (1.2 s, robust design, sensorless) in a folder of their own, run with
`hil report --designs robust --angle estimated` (plots on):
  fig4_bounds: [paper] max_speed_err_rpm = 0.001 (cannot be met), [target] 1000 rpm (met):
    vs paper FAIL naming the speed error and the bound, vs target PASS;
  fig5_stall: a load step beyond the motor's torque at 1.0 s, no [expect], no [paper]: the
    drive faults, so vs target fails naming the fault (vs paper has no bound: —).
Asserts: stderr says "run 1 of 2" and "run 2 of 2" with scenario, design and angle source;
report.md has the two verdict columns and the rows above; exit status 0 (the rows ran); every
run directory has a rendered plot.png (PNG signature, > 20 kB); the stalled run's metrics.json
names its fault and the gates are off at the end (what its plot marks and shades).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


COMMON = """motor = "{src}/config/motors/table1_L3m59.toml"
board = "{src}/config/boards/nucleo_g431rb_ihm07m1.toml"
design = "robust"
angle_source = "estimated"
seed = 7
duration_s = 1.2
[reference]
profile = "constant"
unit = "rpm"
value = 750.0
[output]
decimation = 20
settle_time_s = 0.6
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], epilog="details: the module's docstring")
    ap.add_argument("--hil", required=True)
    ap.add_argument("--src", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    scen = os.path.join(a.out, "scenarios")
    os.makedirs(scen)
    common = COMMON.format(src=os.path.abspath(a.src))
    with open(os.path.join(scen, "fig4_bounds.toml"), "w") as f:
        f.write('[scenario]\nname = "fig4_bounds"\nfigure = 4\n' + common +
                '[paper]\nmax_speed_err_rpm = 0.001\n'
                '[target]\ndesign = "robust"\nangle_source = "estimated"\nmax_speed_err_rpm = 1000\n')
    with open(os.path.join(scen, "fig5_stall.toml"), "w") as f:
        f.write('[scenario]\nname = "fig5_stall"\nfigure = 5\n' + common +
                '[target]\ndesign = "robust"\nangle_source = "estimated"\nmax_speed_err_rpm = 1000\n'
                '[[fault]]\nkind = "load_step"\nt_s = 1.0\nvalue_Nm = 0.1\n')
    out = os.path.join(a.out, "report")
    r = subprocess.run([a.hil, "report", "--scenarios", scen, "--designs", "robust", "--angle", "estimated", "--out", out],
                       capture_output=True, text=True, timeout=300)
    for k, name in ((1, "fig4_bounds"), (2, "fig5_stall")):
        if "hil report: run %d of 2: %s, design robust, angle estimated" % (k, name) not in r.stderr:
            fail("progress line for run %d of 2 (%s) missing: %s" % (k, name, r.stderr[-2000:]))
    with open(os.path.join(out, "report.md")) as f:
        md = f.read()
    if "| vs paper | vs target |" not in md:
        fail("report.md has no verdict columns:\n" + md)
    rows = {n: next((l for l in md.splitlines() if l.startswith("|") and n in l), None) for n in ("fig4_bounds", "fig5_stall")}
    if any(v is None for v in rows.values()):
        fail("report.md lacks a row: %s\n%s" % (rows, md))
    cells = {n: [c.strip() for c in l.strip("|").split("|")] for n, l in rows.items()}
    paper, target = cells["fig4_bounds"][-2], cells["fig4_bounds"][-1]
    if not re.match(r"FAIL: speed error [0-9.]+ > 0\.001 rpm", paper) or target != "PASS":
        fail("fig4_bounds verdicts: vs paper '%s', vs target '%s'" % (paper, target))
    stall = cells["fig5_stall"][-1]
    if cells["fig5_stall"][-2] != "—" or not stall.startswith("FAIL") or "fault overcurrent" not in stall:
        fail("fig5_stall: an undeclared fault must fail vs target and name it: '%s'" % stall)
    # report's exit status is 3 only for a row that stopped (or none ran): the verdicts are in
    # report.md (the shipped set has rows the paper's figures fail, tools/run_main.sh must pass)
    if r.returncode != 0:
        fail("hil report: exit %d: %s" % (r.returncode, r.stderr[-2000:]))
    for name in ("fig4_bounds", "fig5_stall"):
        d = os.path.join(out, name + "_robust_angle_estimated")
        png = os.path.join(d, "plot.png")
        if not os.path.exists(png):
            fail("%s: no plot.png (stderr: %s)" % (d, r.stderr[-2000:]))
        with open(png, "rb") as f:
            data = f.read()
        if not data.startswith(b"\x89PNG\r\n\x1a\n") or len(data) < 20000:
            fail("%s: not a rendered PNG (%d bytes)" % (png, len(data)))
    with open(os.path.join(out, "fig5_stall_robust_angle_estimated", "metrics.json")) as f:
        m = json.load(f)
    if not m["faults"] or not m["faults"][0].get("name") or m["gates_on_at_end"]:
        fail("fig5_stall: expected a named fault and the gates off: %s %s" % (m["faults"], m["gates_on_at_end"]))
    print("ok: run 1 of 2, run 2 of 2; fig4_bounds vs paper '%s', vs target PASS; fig5_stall '%s' (fault %s at %.3f s); "
          "exit %d; plots rendered" % (paper, stall, m["faults"][0]["name"], m["faults"][0]["t_s"], r.returncode))


if __name__ == "__main__":
    main()
