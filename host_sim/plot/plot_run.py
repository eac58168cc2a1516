#!/usr/bin/python3
"""Plot one `hil run` output directory like the paper's figures (Figs. 3-9).

Usage: plot_run.py <run_dir> [title] [--subtitle TEXT] [--paper KEY=VALUE ...] [--target KEY=VALUE ...]
       plot_run.py --help
Reads <run_dir>/trace.csv (columns by name) and metrics.json, writes <run_dir>/plot.png with six
panels sharing the time axis, one unit per quantity kind (rpm, A, V, rad):
  speed: reference, speed and the firmware's estimate (rpm); speed error (rpm); i_d (A);
  i_q - i* (A); voltage: the firmware's commanded v_d, v_q, |v_dq| and the inverter's linear
  limit v_bus/sqrt(3), periods at the firmware's voltage limit shaded (V); angle error
  theta - theta_hat (rad).
On every panel: the faults of metrics.json as red vertical lines (named on the speed panel), the
intervals with the gates off shaded grey, the settle time dotted; the four error panels are
scaled to what follows the settle time (the start-up transient may leave them). --paper / --target draw the
paper's reported bound and the project's target as +-bands from the settle time on, for the keys
max_speed_err_rpm, max_abs_id_A, max_abs_iq_err_A, max_abs_angle_err_rad (`hil` passes the
scenario's [paper] and [target] values).
Run with Debian's Python (HINF_PYTHON, /usr/bin/python3): it needs matplotlib. `hil run` calls
it for every run unless --no-plot.
Exit status: 0 written; 1 internal error; 2 usage error or unreadable input (no trace.csv, a
missing column, matplotlib not importable).
"""
import argparse
import csv
import json
import math
import os
import sys
import textwrap

BAND_KEYS = {  # key -> (panel, unit shown)
    "max_speed_err_rpm": ("err", "rpm"),
    "max_abs_id_A": ("id", "A"),
    "max_abs_iq_err_A": ("iq", "A"),
    "max_abs_angle_err_rad": ("angle", "rad"),
}


class UsageError(Exception):
    pass


def band_arg(text):
    key, sep, value = text.partition("=")
    if not sep or key not in BAND_KEYS:
        raise argparse.ArgumentTypeError("expected KEY=VALUE with KEY one of %s (got '%s')" % (", ".join(BAND_KEYS), text))
    try:
        v = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError("'%s': the value is not a number" % text)
    if not v >= 0 or math.isinf(v):
        raise argparse.ArgumentTypeError("'%s': the value must be finite and >= 0" % text)
    return key, v


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="plot_run.py", description=__doc__.split("\n\n")[0], add_help=False)
    ap.add_argument("-h", "--help", action="store_true")
    ap.add_argument("run_dir", nargs="?")
    ap.add_argument("title", nargs="?")
    ap.add_argument("--subtitle", default="")
    ap.add_argument("--paper", type=band_arg, action="append", default=[])
    ap.add_argument("--target", type=band_arg, action="append", default=[])
    try:
        a = ap.parse_args(argv)
    except SystemExit as e:  # argparse printed the message
        sys.exit(0 if e.code == 0 else 2)
    if a.help:
        print(__doc__)
        sys.exit(0)
    if not a.run_dir:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    return a


def read_trace(run):
    cols = {}
    try:
        with open(os.path.join(run, "trace.csv"), newline="") as f:
            for row in csv.DictReader(f):
                for k, v in row.items():
                    cols.setdefault(k, []).append(float(v) if v not in ("", "nan") else math.nan)
    except FileNotFoundError:
        raise UsageError(f"{run}/trace.csv not found")
    except ValueError as e:
        raise UsageError(f"{run}/trace.csv: {e}")
    needed = ("t_s", "omega_ref_rpm", "omega_rpm", "speed_err_rpm", "i_d_A", "iq_err_A", "angle_err_rad")
    missing = [c for c in needed if c not in cols]
    if missing:
        raise UsageError(f"{run}/trace.csv has no column {', '.join(missing)}")
    return cols


def intervals(t, flags):
    """[t_start, t_end) spans where flags is true (one sample = one trace step)."""
    spans, start = [], None
    for k, f in enumerate(flags):
        if f and start is None:
            start = t[k - 1] if k else t[k]
        elif not f and start is not None:
            spans.append((start, t[k]))
            start = None
    if start is not None:
        spans.append((start, t[-1]))
    return spans


def main(argv=None):
    a = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"plot_run.py: {e} (run it with Debian's /usr/bin/python3, or set HINF_PYTHON)", file=sys.stderr)
        sys.exit(2)
    run = a.run_dir
    try:
        cols = read_trace(run)
    except UsageError as e:
        print(f"plot_run.py: {e}", file=sys.stderr)
        sys.exit(2)
    metrics = {}
    try:
        with open(os.path.join(run, "metrics.json")) as f:
            metrics = json.load(f)
    except FileNotFoundError:
        pass
    title = a.title or os.path.basename(os.path.normpath(run))
    t = cols["t_s"]
    nan = [math.nan] * len(t)
    col = lambda name: cols.get(name, nan)  # noqa: E731  (a column the trace may lack: not drawn)

    # a law with parameter estimates (R_hat_ohm, L_hat_H published): a seventh panel, the estimates
    # against the emulated motor's R and L, relative to the motor file's
    est = any(not math.isnan(v) for v in col("R_hat_ohm"))
    names = ("speed", "err", "id", "iq", "volt", "angle") + (("est",) if est else ())
    fig, ax = plt.subplots(len(names), 1, figsize=(12, 15 if est else 13), sharex=True)
    panel = dict(zip(names, ax))
    p = panel["speed"]
    p.plot(t, cols["omega_ref_rpm"], "k--", lw=1.0, label="reference ω* (scenario)")
    if any(not math.isnan(v) for v in col("omega_ref_fw_rpm")):
        p.plot(t, col("omega_ref_fw_rpm"), color="0.4", lw=0.8, ls=":", label="reference ω* (firmware)")
    p.plot(t, cols["omega_rpm"], "b", lw=0.9, label="speed ω (plant)")
    if any(not math.isnan(v) for v in col("omega_hat_rpm")):
        p.plot(t, col("omega_hat_rpm"), color="tab:orange", lw=0.6, alpha=0.8, label=r"estimate $\hat\omega$ (firmware)")
    p.set_ylabel("speed (rpm)")
    panel["err"].plot(t, cols["speed_err_rpm"], "b", lw=0.6, label="ω − ω*")
    panel["err"].set_ylabel("speed error (rpm)")
    panel["id"].plot(t, cols["i_d_A"], "b", lw=0.6, label="i_d (true frame)")
    panel["id"].set_ylabel("i_d (A)")
    panel["iq"].plot(t, cols["iq_err_A"], "b", lw=0.6, label="i_q − i*")
    panel["iq"].set_ylabel("i_q − i* (A)")
    v = panel["volt"]
    vd, vq, vb = col("v_d_V"), col("v_q_V"), col("v_bus_V")
    v.plot(t, vd, color="tab:blue", lw=0.6, label="v_d (commanded)")
    v.plot(t, vq, color="tab:green", lw=0.6, label="v_q (commanded)")
    v.plot(t, [math.hypot(x, y) for x, y in zip(vd, vq)], color="k", lw=0.6, label="|v_dq|")
    v.plot(t, [x / math.sqrt(3) for x in vb], color="tab:red", lw=0.8, ls="--", label="limit v_bus/√3")
    for s0, s1 in intervals(t, [x == 1 for x in col("v_limited")]):
        v.axvspan(s0, s1, color="tab:red", alpha=0.15, lw=0)
    v.set_ylabel("voltage (V)")
    panel["angle"].plot(t, cols["angle_err_rad"], "b", lw=0.6, label=r"$\theta - \hat\theta$")
    panel["angle"].set_ylabel("angle error (rad)")
    if est:
        q = panel["est"]
        r0, l0 = cols["R_ohm"][0], cols["L_H"][0]
        q.plot(t, [x / r0 for x in cols["R_ohm"]], "k--", lw=0.8, label="R / R(0) (plant)")
        q.plot(t, [x / r0 for x in col("R_hat_ohm")], "r", lw=0.8, label=r"$\hat R$ / R(0)")
        q.plot(t, [x / l0 for x in cols["L_H"]], "0.4", ls=":", lw=0.8, label="L / L(0) (plant)")
        q.plot(t, [x / l0 for x in col("L_hat_H")], "g", lw=0.8, label=r"$\hat L$ / L(0)")
        q.set_ylabel("estimates (ratio)")
    ax[-1].set_xlabel("t (s)")

    settle = metrics.get("settle_time_s") or 0.0
    t_end = t[-1] if t else 1.0
    for key, value in a.paper:
        q = panel[BAND_KEYS[key][0]]
        q.fill_between([settle, t_end], [-value] * 2, [value] * 2, color="tab:orange", alpha=0.12, lw=0)
        q.hlines([-value, value], settle, t_end, colors="tab:orange", lw=0.8, ls="--",
                 label=f"paper ±{value:g} {BAND_KEYS[key][1]}")
    for key, value in a.target:
        q = panel[BAND_KEYS[key][0]]
        q.hlines([-value, value], settle, t_end, colors="tab:green", lw=0.9, ls="-.",
                 label=f"target ±{value:g} {BAND_KEYS[key][1]}")
    # the error panels are scaled to t >= settle time and their bands: the start-up transient
    # (alignment, the estimator's convergence) would otherwise hide what the bands judge
    bands = {}
    for key, value in a.paper + a.target:
        bands[BAND_KEYS[key][0]] = max(bands.get(BAND_KEYS[key][0], 0.0), value)
    for name, column in (("err", "speed_err_rpm"), ("id", "i_d_A"), ("iq", "iq_err_A"), ("angle", "angle_err_rad")):
        after = [x for x, tt in zip(cols[column], t) if tt >= settle and not math.isnan(x)]
        if settle > 0 and after:
            b = bands.get(name, 0.0)
            lo, hi = min(after + [-b]), max(after + [b])
            if hi > lo:  # (a constant, e.g. the encoder's zero angle error: matplotlib's own limits)
                pad = 0.1 * (hi - lo)
                panel[name].set_ylim(lo - pad, hi + pad)
    gates_off = intervals(t, [g == 0 for g in col("gates_on")])
    faults = metrics.get("faults", [])
    for k, q in enumerate(ax):
        q.grid(True, lw=0.3)
        for j, (s0, s1) in enumerate(gates_off):
            q.axvspan(s0, s1, color="0.5", alpha=0.18, lw=0, label="gates off" if k == 0 and j == 0 else None)
        named = set()
        for flt in faults:
            name = flt.get("name") or "fault"
            label = f"fault {name} at {flt['t_s']:.4g} s" if k == 0 and name not in named else None
            named.add(name)
            q.axvline(flt["t_s"], color="tab:red", lw=1.0, label=label)
        if settle:
            q.axvline(settle, color="0.6", lw=0.6, ls=":", label="settle time" if k == 0 else None)
        q.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=7, borderaxespad=0)
    if metrics:
        def fmt(key, unit=""):
            x = metrics.get(key)
            return "n/a" if x is None else f"{x:.3g}{unit}"
        note = (f"t ≥ {settle:g} s: max|ω−ω*| {fmt('max_speed_err_rpm', ' rpm')}, "
                f"max|i_d| {fmt('max_abs_id_A', ' A')}, max|i_q−i*| {fmt('max_abs_iq_err_A', ' A')}, "
                f"max|θ−θ_est| {fmt('max_abs_angle_err_rad', ' rad')}, voltage-limited "
                f"{100 * (metrics.get('voltage_limited_fraction') or 0):.3g} %; faults: {len(faults)}")
        fig.text(0.5, 0.005, note, ha="center", fontsize=8)
    heading = "\n".join(textwrap.wrap(title, 90))
    if a.subtitle:
        heading += "\n" + "\n".join(textwrap.wrap(a.subtitle, 110))
    fig.suptitle(heading, fontsize=10)
    fig.tight_layout(rect=(0, 0.015, 1, 1))
    out = os.path.join(run, "plot.png")
    fig.savefig(out, dpi=100)
    print(f"plot_run.py: wrote {out}")


if __name__ == "__main__":
    main()
