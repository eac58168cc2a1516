#!/usr/bin/env python3
"""Cortex-M4 instruction counts from a QEMU execution trace: per firmware routine, or per ISR call.

Method (honest by construction, no timing), the same in both modes:
  * The QEMU image runs in `icount` mode: a harness function (extern "C" icount_h_<name>) calls
    the measured function over and over and does nothing else; the image prints
    "ICOUNT <name> harness=<sym> entry=0x.. calls=<n>".
  * QEMU runs with `-d in_asm,exec,nochain -D <trace>`: no block chaining, so every execution
    of a translation block appears once in the trace ("Trace ... [.../pc/...]"), and every
    translation is listed once with the addresses of its instructions ("IN:"). A block ends at
    every branch, so it lies inside one function and runs to its end (no interrupts or faults
    in these images): the executed instructions are the blocks' listed ones. `--singlestep`
    counts with `-singlestep -d exec,nochain` instead (one block per instruction, QEMU 7.2
    spelling; >= 8.1: `-one-insn-per-tb`): the same counts, about five times slower, a
    cross-check of the block rule. The trace goes through a FIFO, never to disk (unless
    --keep-trace).
  * The harness's address range comes from `arm-none-eabi-nm -S`. Each time execution leaves
    the harness AT the measured function's entry address, one call starts; it ends when
    execution is back inside the harness. The instructions in between are the call: the
    function's own instructions including its return and everything it calls; the harness's
    loop, loads, stores and the BL itself are excluded. The number of calls found must equal
    `calls`, or the measurement fails.

Modes:
  routines  hinf_target_tests.elf: one harness per routine over its golden inputs; table of
            min/median/max per routine, checked against the caps of a TOML file. `empty_call`
            (an empty out-of-line function) shows what the method charges for no work (its
            `bx lr`, 1 instruction); the q.h and transforms.h routines are header-inline and are
            measured through out-of-line wrappers (inlined, they save that return).
  isr       hinf_isr_replay.elf: the harness icount_h_isr_adc_eoc replays every recorded period
            through hinf::app::isr_adc_eoc. Per call: the whole call, the part up to the return
            of its first compare write (ADC -> compare values), the instructions in the replay
            HAL's leaf functions (hinf::hal::*); per recording (design); for the longest call
            the instructions per function. Two gates (--max, --total-max). The replay must be
            bit-identical (the image's exit status 0), or the measurement fails.

Usage:
  icount.py routines --qemu Q --nm NM --image ELF --workdir DIR [--caps icount_caps.toml]
                     [--report out.md] [--no-fail] [--keep-trace] [--singlestep]
  icount.py isr      --qemu Q --nm NM --image ELF --workdir DIR --max N --total-max N
                     [--report out.md] [--no-fail] [--keep-trace] [--singlestep]
Exit status: 0 ok; 1 a cap or gate exceeded (unless --no-fail); 2 bad input or a failed
measurement (named in the message).
"""
import argparse
import bisect
import fcntl
import os
import re
import stat
import statistics
import subprocess
import sys
import threading
import time

QEMU_MACHINE = ["-M", "mps2-an386", "-nographic", "-monitor", "none",
                "-semihosting-config", "enable=on,target=native"]
QEMU_BLOCKS = ["-d", "in_asm,exec,nochain"]                  # default: one line per executed block
QEMU_SINGLESTEP = ["-singlestep", "-d", "exec,nochain"]      # --singlestep: one line per instruction

ICOUNT_LINE = re.compile(r"^ICOUNT (\S+) harness=(\S+) entry=0x([0-9a-f]{8}) calls=(\d+)$")
# One executed block: "Trace <cpu>: <host tb> [<cs_base>/<pc>/<flags>/<cflags>] <symbol>", named by
# its bracket. The log has no other "[hex/hex/hex/hex]" (QEMU's other exec line, "Stopped execution
# of TB chain before <p> [<pc>] <symbol>", has one field), so the bracket alone finds it.
TRACE_KEY = re.compile(rb"\[([0-9a-f]+/[0-9a-f]+/[0-9a-f]+/[0-9a-f]+)\]")

ISR_SYMBOL = "_ZN4hinf3app11isr_adc_eocEv"
ISR_HARNESS = "icount_h_isr_adc_eoc"


def fail(msg):
    print(f"icount.py: error: {msg}", file=sys.stderr)
    sys.exit(2)


def nm_lines(nm, image, *opts):
    out = subprocess.run([nm, *opts, image], check=False, capture_output=True, text=True)
    if out.returncode != 0:
        fail(f"'{nm} {' '.join(opts)} {image}' failed: {out.stderr.strip()}")
    return out.stdout.splitlines()


def harness_ranges(nm, image):
    ranges = {}
    for line in nm_lines(nm, image, "-S"):
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith("icount_h_"):
            lo = int(parts[0], 16) & ~1
            ranges[parts[3]] = (lo, lo + int(parts[1], 16))
    return ranges


def symbol_address(nm, image, name):
    for line in nm_lines(nm, image):
        p = line.split()
        if len(p) == 3 and p[2] == name:
            return int(p[0], 16) & ~1
    fail(f"symbol {name} not found in {image}")


def function_table(nm, image):
    """Sorted (start, end, name) of the image's functions, for the per-function breakdown."""
    funcs = []
    for line in nm_lines(nm, image, "-S", "-C", "--defined-only"):
        p = line.split(maxsplit=3)
        if len(p) == 4 and p[2] in "tTwW":
            lo = int(p[0], 16) & ~1
            funcs.append((lo, lo + int(p[1], 16), p[3]))
    funcs.sort()
    return funcs


class TB:
    """One translation block QEMU executes: its first PC and the addresses of its instructions."""
    __slots__ = ("pc", "addrs", "info")

    def __init__(self, pc, addrs):
        self.pc, self.addrs, self.info = pc, addrs, None


class TraceReader:
    """The executed translation blocks of a QEMU log, in order, as lists per block of bytes read.

    Block mode (`-d in_asm,exec,nochain`): the "IN:" listing printed when QEMU translates a block
    gives its instruction addresses; each "Trace" line is one execution of a block, named by
    [cs_base/pc/flags/cflags]. A block translated again (same PC) replaces the old one.
    Single-step mode (`-singlestep -d exec,nochain`): every block is one instruction."""

    def __init__(self, singlestep):
        self.singlestep = singlestep
        self.tbs = {}       # trace key -> TB
        self.fresh = {}     # pc -> TB translated and not yet executed
        self.in_listing = False
        self.addrs = []

    def _tb(self, key):
        pc = int(key.split(b"/")[1], 16)
        if self.singlestep:
            tb = TB(pc, (pc,))
        else:
            tb = self.fresh.pop(pc, None)
            if tb is None:
                fail(f"block {key.decode()} executed without its translation listing (in_asm) in the log")
        self.tbs[key] = tb
        return tb

    def _listing_line(self, line):
        if line.startswith(b"0x"):
            self.addrs.append(int(line.split(b":", 1)[0], 16))
        elif line == b"":
            self.in_listing = False
            if not self.addrs:
                fail("a translation listing (in_asm) without instruction addresses")
            pc = self.addrs[0]
            self.fresh[pc] = TB(pc, tuple(self.addrs))
            for k in [k for k, tb in self.tbs.items() if tb.pc == pc]:
                del self.tbs[k]  # retranslated: the next execution uses the new listing
        else:
            fail(f"unexpected line in a translation listing (in_asm): {line[:80]!r} (QEMU without a disassembler?)")

    def blocks(self, path):
        tail = b""
        with open(path, "rb", buffering=0) as f:
            fifo = stat.S_ISFIFO(os.fstat(f.fileno()).st_mode)
            if fifo and hasattr(fcntl, "F_SETPIPE_SZ"):
                fcntl.fcntl(f.fileno(), fcntl.F_SETPIPE_SZ, 1 << 20)
            while True:
                data = f.read(1 << 20)
                if not data:
                    break
                if fifo and len(data) < (1 << 18):
                    # QEMU writes a line at a time; let the pipe fill instead of waking per line
                    time.sleep(0.002)
                data = tail + data
                cut = data.rfind(b"\n") + 1
                tail = data[cut:]
                yield self._parse(data[:cut])
        if tail:
            yield self._parse(tail + b"\n")

    def _parse(self, data):
        tbs, get = self.tbs, self.tbs.get
        if not self.in_listing and b"IN:" not in data:
            return [get(k) or self._tb(k) for k in TRACE_KEY.findall(data)]
        out = []
        for line in data[:-1].split(b"\n"):
            if self.in_listing:
                self._listing_line(line)
            elif line.startswith(b"IN:"):
                self.in_listing, self.addrs = True, []
            elif line.startswith(b"Trace "):
                m = TRACE_KEY.search(line)
                if m:
                    out.append(get(m.group(1)) or self._tb(m.group(1)))
        return out


class Counter:
    """Instructions per call of each harness's function (the rule in the module docstring).

    harnesses: {harness name: ((lo, hi), entry)}. With `funcs` (function_table), every call also
    gets the instructions in hinf::hal::* and the count up to the return of its first
    hinf::hal::pwm_write_compare, and the longest call the instructions per function. Works on
    translation blocks: a block lies inside one function (it ends at every branch), so a call
    starts and ends at block boundaries exactly as with one instruction per block; a block that
    would straddle a harness or pwm_write_compare boundary stops the measurement."""

    def __init__(self, harnesses, funcs=None):
        self.harnesses = harnesses
        self.funcs = funcs
        self.starts = [f[0] for f in funcs] if funcs else []
        self.calls = {h: [] for h in harnesses}
        self.hal, self.to_cmp = [], []
        self.worst = (-1, {})  # the longest call (the first of equal ones): (count, instructions per function)
        self.lines = 0         # instructions traced
        self._fn = {}

    def _func_of(self, pc):
        fn = self._fn.get(pc)
        if fn is None:
            i = bisect.bisect_right(self.starts, pc) - 1
            fn = self.funcs[i][2] if i >= 0 and self.funcs[i][0] <= pc < self.funcs[i][1] else "?"
            self._fn[pc] = fn
        return fn

    def _harness_of(self, pc):
        for h, ((lo, hi), _) in self.harnesses.items():
            if lo <= pc < hi:
                return h
        return None

    def _info(self, tb):
        """(harness containing the block or None, harnesses whose entry it starts at, instructions,
        of which in hinf::hal::*, block in pwm_write_compare), once per block."""
        inside = {self._harness_of(a) for a in tb.addrs}
        if len(inside) != 1:
            fail(f"the block at 0x{tb.pc:08x} runs into or out of a harness: count with --singlestep")
        entry_of = {h for h, (_, e) in self.harnesses.items() if e == tb.pc}
        n_hal, pwc = 0, set()
        if self.funcs:
            for a in tb.addrs:
                fn = self._func_of(a)
                n_hal += fn.startswith("hinf::hal::")
                pwc.add(fn.startswith("hinf::hal::pwm_write_compare"))
            if len(pwc) != 1:
                fail(f"the block at 0x{tb.pc:08x} runs into or out of pwm_write_compare: count with --singlestep")
        tb.info = (inside.pop(), entry_of, len(tb.addrs), n_hal, pwc == {True})
        return tb.info

    def run(self, blocks):
        breakdown = self.funcs is not None
        calls = self.calls
        current = None   # harness we are in (or called out of)
        in_call = False
        n = n_hal = 0
        cur = {}         # executions per block of the current call (per function only for the longest)
        in_pwc, n_cmp = False, None  # inside hinf::hal::pwm_write_compare; instructions up to its return
        lines = 0
        for block in blocks:
            for tb in block:
                inside, entry_of, k, k_hal, is_pwc = tb.info or self._info(tb)
                lines += k
                if inside is not None:
                    if in_call and inside == current:
                        calls[current].append(n)
                        if breakdown:
                            self.hal.append(n_hal)
                            self.to_cmp.append(n_cmp if n_cmp is not None else n)
                            if n > self.worst[0]:
                                self.worst = (n, cur)
                    in_call = False
                    current = inside
                    continue
                if in_call:
                    n += k
                elif current is not None:
                    if current in entry_of:
                        in_call, n = True, k
                        n_hal, cur, in_pwc, n_cmp = 0, {}, False, None
                    else:
                        current = None  # the harness returned
                        continue
                else:
                    continue
                if breakdown:
                    cur[tb] = cur.get(tb, 0) + 1
                    n_hal += k_hal
                    # ADC -> compare values: up to the return of the call's first compare write
                    if n_cmp is None:
                        if is_pwc:
                            in_pwc = True
                        elif in_pwc:
                            n_cmp = n - k
        self.lines = lines
        if breakdown:
            per_func = {}
            for tb, times in self.worst[1].items():
                for a in tb.addrs:
                    fn = self._func_of(a)
                    per_func[fn] = per_func.get(fn, 0) + times
            self.worst = (self.worst[0], per_func)


def run_traced(a, counter, timeout_s):
    """Runs the image in icount mode under QEMU, feeding the trace to counter.run as it comes."""
    os.makedirs(a.workdir, exist_ok=True)
    trace = os.path.join(a.workdir, "exec_trace.log" if a.keep_trace else "exec_trace.fifo")
    if os.path.exists(trace):
        os.remove(trace)
    if not a.keep_trace:
        os.mkfifo(trace)
    qemu_trace = QEMU_SINGLESTEP if a.singlestep else QEMU_BLOCKS
    cmd = [a.qemu, *QEMU_MACHINE, *qemu_trace, "-D", trace, "-kernel", a.image, "-append", "icount"]
    reader = TraceReader(a.singlestep)
    if a.keep_trace:
        try:
            out = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            fail(f"QEMU did not finish in {timeout_s} s: {' '.join(cmd)}")
        counter.run(reader.blocks(trace))
        text, rc = out.stdout + out.stderr, out.returncode
    else:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        outputs = {}

        def drain():
            try:
                outputs["out"], outputs["err"] = proc.communicate(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                proc.kill()
                outputs["out"], outputs["err"] = proc.communicate()
                outputs["timeout"] = True

        t = threading.Thread(target=drain)
        t.start()
        try:
            counter.run(reader.blocks(trace))
        finally:
            t.join()
            os.remove(trace)
        if outputs.get("timeout"):
            fail(f"QEMU did not finish in {timeout_s} s: {' '.join(cmd)}")
        text, rc = outputs.get("out", "") + outputs.get("err", ""), proc.returncode
    if counter.lines == 0:
        fail(f"no 'Trace' lines from {' '.join(cmd)} (does this QEMU support {' '.join(qemu_trace)}?)")
    # QEMU 7.2 writes semihosting console output (SYS_WRITE0) to its stderr.
    return text, rc, cmd, qemu_trace


def icount_lines(text):
    out = []
    for line in text.splitlines():
        m = ICOUNT_LINE.match(line.strip())
        if m:
            out.append((m.group(1), m.group(2), int(m.group(3), 16), int(m.group(4))))
    return out


def write_report(path, text):
    print(text)
    if path:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)


# ---- routines: per firmware routine, over its golden inputs ----

def load_caps(path):
    import tomllib
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as e:
        fail(f"{path}: cannot read: {e}")
    except tomllib.TOMLDecodeError as e:
        fail(f"{path}: not valid TOML: {e}")
    caps = data.get("max_instructions_per_call")
    if not isinstance(caps, dict) or not caps:
        fail(f"{path}: missing table [max_instructions_per_call]")
    for name, value in caps.items():
        if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
            fail(f"{path}: [max_instructions_per_call] key '{name}': expected a positive integer, got {value!r}")
    return caps


def mode_routines(a):
    caps = load_caps(a.caps) if a.caps else {}
    ranges = harness_ranges(a.nm, a.image)
    # The trace is counted as it streams, so the entries must be known before: the image lists
    # them in a run without the trace (a fraction of a second); the traced run must list the same.
    routines = list_routines(a)
    harnesses = {}
    for name, harness, entry, _ in routines:
        if harness not in ranges:
            fail(f"harness symbol '{harness}' (routine {name}) not found by nm")
        harnesses[harness] = (ranges[harness], entry)
    counter = Counter(harnesses)
    text, rc, cmd, qemu_trace = run_traced(a, counter, 120)
    if rc != 0 or "ICOUNT done" not in text:
        fail(f"QEMU run failed (exit {rc}): {' '.join(cmd)}\n{text}")
    if icount_lines(text) != routines:
        fail("the traced run listed other routines than the listing run:\n" + text)

    rows, problems, over = [], [], []
    for name, harness, _, calls in routines:
        c = counter.calls[harness]
        if len(c) != calls:
            problems.append(f"{name}: {len(c)} calls found in the trace, the image made {calls}")
            continue
        cap = caps.get(name)
        if caps and cap is None:
            problems.append(f"{name}: no cap in {a.caps} [max_instructions_per_call]")
        lo, med, hi = min(c), statistics.median(c), max(c)
        if cap is not None and hi > cap:
            over.append(f"{name}: max {hi} > cap {cap}")
        rows.append((name, calls, lo, med, hi, cap))
    for name in caps:
        if name not in {r[0] for r in routines}:
            problems.append(f"{a.caps}: cap for unknown routine '{name}'")

    table = ["| routine | calls | min | median | max | cap |", "|---|---:|---:|---:|---:|---:|"]
    for name, calls, lo, med, hi, cap in rows:
        table.append(f"| {name} | {calls} | {lo} | {med:g} | {hi} | {cap if cap is not None else '-'} |")
    write_report(a.report, "Cortex-M4 instructions per call (QEMU " + " ".join(qemu_trace) + " trace, "
                 f"{counter.lines} traced instructions; counts from routine entry to its return inclusive, "
                 "call-site set-up and BL excluded)\n\n" + "\n".join(table) + "\n")
    if problems:
        fail("measurement problems:\n  " + "\n  ".join(problems))
    if over:
        print("icount.py: CAP EXCEEDED:\n  " + "\n  ".join(over), file=sys.stderr)
        return 0 if a.no_fail else 1
    return 0


def list_routines(a):
    """The image's ICOUNT lines from a run without the trace (a fraction of a second)."""
    cmd = [a.qemu, *QEMU_MACHINE, "-kernel", a.image, "-append", "icount"]
    try:
        out = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        fail(f"QEMU did not finish in 120 s: {' '.join(cmd)}")
    text = out.stdout + out.stderr
    if out.returncode != 0 or "ICOUNT done" not in text:
        fail(f"QEMU run failed (exit {out.returncode}): {' '.join(cmd)}\n{text}")
    routines = icount_lines(text)
    if not routines:
        fail("the image printed no ICOUNT lines")
    return routines


# ---- isr: per call of hinf::app::isr_adc_eoc on the recorded ISR replay ----

def mode_isr(a):
    ranges = harness_ranges(a.nm, a.image)
    if ISR_HARNESS not in ranges:
        fail(f"harness {ISR_HARNESS} not found by nm in {a.image}")
    entry = symbol_address(a.nm, a.image, ISR_SYMBOL)
    counter = Counter({ISR_HARNESS: (ranges[ISR_HARNESS], entry)}, function_table(a.nm, a.image))
    text, rc, cmd, qemu_trace = run_traced(a, counter, 900)
    calls_made = None
    for name, _, e, calls in icount_lines(text):
        if name == "isr_adc_eoc":
            calls_made = calls
            if e != entry:
                fail(f"the image reports entry 0x{e:08x}, nm says 0x{entry:08x}")
    if rc != 0 or calls_made is None:
        fail(f"replay run failed (exit {rc}; not bit-identical or no ICOUNT line): {' '.join(cmd)}\n{text}")
    c, hal, c2 = counter.calls[ISR_HARNESS], counter.hal, counter.to_cmp
    if len(c) != calls_made:
        fail(f"{len(c)} ISR calls found in the trace, the image made {calls_made}")
    lo, med, hi = min(c), statistics.median(c), max(c)
    own = [x - y for x, y in zip(c, hal)]
    k_worst = c.index(hi)
    top = sorted(counter.worst[1].items(), key=lambda kv: -kv[1])[:12]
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
    write_report(a.report,
                 "Cortex-M4 instructions per hinf::app::isr_adc_eoc call on the recorded ISR replay (QEMU "
                 + " ".join(qemu_trace) + f", {counter.lines} traced instructions)\n\n"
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
    bad = False
    if max(c2) > a.max:
        print(f"icount.py: GATE EXCEEDED: ADC -> compare values max {max(c2)} > {a.max} instructions", file=sys.stderr)
        bad = True
    if hi > a.total_max:
        print(f"icount.py: GATE EXCEEDED: whole ISR max {hi} > {a.total_max} instructions", file=sys.stderr)
        bad = True
    return 1 if bad and not a.no_fail else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="mode", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--qemu", required=True)
    common.add_argument("--nm", required=True)
    common.add_argument("--image", required=True)
    common.add_argument("--workdir", required=True)
    common.add_argument("--report", help="write the table (Markdown) here")
    common.add_argument("--no-fail", action="store_true", help="report caps or gates exceeded, exit 0")
    common.add_argument("--keep-trace", action="store_true", help="write the trace to <workdir>/exec_trace.log and keep it")
    common.add_argument("--singlestep", action="store_true",
                        help="trace one instruction per block (QEMU -singlestep): the same counts, about 5x slower; a cross-check")
    r = sub.add_parser("routines", parents=[common], help="per routine over its golden inputs (hinf_target_tests.elf)")
    r.add_argument("--caps", help="TOML file with [max_instructions_per_call]")
    i = sub.add_parser("isr", parents=[common], help="per isr_adc_eoc call on the ISR replay (hinf_isr_replay.elf)")
    i.add_argument("--max", type=int, required=True,
                   help="gate: maximum instructions from ISR entry to the return of the first compare write")
    i.add_argument("--total-max", type=int, required=True, help="gate: maximum instructions per whole ISR call")
    a = ap.parse_args()
    return mode_routines(a) if a.mode == "routines" else mode_isr(a)


if __name__ == "__main__":
    sys.exit(main())
