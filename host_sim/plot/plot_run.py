#!/usr/bin/python3
"""Plot one `hil run` output directory like the paper's figures (Figs. 3-9).

Usage: plot_run.py <run_dir> [title]
       plot_run.py --help
Reads <run_dir>/trace.csv (columns by name) and metrics.json, writes <run_dir>/plot.png with five
panels: speed and reference (rpm), speed error (rpm), i_d (A), iq - i* (A), angle error
theta - theta_hat (rad). Run with Debian's Python (HINF_PYTHON, /usr/bin/python3): it needs
matplotlib. `hil run` calls it for every run unless --no-plot.
Exit status: 0 written; 1 internal error; 2 usage error or unreadable input (no trace.csv, a
missing column, matplotlib not importable).
"""
import csv
import json
import math
import os
import sys


def main():
    if len(sys.argv) >= 2 and sys.argv[1] in ("-h", "--help"):
        print(__doc__)
        sys.exit(0)
    if len(sys.argv) < 2 or len(sys.argv) > 3 or sys.argv[1].startswith("-"):
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"plot_run.py: {e} (run it with Debian's /usr/bin/python3, or set HINF_PYTHON)", file=sys.stderr)
        sys.exit(2)
    run = sys.argv[1]
    title = sys.argv[2] if len(sys.argv) > 2 else os.path.basename(os.path.normpath(run))
    cols = {}
    try:
        with open(os.path.join(run, "trace.csv"), newline="") as f:
            for row in csv.DictReader(f):
                for k, v in row.items():
                    cols.setdefault(k, []).append(float(v) if v not in ("", "nan") else math.nan)
    except FileNotFoundError:
        print(f"plot_run.py: {run}/trace.csv not found", file=sys.stderr)
        sys.exit(2)
    metrics = {}
    try:
        with open(os.path.join(run, "metrics.json")) as f:
            metrics = json.load(f)
    except FileNotFoundError:
        pass
    needed = ("t_s", "omega_ref_rpm", "omega_rpm", "speed_err_rpm", "i_d_A", "iq_err_A", "angle_err_rad")
    missing = [c for c in needed if c not in cols]
    if missing:
        print(f"plot_run.py: {run}/trace.csv has no column {', '.join(missing)}", file=sys.stderr)
        sys.exit(2)
    t = cols["t_s"]
    # a law with parameter estimates (R_hat_ohm, L_hat_H published): a sixth panel, the estimates
    # against the emulated motor's R and L, relative to the motor file's
    est = any(not math.isnan(v) for v in cols.get("R_hat_ohm", []))
    fig, ax = plt.subplots(6 if est else 5, 1, figsize=(9, 13 if est else 11), sharex=True)
    ax[0].plot(t, cols["omega_ref_rpm"], "k--", lw=1.0, label="reference ω*")
    ax[0].plot(t, cols["omega_rpm"], "b", lw=0.8, label="speed ω")
    ax[0].set_ylabel("speed (rpm)")
    ax[0].legend(loc="upper right", fontsize=8)
    ax[1].plot(t, cols["speed_err_rpm"], "b", lw=0.6)
    ax[1].set_ylabel("ω − ω* (rpm)")
    ax[2].plot(t, [1e3 * v for v in cols["i_d_A"]], "b", lw=0.6)
    ax[2].set_ylabel("i_d (mA)")
    ax[3].plot(t, cols["iq_err_A"], "b", lw=0.6)
    ax[3].set_ylabel("i_q − i* (A)")
    ax[4].plot(t, cols["angle_err_rad"], "b", lw=0.6)
    ax[4].set_ylabel(r"$\theta - \hat{\theta}$ (rad)")
    if est:
        r0, l0 = cols["R_ohm"][0], cols["L_H"][0]
        ax[5].plot(t, [v / r0 for v in cols["R_ohm"]], "k--", lw=0.8, label="R / R(0)")
        ax[5].plot(t, [v / r0 for v in cols["R_hat_ohm"]], "r", lw=0.8, label="R_hat / R(0)")
        ax[5].plot(t, [v / l0 for v in cols["L_H"]], "0.4", ls=":", lw=0.8, label="L / L(0)")
        ax[5].plot(t, [v / l0 for v in cols["L_hat_H"]], "g", lw=0.8, label="L_hat / L(0)")
        ax[5].set_ylabel("estimates")
        ax[5].legend(loc="upper right", fontsize=7, ncol=4)
    ax[-1].set_xlabel("t (s)")
    settle = metrics.get("settle_time_s")
    for a in ax:
        a.grid(True, lw=0.3)
        if settle:
            a.axvline(settle, color="0.6", lw=0.6, ls=":")
    if metrics:
        def fmt(key, scale=1.0, unit=""):
            v = metrics.get(key)
            return "n/a" if v is None else f"{v * scale:.3g}{unit}"
        note = (f"t ≥ {settle} s: max|ω−ω*| {fmt('max_speed_err_rpm', unit=' rpm')}, "
                f"max|i_d| {fmt('max_abs_id_A', 1e3, ' mA')}, max|i_q−i*| {fmt('max_abs_iq_err_A', unit=' A')}, "
                f"max|θ − θ_est| {fmt('max_abs_angle_err_rad', unit=' rad')}; faults: {len(metrics.get('faults', []))}")
        fig.text(0.5, 0.005, note, ha="center", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.02, 1, 0.98))
    out = os.path.join(run, "plot.png")
    fig.savefig(out, dpi=110)
    print(f"plot_run.py: wrote {out}")


if __name__ == "__main__":
    main()
