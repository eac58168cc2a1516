#!/usr/bin/env python3
"""Cortex-M4 instructions per call of the firmware ISR (hinf::app::isr_adc_eoc) on the recorded
ISR replay, with a gate on the maximum (design.md Budgets: CI gate <= 1500 instructions).

Method: icount.py's (the same functions are imported): QEMU runs the replay image
(hinf_isr_replay.elf) in `icount` mode with `-singlestep -d exec,nochain`, the harness
icount_h_isr_adc_eoc replays every recorded period, and a call is counted from the ISR's entry
address until execution is back in the harness: the ISR's own instructions and everything it
calls (the replay HAL's leaf functions included: adc_read_injected, pwm_write_compare, probe,
gates/break/position/time reads; reported apart as well), the harness's loop and comparisons
excluded. For the longest call the report lists the instructions per function. The trace
(several million lines) goes through a FIFO, never to disk. The number of calls found must
equal the number the image reports, and the replay must be bit-identical (the image's exit
status), or the measurement fails.

Usage: isr_icount.py --qemu Q --nm NM --image ELF --workdir DIR --max 1500 [--report out.md] [--no-fail]
Exit status: 0 ok; 1 maximum above --max (unless --no-fail); 2 failed measurement.
"""
import argparse
import re
import bisect
import os
import statistics
import subprocess
import sys
import threading

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import icount  # noqa: E402  (tests/target/icount.py: QEMU options, trace parsing)

ISR_SYMBOL = "_ZN4hinf3app11isr_adc_eocEv"
HARNESS = "icount_h_isr_adc_eoc"


def symbol_address(nm, image, name):
    out = subprocess.run([nm, image], capture_output=True, text=True)
    for line in out.stdout.splitlines():
        p = line.split()
        if len(p) == 3 and p[2] == name:
            return int(p[0], 16) & ~1
    icount.fail(f"symbol {name} not found in {image}")


def function_table(nm, image):
    """Sorted (start, end, name) of the image's functions, for the per-function breakdown."""
    out = subprocess.run([nm, "-S", "-C", "--defined-only", image], capture_output=True, text=True)
    funcs = []
    for line in out.stdout.splitlines():
        p = line.split(maxsplit=3)
        if len(p) == 4 and p[2] in "tTwW":
            lo = int(p[0], 16) & ~1
            funcs.append((lo, lo + int(p[1], 16), p[3]))
    funcs.sort()
    return funcs


def count_with_breakdown(trace, harness_range, entry, funcs):
    """Like icount.count_calls (same start/end rule), plus per call the instructions spent in the
    HAL's leaf functions (hinf::hal::*) and, for the longest call, the instructions per function."""
    lo_h, hi_h = harness_range
    starts = [f[0] for f in funcs]

    def func_of(pc):
        i = bisect.bisect_right(starts, pc) - 1
        if i >= 0 and funcs[i][0] <= pc < funcs[i][1]:
            return funcs[i][2]
        return "?"

    calls, hal, to_cmp = [], [], []
    worst, cur = (-1, {}), {}
    in_call, in_harness_ctx, n, n_hal, lines = False, False, 0, 0, 0
    in_pwc, n_cmp = False, None  # inside hinf::hal::pwm_write_compare; instructions up to its return
    cache = {}
    with open(trace, "r", encoding="ascii", errors="replace") as f:
        for line in f:
            m = icount.TRACE_PC.match(line)
            if not m:
                continue
            lines += 1
            pc = int(m.group(1), 16)
            if lo_h <= pc < hi_h:
                if in_call:
                    calls.append(n)
                    hal.append(n_hal)
                    to_cmp.append(n_cmp if n_cmp is not None else n)
                    if n > worst[0]:
                        worst = (n, cur)
                in_call, in_harness_ctx = False, True
                continue
            if in_call:
                n += 1
            elif in_harness_ctx:
                if pc == entry:
                    in_call, n, n_hal, cur = True, 1, 0, {}
                    in_pwc, n_cmp = False, None
                else:
                    in_harness_ctx = False
                    continue
            else:
                continue
            fn = cache.get(pc)
            if fn is None:
                fn = cache[pc] = func_of(pc)
            cur[fn] = cur.get(fn, 0) + 1
            if fn.startswith("hinf::hal::"):
                n_hal += 1
            # ADC -> compare values: up to the return of the call's first compare write
            if n_cmp is None:
                if fn.startswith("hinf::hal::pwm_write_compare"):
                    in_pwc = True
                elif in_pwc:
                    n_cmp = n - 1
    if lines == 0:
        icount.fail(f"{trace}: no 'Trace' lines")
    return calls, hal, worst, lines, to_cmp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--qemu", required=True)
    ap.add_argument("--nm", required=True)
    ap.add_argument("--image", required=True)
    ap.add_argument("--workdir", required=True)
    ap.add_argument("--max", type=int, required=True,
                    help="gate: maximum instructions from ISR entry to the return of the first compare write")
    ap.add_argument("--total-max", type=int, required=True, help="gate: maximum instructions per whole ISR call")
    ap.add_argument("--report")
    ap.add_argument("--no-fail", action="store_true")
    a = ap.parse_args()

    os.makedirs(a.workdir, exist_ok=True)
    fifo = os.path.join(a.workdir, "isr_trace.fifo")
    if os.path.exists(fifo):
        os.remove(fifo)
    os.mkfifo(fifo)
    ranges = icount.harness_ranges(a.nm, a.image)
    if HARNESS not in ranges:
        icount.fail(f"harness {HARNESS} not found by nm in {a.image}")
    entry = symbol_address(a.nm, a.image, ISR_SYMBOL)
    cmd = [a.qemu, *icount.QEMU_MACHINE, *icount.QEMU_TRACE, "-D", fifo, "-kernel", a.image, "-append", "icount"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    outputs = {}

    def drain():
        outputs["out"], outputs["err"] = proc.communicate(timeout=900)

    t = threading.Thread(target=drain)
    t.start()
    try:
        c, hal, worst, lines, c2 = count_with_breakdown(fifo, ranges[HARNESS], entry, function_table(a.nm, a.image))
    finally:
        t.join()
        os.remove(fifo)
    text = outputs.get("out", "") + outputs.get("err", "")
    calls_made = None
    for line in text.splitlines():
        m = icount.ICOUNT_LINE.match(line.strip())
        if m and m.group(1) == "isr_adc_eoc":
            calls_made = int(m.group(4))
            if int(m.group(3), 16) != entry:
                icount.fail(f"the image reports entry 0x{m.group(3)}, nm says 0x{entry:08x}")
    if proc.returncode != 0 or calls_made is None:
        icount.fail(f"replay run failed (exit {proc.returncode}; not bit-identical or no ICOUNT line): {' '.join(cmd)}\n{text}")
    if len(c) != calls_made:
        icount.fail(f"{len(c)} ISR calls found in the trace, the image made {calls_made}")
    lo, med, hi = min(c), statistics.median(c), max(c)
    own = [x - y for x, y in zip(c, hal)]
    k_worst = c.index(hi)
    top = sorted(worst[1].items(), key=lambda kv: -kv[1])[:12]
    replay_lines = [l for l in text.splitlines() if l.startswith("ISR REPLAY")]
    # per design: the recordings are replayed in order, `periods` ISR calls each
    per_design = []
    k0 = 0
    for l in replay_lines:
        m = re.search(r"design=(\S+) angle=(\S+) periods=(\d+)", l)
        if not m:
            continue
        n = int(m.group(3))
        part, part2 = c[k0:k0 + n], c2[k0:k0 + n]
        if part:
            per_design.append((m.group(1), m.group(2), part, part2))
        k0 += n
    design_rows = "".join(
        f"| {d} (angle {ang}): ADC -> compare values | {len(p2)} | {min(p2)} | {statistics.median(p2):g} | {max(p2)} | {a.max} |\n"
        f"| {d} (angle {ang}): whole ISR (with the state update after the compare write) | {len(part)} | {min(part)} | "
        f"{statistics.median(part):g} | {max(part)} | {a.total_max} |\n"
        for d, ang, part, p2 in per_design)
    report = ("Cortex-M4 instructions per hinf::app::isr_adc_eoc call on the recorded ISR replay (QEMU "
              + " ".join(icount.QEMU_TRACE) + f", {lines} traced instructions)\n\n"
              + "\n".join(replay_lines) + "\n\n"
              + "| routine | calls | min | median | max | gate |\n|---|---:|---:|---:|---:|---:|\n"
              + f"| isr_adc_eoc, ADC -> compare values (entry to the compare write's return), all designs | {len(c2)} | {min(c2)} | {statistics.median(c2):g} | {max(c2)} | {a.max} |\n"
              + f"| isr_adc_eoc, whole call (replay HAL leaves included), all designs | {len(c)} | {lo} | {med:g} | {hi} | {a.total_max} |\n"
              + design_rows
              + f"| of which in the replay HAL's leaf functions (hinf::hal::*) | {len(c)} | {min(hal)} | {statistics.median(hal):g} | {max(hal)} | - |\n"
              + f"| isr_adc_eoc without the HAL leaves | {len(c)} | {min(own)} | {statistics.median(own):g} | {max(own)} | - |\n"
              + f"\nLongest call: ISR call {k_worst} (0-based period of the recording), {hi} instructions; per function:\n\n"
              + "| function | instructions |\n|---|---:|\n"
              + "".join(f"| {name} | {cnt} |\n" for name, cnt in top))
    print(report)
    if a.report:
        with open(a.report, "w", encoding="utf-8") as f:
            f.write(report)
    bad = False
    if max(c2) > a.max:
        print(f"isr_icount.py: GATE EXCEEDED: ADC -> compare values max {max(c2)} > {a.max} instructions (design.md Budgets)",
              file=sys.stderr)
        bad = True
    if hi > a.total_max:
        print(f"isr_icount.py: GATE EXCEEDED: whole ISR max {hi} > {a.total_max} instructions", file=sys.stderr)
        bad = True
    if bad and not a.no_fail:
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
