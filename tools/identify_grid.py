#!/usr/bin/env python3
"""Identification accuracy over a grid of motors (the motor issue's part 2): for each corner of
R, L, phi x0.3 / x3 and J x0.1 / x30 of Table 1 (config/motors/table1_L3m59.toml, F as Table 1)
and the centre, `hil identify` on the emulated plant (dead time, 1 mA rms ADC noise), the error of
each identified parameter, as a markdown table on stdout.

usage: tools/identify_grid.py --hil build/host/host_sim/hil [--out DIR]
exit status: 0 every run wrote a motor file, 3 some run refused (its reason is in the table)."""
import argparse
import itertools
import os
import re
import subprocess
import sys
import tempfile

BASE = dict(R=4.3, L=3.59e-3, phi=24.5e-3, J=1.1e-6, F=0.157e-3, p=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hil", required=True)
    ap.add_argument("--out", default=None, help="folder for the plant and identified files (default: a temporary one)")
    a = ap.parse_args()
    out = a.out or tempfile.mkdtemp(prefix="identify_grid_")
    os.makedirs(out, exist_ok=True)
    cases = [(1, 1, 1, 1)] + list(itertools.product([0.3, 3], [0.3, 3], [0.3, 3], [0.1, 30]))
    print("| R | L | phi | J | R err | L err | phi err | J err | F err |")
    print("|---|---|---|---|---:|---:|---:|---:|---:|")
    refused = 0
    for k, (kr, kl, kp, kj) in enumerate(cases):
        m = dict(R=BASE["R"] * kr, L=BASE["L"] * kl, phi=BASE["phi"] * kp, J=BASE["J"] * kj, F=BASE["F"])
        plant = os.path.join(out, f"plant_{k}.toml")
        with open(plant, "w") as f:
            f.write(f'[motor]\nname = "grid-{k}"\nR_ohm = {m["R"]!r}\nL_H = {m["L"]!r}\nphi_Wb = {m["phi"]!r}\n'
                    f'pole_pairs = 1\nF_Nms = {m["F"]!r}\nJ_kgm2 = {m["J"]!r}\n')
        ident = os.path.join(out, f"identified_{k}.toml")
        r = subprocess.run([a.hil, "identify", "--motor", plant, "--pole-pairs", "1", "--out", ident],
                           capture_output=True, text=True)
        head = f"| x{kr} | x{kl} | x{kp} | x{kj} |"
        if r.returncode != 0:
            refused += 1
            why = [l for l in r.stderr.splitlines() if "err identify" in l]
            why = why[-1].split("err identify: ")[-1].split(" (nothing")[0] if why else f"exit {r.returncode}"
            print(f"{head} refused: {why} | | | | |")
            continue
        t = open(ident).read()
        g = lambda key: float(re.search(rf"^{key} = (\S+)", t, re.M).group(1))
        e = lambda got, want: f"{100 * (got - want) / want:+.2f} %"
        print(f"{head} {e(g('R_ohm'), m['R'])} | {e(g('L_H'), m['L'])} | {e(g('phi_Wb'), m['phi'])} | "
              f"{e(g('J_kgm2'), m['J'])} | {e(g('F_Nms'), m['F'])} |", flush=True)
    return 3 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
