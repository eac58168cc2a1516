#!/usr/bin/env python3
"""Tolerance matrix (issue 16): every case of the tolerance suite, each from N initial rotor angles.

    tools/tolerance_matrix.py --hil build/host/host_sim/hil [--angles 32] [--jobs 2] [--out out/tol]
                              [--cases fig4,tol_r_x1p4,...] [--label before]

Runs `hil run` (or any executable with the same CLI, e.g. `hil_ref`) on the paper scenarios
4, 5, 7, 8, 9 and every config/scenarios/tolerance/*.toml, once per initial rotor angle
(theta_k = 2 pi k / N wrapped to [-pi, pi), k = 0..N-1: the scenario's own angle 0 is the first),
and prints a markdown table: per case the worst over the angles of the largest speed error after
the settle time, of the largest angle error and of the voltage-limited share, the median speed
error, and the outcome (how many runs faulted, and the first fault). For the load-step cases
(a [[fault]] load_step entry) it also reads trace.csv: the dip during the step against its
physical bound (the speed where KT i_q,max = F w + T_L when the load exceeds what i_max holds),
the largest speed error from 0.2 s after the step ends, and the peak phase current.
Writes <out>/matrix.json (all numbers) and <out>/matrix.md. Uses only the standard library.

A varied initial angle is written into a temporary copy of the scenario ([initial] theta_rad, with
the motor and board paths made absolute); the plant motor of a run is then the scenario's motor,
which for every shipped scenario is the robust table's motor.
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAPER = ["fig4_hinf_nominal", "fig5_nonvanishing", "fig7_R_plus40", "fig8_L_pm50", "fig9_F_pm25"]
KT = 1.5 * 24.5e-3  # N m/A (1.5 p phi), Table 1 with the 3.59 mH reading
F = 0.157e-3        # N m s
I_MAX = 1.6         # A, board limits.i_max_A
I_D_FLOOR = 0.2     # A, the robust design's running d-axis current


def case_files(cases):
    files = [os.path.join(ROOT, "config", "scenarios", f + ".toml") for f in PAPER]
    tol = os.path.join(ROOT, "config", "scenarios", "tolerance")
    files += sorted(os.path.join(tol, f) for f in os.listdir(tol) if f.endswith(".toml"))
    out = []
    for f in files:
        with open(f, "rb") as fh:
            name = tomllib.load(fh)["scenario"]["name"]
        if not cases or name in cases or os.path.basename(f)[:-5] in cases:
            out.append((name, f))
    return out


def with_angle(path, theta, tmpdir):
    """Copy of the scenario with [initial] theta_rad = theta and absolute motor/board paths."""
    base = os.path.dirname(path)
    text = open(path).read()
    def absolute(m):
        return '%s = "%s"' % (m.group(1), os.path.normpath(os.path.join(base, m.group(2))))
    text = re.sub(r'^(motor|board)\s*=\s*"([^"]+)"', absolute, text, flags=re.M)
    if re.search(r"^\[initial\]", text, flags=re.M):
        raise SystemExit("%s: has an [initial] table; the sweep sets theta_rad itself" % path)
    text += "\n[initial]\ntheta_rad = %.17g\n" % theta
    out = os.path.join(tmpdir, "%s_%+.4f.toml" % (os.path.basename(path)[:-5], theta))
    with open(out, "w") as fh:
        fh.write(text)
    return out


def load_step_of(path):
    with open(path, "rb") as fh:
        sc = tomllib.load(fh)
    for f in sc.get("fault", []):
        if f.get("kind") == "load_step":
            return sc, f
    return sc, None


def step_figures(trace, sc, step):
    t0, dur, tl = step["t_s"], step.get("duration_s", 0.0), step["value_Nm"]
    w_ref = sc["reference"]["value"] * (2 * math.pi / 60 if sc["reference"]["unit"] == "rpm" else 1.0)
    iq_max = math.sqrt(I_MAX ** 2 - I_D_FLOOR ** 2)
    held = F * w_ref + tl <= KT * iq_max
    bound_rpm = 0.0 if held else (w_ref - (KT * iq_max - tl) / F) * 60 / (2 * math.pi)
    dip = after = peak_i = 0.0
    with open(trace) as fh:
        for r in csv.DictReader(fh):
            t = float(r["t_s"])
            e = float(r["speed_err_rpm"])
            if t0 <= t < t0 + dur:
                dip = max(dip, -e)
            if t >= t0 + dur + 0.2:
                after = max(after, abs(e))
            if t >= t0:
                peak_i = max(peak_i, abs(float(r["i_a_A"])), abs(float(r["i_b_A"])), abs(float(r["i_c_A"])))
    return {"dip_rpm": dip, "dip_bound_rpm": bound_rpm, "held_at_speed": held, "after_rpm": after, "peak_i_A": peak_i}


def run_one(hil, name, path, theta, tmpdir, extra):
    scen = path if theta == 0.0 else with_angle(path, theta, tmpdir)
    out = os.path.join(tmpdir, "%s_%+.4f" % (name, theta))
    cmd = [hil, "run", scen, "--no-plot", "--out", out] + extra
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 and not os.path.exists(os.path.join(out, "metrics.json")):
        return {"theta": theta, "stopped": (p.stderr or p.stdout).strip()[-300:]}
    with open(os.path.join(out, "metrics.json")) as fh:
        m = json.load(fh)
    res = {"theta": theta, "speed": m["max_speed_err_rpm"], "angle": m["max_abs_angle_err_rad"],
           "vlim": 100.0 * m["voltage_limited_fraction"],
           "faults": ["%s at %.3f s" % (f["kind"].split(";")[0].replace("firmware: fault ", ""), f["t_s"]) for f in m["faults"]],
           "gates_on": m["gates_on_at_end"], "peak_i": m["peak_phase_current_A"]}
    sc, step = load_step_of(path)
    if step is not None:
        res["step"] = step_figures(os.path.join(out, "trace.csv"), sc, step)
    return res


def summarise(name, runs):
    ok = [r for r in runs if "stopped" not in r and not r["faults"]]
    bad = [r for r in runs if r not in ok]
    s = {"case": name, "runs": len(runs), "faulted": len(bad)}
    if bad:
        r = bad[0]
        s["first_fault"] = "%.4g rad: %s" % (r["theta"], r.get("stopped") or r["faults"][0])
    # the maxima include the faulted runs (a fault is the worst outcome; its numbers say how bad)
    done = [r for r in runs if "stopped" not in r]
    if done:
        s["speed_worst"] = max(r["speed"] for r in done)
        s["speed_median"] = statistics.median(r["speed"] for r in done)
        s["angle_worst"] = max(r["angle"] for r in done if r["angle"] is not None)
        s["vlim_worst"] = max(r["vlim"] for r in done)
        s["peak_i_worst"] = max(r["peak_i"] for r in done)
    steps = [r["step"] for r in done if "step" in r]
    if steps:
        s["dip_worst"] = max(x["dip_rpm"] for x in steps)
        s["dip_bound"] = steps[0]["dip_bound_rpm"]
        s["after_worst"] = max(x["after_rpm"] for x in steps)
    return s


def table(rows, label):
    lines = ["| case (%s) | runs | max speed error rpm, worst (median) | max abs angle error rad, worst | "
             "voltage-limited %%, worst | peak phase A | load step: dip (bound) / after rpm | outcome |" % label,
             "|---|---|---|---|---|---|---|---|"]
    for s in rows:
        f = lambda k, fmt="%.1f": (fmt % s[k]) if k in s else "—"
        step = ("%s (%s) / %s" % (f("dip_worst"), f("dip_bound"), f("after_worst"))) if "dip_worst" in s else ""
        outcome = "ok" if not s["faulted"] else "%d/%d faulted (%s)" % (s["faulted"], s["runs"], s["first_fault"])
        lines.append("| %s | %d | %s (%s) | %s | %s | %s | %s | %s |" % (
            s["case"], s["runs"], f("speed_worst"), f("speed_median"), f("angle_worst", "%.3f"), f("vlim_worst", "%.2f"),
            f("peak_i_worst", "%.2f"), step, outcome))
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hil", default=os.path.join(ROOT, "build", "host", "host_sim", "hil"))
    ap.add_argument("--angles", type=int, default=32)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=os.path.join(ROOT, "out", "tolerance"))
    ap.add_argument("--cases", default="", help="comma-separated scenario names or file stems (default: all)")
    ap.add_argument("--label", default="", help="column label (e.g. the executable's design)")
    ap.add_argument("extra", nargs="*", help="extra arguments after --, passed to every `hil run`")
    a = ap.parse_args()
    if a.angles < 1:
        raise SystemExit("--angles: expected >= 1, got %d" % a.angles)
    if not os.access(a.hil, os.X_OK):
        raise SystemExit("--hil: not an executable: %s" % a.hil)
    cases = case_files([c for c in a.cases.split(",") if c])
    if not cases:
        raise SystemExit("--cases: no scenario matches '%s'" % a.cases)
    angles = [math.remainder(2 * math.pi * k / a.angles, 2 * math.pi) for k in range(a.angles)]
    os.makedirs(a.out, exist_ok=True)
    results = {}
    with tempfile.TemporaryDirectory() as tmp, cf.ThreadPoolExecutor(a.jobs) as ex:
        futs = {ex.submit(run_one, a.hil, n, p, th, tmp, a.extra): n for n, p in cases for th in angles}
        for fu in cf.as_completed(futs):
            results.setdefault(futs[fu], []).append(fu.result())
    rows = [summarise(n, sorted(results[n], key=lambda r: r["theta"])) for n, _ in cases]
    md = table(rows, a.label or os.path.basename(a.hil))
    with open(os.path.join(a.out, "matrix.json"), "w") as fh:
        json.dump({"hil": a.hil, "angles": angles, "rows": rows, "runs": results}, fh, indent=1)
    with open(os.path.join(a.out, "matrix.md"), "w") as fh:
        fh.write(md + "\n")
    print(md)


if __name__ == "__main__":
    sys.exit(main())
