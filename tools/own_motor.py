#!/usr/bin/env python3
"""Bring your own motor, end to end at build time (the motor issue's parts 2, 3 and 6 along the
path the repository has today: the motor reaches the firmware through -DHINF_MOTOR): for each of
three motors that are not in config/motors/, `hil identify` on the emulated plant, a host build of
the emulator's firmware with the identified file as HINF_MOTOR (its laws and its sensorless
tables), then the Fig. 4 scenario sensorless with `robust` and `robust_adapt` against the plant's
true motor file, and again with the plant's R raised by 20 % (a warm motor). A markdown table on
stdout: identification error per parameter, then per run the largest speed error against the
scenario's clock and against the drive's own reference (trace column omega_ref_fw_rpm: a start-up
that waits longer for a heavy rotor to settle starts the reference later), the largest angle
error and the faults. A motor the build refuses shows the gain tool's message.

usage: tools/own_motor.py --hil-build build/host [--out DIR] [--jobs 2]
  (--hil-build: a configured host build directory; its gain tool is reused, every motor gets
  its own build directory under DIR, about a minute each with a compiler cache)
exit status: 0 every motor identified and every run without a fault, 3 otherwise."""
import argparse
import csv
import json
import os
import re
import subprocess
import sys
import tempfile

# name: (R ohm, L H, phi Wb, pole pairs, F N m s, J kg m^2); Table 1 is 4.3 ohm, 3.59 mH, 24.5 mWb, 1, 0.157e-3, 1.1e-6
MOTORS = {
    "A": (2.15, 2.5e-3, 36.75e-3, 2, 0.314e-3, 5.5e-6),
    "B": (8.6, 10.8e-3, 14.7e-3, 1, 0.08e-3, 0.33e-6),
    "C": (3.0, 4.5e-3, 30e-3, 2, 0.2e-3, 5e-6),
}
KEYS = ("R_ohm", "L_H", "phi_Wb", "pole_pairs", "F_Nms", "J_kgm2")
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def motor_text(name, vals):
    return "[motor]\nname = \"%s\"\n" % name + "".join("%s = %r\n" % (k, v) for k, v in zip(KEYS, vals))


def read_motor(path):
    out = {}
    for line in open(path):
        m = re.match(r"^(\w+)\s*=\s*([-+0-9.eE]+)", line)
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def run_fig4(hil, plant, design, out):
    sc = open(os.path.join(ROOT, "config/scenarios/fig4_hinf_nominal.toml")).read()
    sc = re.sub(r'^motor = .*$', 'motor = "%s"' % plant, sc, flags=re.M)
    sc = sc.replace('"../boards/', '"%s/config/boards/' % ROOT)
    path = out + ".toml"
    open(path, "w").write(sc)
    r = subprocess.run([hil, "run", path, "--design", design, "--angle", "estimated", "--out", out, "--no-plot",
                        "--decimation", "1"], capture_output=True, text=True)
    met = json.load(open(os.path.join(out, "metrics.json")))
    fw = 0.0
    with open(os.path.join(out, "trace.csv")) as f:
        for row in csv.DictReader(f):
            if float(row["t_s"]) >= 0.5:
                fw = max(fw, abs(float(row["omega_rpm"]) - float(row["omega_ref_fw_rpm"])))
    faults = [x["name"] for x in met.get("faults", [])]
    return r.returncode, met["max_speed_err_rpm"], fw, met["max_abs_angle_err_rad"], faults


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hil-build", required=True)
    ap.add_argument("--out", default=None)
    ap.add_argument("--jobs", default="2")
    a = ap.parse_args()
    host = os.path.abspath(a.hil_build)
    hil0 = os.path.join(host, "host_sim", "hil")
    tool = os.path.join(host, "tools", "hinf_gains", "hinf_gains")
    for exe in (hil0, tool):
        if not os.access(exe, os.X_OK):
            sys.exit("own_motor.py: %s is not built (cmake --build --preset host)" % exe)
    out = os.path.abspath(a.out or tempfile.mkdtemp(prefix="own_motor_"))
    os.makedirs(out, exist_ok=True)
    bad = 0
    ident_rows, run_rows = [], []
    for name, vals in MOTORS.items():
        plant = os.path.join(out, "plant_%s.toml" % name)
        open(plant, "w").write(motor_text("own-" + name, vals))
        ident = os.path.join(out, "identified_%s.toml" % name)
        r = subprocess.run([hil0, "identify", "--motor", plant, "--pole-pairs", str(vals[3]), "--out", ident],
                           capture_output=True, text=True)
        if r.returncode != 0:
            ident_rows.append("| %s | identification refused: %s |" % (name, r.stderr.strip().splitlines()[-1]))
            bad += 1
            continue
        got = read_motor(ident)
        ident_rows.append("| %s | " % name + " | ".join("%+.2f %%" % (100 * (got[k] / v - 1))
                                                        for k, v in zip(KEYS, vals) if k != "pole_pairs") + " |")
        bdir = os.path.join(out, "build_%s" % name)
        cfg = subprocess.run(["cmake", "--preset", "host", "-B", bdir, "-DHINF_MOTOR=" + ident, "-DHINF_GAIN_TOOL=" + tool],
                             cwd=ROOT, capture_output=True, text=True)
        bld = cfg if cfg.returncode != 0 else subprocess.run(["cmake", "--build", bdir, "--target", "hil", "-j", a.jobs],
                                                            capture_output=True, text=True)
        if bld.returncode != 0:
            why = [l for l in (bld.stdout + bld.stderr).splitlines() if "check failed" in l or "Error" in l]
            run_rows.append("| %s | build refused: %s |" % (name, (why[0] if why else "see " + bdir).strip()))
            bad += 1
            continue
        hil = os.path.join(bdir, "host_sim", "hil")
        for r_scale in (1.0, 1.2):
            warm = list(vals)
            warm[0] = vals[0] * r_scale
            wplant = os.path.join(out, "plant_%s_R%g.toml" % (name, r_scale))
            open(wplant, "w").write(motor_text("own-%s-R%g" % (name, r_scale), warm))
            for design in ("robust", "robust_adapt"):
                rc, e_sc, e_fw, ang, faults = run_fig4(hil, wplant, design, os.path.join(out, "run_%s_R%g_%s" % (name, r_scale, design)))
                bad += 1 if faults or rc not in (0,) else 0
                run_rows.append("| %s | x%g | %s | %.1f | %.1f | %.3f | %s |" % (name, r_scale, design, e_sc, e_fw, ang,
                                                                         ", ".join(faults) or "none"))
    print("| motor | R err | L err | phi err | F err | J err |\n|---|---:|---:|---:|---:|---:|")
    print("\n".join(ident_rows))
    print("\n| motor | plant R | design | max speed err, scenario clock (rpm) | vs the drive's reference (rpm) | max angle err (rad) | faults |")
    print("|---|---|---|---:|---:|---:|---|")
    print("\n".join(run_rows))
    return 3 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
