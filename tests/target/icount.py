#!/usr/bin/python3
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
            the instructions per function. Two gates (--max, --total-max). Every call's figures
            also go to <workdir>/isr_calls.csv (call index, whole, ADC -> compare, cycles). The replay must be
            bit-identical (the image's exit status 0), or the measurement fails.
            With --placement (the flashable STM32G431 image, linked with the same firmware
            libraries) and --objdump, every call also gets a cycle estimate for the STM32G431 at
            170 MHz (CycleModel below; its assumptions are in tests/target/README.md, "Cycle
            estimate") and a third gate (--cycles-max). --design-gate NAME=ADC,WHOLE,CYCLES gives one
            recorded design its own three gates (a design far heavier than the others).

Usage:
  icount.py routines --qemu Q --nm NM --image ELF --workdir DIR [--caps icount_caps.toml]
                     [--report out.md] [--no-fail] [--keep-trace] [--singlestep]
  icount.py isr      --qemu Q --nm NM --image ELF --workdir DIR --max N --total-max N
                     [--objdump OD --placement STM32.elf --cycles-max N] [--design-gate NAME=A,W,C ...]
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


# ---- cycle estimate (isr mode with --placement): STM32G431, Cortex-M4 at 170 MHz ----

FLASH_WS = 4         # RM0440 Table 29: 4 wait states at HCLK 170 MHz (range 1 boost), as the HAL sets
FLASH_LINE = 8       # bytes per flash read (64-bit wide flash, RM0440 3.3.2)
REFILL = 2           # P: cycles of pipeline refill after a taken branch (Cortex-M4 TRM: 1 to 3)
EXC_ENTRY_EXIT = 22  # exception entry 12 + return 10 cycles (Cortex-M4 TRM 5.5.1, no FP context)
CLOCK_MHZ = 170
PERIOD_US = 50       # 20 kHz PWM
CONDS = {"eq", "ne", "cs", "hs", "cc", "lo", "mi", "pl", "vs", "vc", "hi", "ls", "ge", "lt", "gt", "le", "al"}
SINGLE_LS = {"ldr", "ldrb", "ldrh", "ldrsb", "ldrsh", "ldrex", "ldrexb", "ldrexh", "ldrt", "ldrbt", "ldrht",
             "str", "strb", "strh", "strex", "strexb", "strexh", "strt", "strbt", "strht"}
LOADS = {m for m in SINGLE_LS if m.startswith("ldr")} | {"ldrd", "ldm", "ldmia", "ldmfd", "ldmdb", "ldmea", "pop"}
MULTI_LS = {"ldm", "ldmia", "ldmfd", "ldmdb", "ldmea", "stm", "stmia", "stmea", "stmdb", "stmfd", "push", "pop"}
NO_DEST = {"str", "strb", "strh", "strd", "strt", "strbt", "strht", "stm", "stmia", "stmea", "stmdb", "stmfd", "push",
           "cmp", "cmn", "tst", "teq", "b", "bx", "cbz", "cbnz", "nop", "dmb", "dsb", "isb", "bkpt", "msr", "cpsid",
           "cpsie", "svc", "wfi", "wfe", "sev", "tbb", "tbh", "pld", "it"}
KNOWN = SINGLE_LS | MULTI_LS | NO_DEST | {"ldrd", "udiv", "sdiv", "bl", "blx", "mov", "movw", "movt", "add", "addw",
                                          "sub", "subw", "smull", "umull", "smlal", "umlal", "umaal"}
REG_ALIAS = {"ip": "r12", "fp": "r11", "sl": "r10", "sb": "r9"}
OBJDUMP_LINE = re.compile(r"^\s*([0-9a-f]+):\t([0-9a-f]{4}(?: [0-9a-f]{4})?|[0-9a-f]{8}) *\t(\S+)\s*([^@]*?)\s*(?:@ (.*))?$")


def base_mnemonic(m):
    """The operation of a Thumb-2 mnemonic: width qualifier, flag-setting `s` and condition removed."""
    m = m.split(".")[0]
    if m.startswith("it"):
        return "it"
    if m in KNOWN:
        return m
    if m[-2:] in CONDS and m[:-2] in KNOWN:
        return m[:-2]
    if m.endswith("s") and m[:-1] in KNOWN:
        return m[:-1]
    return m


def split_operands(ops):
    out, depth, cur = [], 0, ""
    for ch in ops:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def reg(tok):
    t = tok.strip().rstrip("!").strip()
    t = REG_ALIAS.get(t, t)
    return t if re.fullmatch(r"r\d+|sp|lr|pc", t) else None


def reg_list(tok):
    regs = []
    for part in tok.strip("{} ").split(","):
        part = part.strip()
        if "-" in part:
            lo, hi = (int(reg(x)[1:]) for x in part.split("-"))
            regs += [f"r{i}" for i in range(lo, hi + 1)]
        elif reg(part):
            regs.append(reg(part))
    return regs


class Insn:
    __slots__ = ("size", "op", "cycles", "ls_single", "mem")

    def __init__(self, size, op, cycles, ls_single):
        self.size, self.op, self.cycles, self.ls_single = size, op, cycles, ls_single
        self.mem = None  # for loads: "flash" (constant data or a flash literal), "ram", "unknown"


class CycleModel:
    """Cycle estimate of the traced instructions as they would run on the STM32G431 at 170 MHz.

    Per instruction the Cortex-M4's cycles (ARM DDI 0439 Table 3-1, zero wait states): 1, a single
    load or store 2 (1 when it follows another one: their address and data phases pipeline),
    LDRD/STRD 3, LDM/STM/PUSH/POP 1 + registers, UDIV/SDIV 12 (their worst case; 2..12 by the
    operands), every multiply including SMULL/UMULL/SMLAL 1; P = REFILL more at every non-sequential
    next instruction (taken branch, call, return). Memory, by where the flashable image (--placement)
    links the function: CCM SRAM and SRAM are zero-wait; flash has FLASH_WS wait states behind the
    ART accelerator. Two bounds: `art_miss` (every flash access misses the ART caches: a block from
    flash takes at least (FLASH_WS + 1) cycles per 8-byte line it spans, FLASH_WS more when entered
    non-sequentially, FLASH_WS more per load from flash (literal pool, or a constant table reached
    through a register that holds a constant's address)); `art_hit` (flash as fast as SRAM). A
    load whose address the per-function scan cannot resolve (through a pointer argument) counts as
    SRAM; their number is reported."""

    def __init__(self, objdump, image, placement, nm, funcs):
        self.insns, words = self._disassemble(objdump, image)
        self.words = words
        self.funcs = funcs
        self.place = {}  # function name -> "ccm" | "flash" in the flashable image
        for lo, hi, name in function_table(nm, placement):
            region = "ccm" if 0x10000000 <= lo < 0x10010000 else ("flash" if 0x08000000 <= lo < 0x08100000 else "ram")
            if self.place.get(name) != "flash":
                self.place[name] = region
        self.unplaced = set()
        self._order = None
        self._starts = [f[0] for f in funcs]
        self.wrapper = self._handler_cycles(objdump, placement, "ADC1_2_IRQHandler")

    @staticmethod
    def _objdump_lines(objdump, image):
        out = subprocess.run([objdump, "-d", image], check=False, capture_output=True, text=True)
        if out.returncode != 0:
            fail(f"'{objdump} -d {image}' failed: {out.stderr.strip()}")
        return out.stdout.splitlines()

    def _disassemble(self, objdump, image):
        insns, words = {}, {}
        for line in self._objdump_lines(objdump, image):
            m = OBJDUMP_LINE.match(line)
            if not m:
                continue
            addr, raw, mnem, ops = int(m.group(1), 16), m.group(2), m.group(3), m.group(4)
            if mnem == ".word":
                words[addr] = int(ops.split()[0], 16) if ops else int(raw, 16)
                continue
            if mnem.startswith("."):
                continue
            size = 2 if len(raw) == 4 else 4
            insns[addr] = (size, mnem, ops, m.group(5) or "")
        return insns, words

    def _handler_cycles(self, objdump, placement, name):
        """The interrupt handler around isr_adc_eoc in the flashable image: its own instructions
        (straight-line, the call counted as 1: its refill is the traced call's first transition)
        with the exception entry and return."""
        lines, inside, cyc, prev_ls = self._objdump_lines(objdump, placement), False, 0, False
        for line in lines:
            if line.endswith(f"<{name}>:"):
                inside = True
                continue
            if inside:
                m = OBJDUMP_LINE.match(line)
                if not m:
                    if not line.strip():
                        break
                    continue
                if m.group(3).startswith("."):
                    continue
                op = base_mnemonic(m.group(3))
                c, ls = self._base_cycles(op, m.group(4))
                cyc += 1 if (ls and prev_ls) else c
                prev_ls = ls
                if op in MULTI_LS and "pc" in reg_list(split_operands(m.group(4))[-1]):
                    cyc += REFILL
        if not inside:
            fail(f"{placement}: no function {name} (the ADC interrupt handler) in its disassembly")
        return cyc + EXC_ENTRY_EXIT

    @staticmethod
    def _base_cycles(op, ops):
        if op in SINGLE_LS:
            return 2, True
        if op in ("ldrd", "strd"):
            return 3, False
        if op in MULTI_LS:
            return 1 + len(reg_list(split_operands(ops)[-1])), False
        if op in ("udiv", "sdiv"):
            return 12, False
        if op in ("tbb", "tbh"):
            return 2, False
        return 1, False

    def _scan(self, lo, hi):
        if self._order is None:
            self._order = sorted(self.insns)
        """Cycles per instruction and the memory of each load of the function [lo, hi): a linear
        scan that follows registers holding a known address (a literal-pool word, MOVW/MOVT,
        a copy or a constant offset of one); any other write forgets it, and so does a call."""
        known = {}
        order = self._order
        for addr in order[bisect.bisect_left(order, lo):bisect.bisect_left(order, hi)]:
            size, mnem, ops, comment = self.insns[addr]
            op = base_mnemonic(mnem)
            c, ls = self._base_cycles(op, ops)
            ins = Insn(size, op, c, ls)
            o = split_operands(ops)
            if op in LOADS:
                if op in ("pop",):
                    base = "sp"
                elif op in MULTI_LS:
                    base = reg(o[0])
                else:
                    mem_op = next((t for t in o if t.startswith("[")), None)
                    base = reg(mem_op.strip("[]").split(",")[0]) if mem_op else None
                if base == "pc":
                    ins.mem = "flash_literal"
                elif base == "sp":
                    ins.mem = "ram"
                elif base in known:
                    ins.mem = "flash" if known[base] < 0x20000000 else "ram"
                else:
                    ins.mem = "unknown"
            self.insns[addr] = ins
            # registers written by this instruction
            if op in ("bl", "blx"):
                for r in ("r0", "r1", "r2", "r3", "r12", "lr"):
                    known.pop(r, None)
                continue
            if op in NO_DEST or not o:
                continue
            if op in ("ldm", "ldmia", "ldmfd", "ldmdb", "ldmea", "pop"):
                for r in reg_list(o[-1]):
                    known.pop(r, None)
                continue
            d = reg(o[0])
            if d is None:
                continue
            val = None
            if op == "ldr" and o[1:] and o[1].startswith("[pc"):
                m = re.search(r"\(([0-9a-f]+) <", comment)
                val = self.words.get(int(m.group(1), 16)) if m else None
            elif op == "movw" and len(o) == 2 and o[1].startswith("#"):
                val = int(o[1][1:], 0) & 0xFFFF
            elif op == "movt" and len(o) == 2 and o[1].startswith("#") and d in known:
                val = (known[d] & 0xFFFF) | ((int(o[1][1:], 0) & 0xFFFF) << 16)
            elif op == "mov" and len(o) == 2 and reg(o[1]) in known:
                val = known[reg(o[1])]
            elif op in ("add", "addw", "sub", "subw") and o[-1].startswith("#"):
                src = reg(o[1]) if len(o) == 3 else d
                if src in known:
                    k = int(o[-1][1:], 0)
                    val = known[src] + (k if op.startswith("add") else -k)
            if op in ("ldrd", "smull", "umull", "smlal", "umlal", "umaal") and len(o) > 1 and reg(o[1]):
                known.pop(reg(o[1]), None)
            if val is None:
                known.pop(d, None)
            else:
                known[d] = val

    def size_of(self, addr):
        ins = self.insns.get(addr)
        if ins is None:
            fail(f"instruction at 0x{addr:08x} executed but not in the image's disassembly")
        return ins.size if isinstance(ins, Insn) else ins[0]

    def _insn(self, addr):
        ins = self.insns.get(addr)
        if ins is None:
            fail(f"instruction at 0x{addr:08x} executed but not in the image's disassembly")
        if not isinstance(ins, Insn):
            i = bisect.bisect_right(self._starts, addr) - 1
            lo, hi = (self.funcs[i][0], self.funcs[i][1]) if i >= 0 and addr < self.funcs[i][1] else (addr, addr + 4)
            self._scan(lo, hi)
            ins = self.insns[addr]
        return ins

    def block_costs(self, tb, func_of):
        """(art_miss cycles, art_hit cycles, in flash, loads of unknown address) of one execution of
        the block without its entry transition."""
        fn = func_of(tb.pc)
        region = self.place.get(fn)
        if region is None:
            self.unplaced.add(fn)
            region = "flash"
        flash = region == "flash"
        exec_c = miss_data = unknown = 0
        prev_ls = False
        lines = set()
        for a in tb.addrs:
            ins = self._insn(a)
            exec_c += 1 if (ins.ls_single and prev_ls) else ins.cycles
            prev_ls = ins.ls_single
            if ins.mem == "flash" or (ins.mem == "flash_literal" and flash):
                miss_data += FLASH_WS
            elif ins.mem == "unknown":
                unknown += 1
            lines.add(a // FLASH_LINE)
            lines.add((a + ins.size - 1) // FLASH_LINE)
        miss = (max(exec_c, len(lines) * (FLASH_WS + 1)) if flash else exec_c) + miss_data
        return miss, exec_c, flash, unknown


class TB:
    """One translation block QEMU executes: its first PC and the addresses of its instructions."""
    __slots__ = ("pc", "addrs", "info", "end", "cyc")

    def __init__(self, pc, addrs):
        self.pc, self.addrs, self.info = pc, addrs, None
        self.end, self.cyc = -2, None  # with a CycleModel: the address after it, its cycle costs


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
    hinf::hal::pwm_write_compare, and the longest call the instructions per function; with `model`
    (CycleModel) its cycle estimates (art_miss whole and to the compare write's return, art_hit)
    and its loads of unknown address. Works on
    translation blocks: a block lies inside one function (it ends at every branch), so a call
    starts and ends at block boundaries exactly as with one instruction per block; a block that
    would straddle a harness or pwm_write_compare boundary stops the measurement."""

    def __init__(self, harnesses, funcs=None, model=None):
        self.harnesses = harnesses
        self.funcs = funcs
        self.model = model     # CycleModel or None
        self.cycles, self.cycles_hit, self.cycles_cmp, self.unknown_loads = [], [], [], []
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
        if self.model:
            tb.end = tb.addrs[-1] + self.model.size_of(tb.addrs[-1])
        tb.info = (inside.pop(), entry_of, len(tb.addrs), n_hal, pwc == {True})
        return tb.info

    def _cyc(self, tb):
        tb.cyc = self.model.block_costs(tb, self._func_of)
        return tb.cyc

    def run(self, blocks):
        breakdown = self.funcs is not None
        model = self.model is not None
        calls = self.calls
        current = None   # harness we are in (or called out of)
        in_call = False
        n = n_hal = 0
        cur = {}         # executions per block of the current call (per function only for the longest)
        in_pwc, n_cmp = False, None  # inside hinf::hal::pwm_write_compare; instructions up to its return
        c_miss = c_hit = c_cmp = unknown = 0  # the call's cycle estimates (CycleModel)
        prev_end = -1    # the address after the last executed block: equal to a block's pc = sequential
        lines = 0
        for block in blocks:
            for tb in block:
                inside, entry_of, k, k_hal, is_pwc = tb.info or self._info(tb)
                seq, prev_end = tb.pc == prev_end, tb.end
                lines += k
                if inside is not None:
                    if in_call and inside == current:
                        calls[current].append(n)
                        if breakdown:
                            self.hal.append(n_hal)
                            self.to_cmp.append(n_cmp if n_cmp is not None else n)
                            if n > self.worst[0]:
                                self.worst = (n, cur)
                        if model:  # the return's refill
                            self.cycles.append(c_miss + REFILL)
                            self.cycles_hit.append(c_hit + REFILL)
                            self.cycles_cmp.append(c_cmp if n_cmp is not None else c_miss + REFILL)
                            self.unknown_loads.append(unknown)
                    in_call = False
                    current = inside
                    continue
                if in_call:
                    n += k
                elif current is not None:
                    if current in entry_of:
                        in_call, n = True, k
                        n_hal, cur, in_pwc, n_cmp = 0, {}, False, None
                        c_miss = c_hit = c_cmp = unknown = 0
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
                            c_cmp = c_miss + REFILL  # with the compare write's return
                if model:
                    b_miss, b_hit, b_flash, b_unknown = tb.cyc or self._cyc(tb)
                    if seq:
                        c_miss += b_miss
                        c_hit += b_hit
                    else:
                        c_miss += b_miss + REFILL + (FLASH_WS if b_flash else 0)
                        c_hit += b_hit + REFILL
                    unknown += b_unknown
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

def cycle_report(a, counter, model, per_design, k_worst):
    """The cycle estimates per design (CycleModel), with the interrupt handler, entry and return."""
    w = model.wrapper
    cyc, hit, cmp_, unk = counter.cycles, counter.cycles_hit, counter.cycles_cmp, counter.unknown_loads
    us = lambda x: x / CLOCK_MHZ
    pct = lambda x: 100.0 * us(x) / PERIOD_US
    rows, k0 = [], 0
    for d, ang, part, _ in per_design:
        n = len(part)
        for label, vals, gate in (("ADC -> compare values, art_miss", cmp_[k0:k0 + n], "-"),
                                  ("whole call, art_miss", cyc[k0:k0 + n], gates_for(a, d)[2]),
                                  ("whole call, art_hit", hit[k0:k0 + n], "-")):
            v = [x + w for x in vals]
            hi = max(v)
            rows.append(f"| {d}: {label} | {min(v)} | {statistics.median(v):g} | {hi} | {us(hi):.2f} | {pct(hi):.1f} % | {gate} |\n")
        k0 += n
    kc = cyc.index(max(cyc))
    unplaced = sorted(model.unplaced)
    return (f"\nCycle estimate, STM32G431 at {CLOCK_MHZ} MHz (tests/target/README.md, \"Cycle estimate\"): flash "
            f"{FLASH_WS} wait states behind the ART accelerator, the functions where {os.path.basename(a.placement)} links "
            f"them (CCM SRAM or flash), branch refill {REFILL}, UDIV/SDIV {12}; every call with the interrupt handler, "
            f"entry and return ({w} cycles). art_miss: every flash access misses the ART caches; art_hit: flash "
            f"as fast as SRAM.\n\n"
            "| design: part | min | median | max | max us | of the 50 us period | gate |\n"
            "|---|---:|---:|---:|---:|---:|---:|\n" + "".join(rows)
            + f"\nMost cycles (art_miss): ISR call {kc}, {max(cyc) + w} cycles, {counter.calls[ISR_HARNESS][kc]} instructions; "
            f"the longest in instructions (call {k_worst}): {cyc[k_worst] + w} cycles. Loads whose address the scan "
            f"could not resolve (counted as SRAM): {unk[kc]} in call {kc} (all from flash: {FLASH_WS * unk[kc]} cycles more), "
            f"at most {max(unk)} per call."
            + (f" Functions not in {os.path.basename(a.placement)} (counted as flash): {', '.join(unplaced)}." if unplaced else "")
            + "\n")


def gates_for(a, design):
    """(ADC -> compare, whole call, cycles) gates of a design: its --design-gate, else the global ones."""
    return a.design_gate.get(design, (a.max, a.total_max, a.cycles_max))


def design_gate(text):
    """--design-gate NAME=ADC,WHOLE,CYCLES -> (NAME, (ADC, WHOLE, CYCLES))."""
    m = re.fullmatch(r"([a-z_]+)=(\d+),(\d+),(\d+)", text)
    if not m:
        raise argparse.ArgumentTypeError(f"'{text}': expected NAME=ADC,WHOLE,CYCLES (three instruction / cycle counts)")
    return m.group(1), (int(m.group(2)), int(m.group(3)), int(m.group(4)))


def mode_isr(a):
    a.design_gate = dict(a.design_gate or [])
    ranges = harness_ranges(a.nm, a.image)
    if ISR_HARNESS not in ranges:
        fail(f"harness {ISR_HARNESS} not found by nm in {a.image}")
    entry = symbol_address(a.nm, a.image, ISR_SYMBOL)
    funcs = function_table(a.nm, a.image)
    model = None
    if a.placement:
        if not a.objdump or a.cycles_max is None:
            fail("--placement needs --objdump and --cycles-max")
        if a.singlestep:
            fail("the cycle estimate (--placement) works on the block trace: drop --singlestep")
        model = CycleModel(a.objdump, a.image, a.placement, a.nm, funcs)
    counter = Counter({ISR_HARNESS: (ranges[ISR_HARNESS], entry)}, funcs, model)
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
    unknown = sorted(set(a.design_gate) - {d for d, _, _, _ in per_design})
    if unknown:
        fail(f"--design-gate for a design the recording does not have: {', '.join(unknown)}")
    design_rows = "".join(
        f"| {d} (angle {ang}): ADC -> compare values | {len(p2)} | {min(p2)} | {statistics.median(p2):g} | {max(p2)} | {gates_for(a, d)[0]} |\n"
        f"| {d} (angle {ang}): whole ISR (with the state update after the compare write) | {len(part)} | {min(part)} | "
        f"{statistics.median(part):g} | {max(part)} | {gates_for(a, d)[1]} |\n"
        for d, ang, part, p2 in per_design)
    g_all = ("per design", "per design") if a.design_gate else (a.max, a.total_max)
    text = ("Cortex-M4 instructions per hinf::app::isr_adc_eoc call on the recorded ISR replay (QEMU "
                 + " ".join(qemu_trace) + f", {counter.lines} traced instructions)\n\n"
                 + "\n".join(replay_lines) + "\n\n"
                 + "| routine | calls | min | median | max | gate |\n|---|---:|---:|---:|---:|---:|\n"
                 + f"| isr_adc_eoc, ADC -> compare values (entry to the compare write's return), all designs | {len(c2)} | {min(c2)} | {statistics.median(c2):g} | {max(c2)} | {g_all[0]} |\n"
                 + f"| isr_adc_eoc, whole call (replay HAL leaves included), all designs | {len(c)} | {lo} | {med:g} | {hi} | {g_all[1]} |\n"
                 + design_rows
                 + f"| of which in the replay HAL's leaf functions (hinf::hal::*) | {len(c)} | {min(hal)} | {statistics.median(hal):g} | {max(hal)} | - |\n"
                 + f"| isr_adc_eoc without the HAL leaves | {len(c)} | {min(own)} | {statistics.median(own):g} | {max(own)} | - |\n"
                 + f"\nLongest call: ISR call {k_worst} (0-based period of the recording), {hi} instructions; per function:\n\n"
                 + "| function | instructions |\n|---|---:|\n"
                 + "".join(f"| {name} | {cnt} |\n" for name, cnt in top))
    if model:
        text += cycle_report(a, counter, model, per_design, k_worst)
    write_report(a.report, text)
    # every call's figures, for finding which periods are long (0-based call index over all recordings)
    with open(os.path.join(a.workdir, "isr_calls.csv"), "w", encoding="utf-8") as f:
        f.write("call,whole,adc_to_compare" + (",cycles_art_miss" if model else "") + "\n")
        for k, (w, t) in enumerate(zip(c, c2)):
            f.write(f"{k},{w},{t}" + (f",{counter.cycles[k] + model.wrapper}" if model else "") + "\n")
    bad = False
    k0 = 0
    for d, _, part, p2 in per_design:
        g_adc, g_whole, g_cyc = gates_for(a, d)
        n = len(part)
        cyc = max(counter.cycles[k0:k0 + n]) + model.wrapper if model else None
        k0 += n
        if model and cyc > g_cyc:
            print(f"icount.py: GATE EXCEEDED: {d}: whole ISR max {cyc} > {g_cyc} cycles "
                  "(art_miss estimate, with the interrupt entry, return and handler)", file=sys.stderr)
            bad = True
        if max(p2) > g_adc:
            print(f"icount.py: GATE EXCEEDED: {d}: ADC -> compare values max {max(p2)} > {g_adc} instructions", file=sys.stderr)
            bad = True
        if max(part) > g_whole:
            print(f"icount.py: GATE EXCEEDED: {d}: whole ISR max {max(part)} > {g_whole} instructions", file=sys.stderr)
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
    i.add_argument("--objdump", help="arm-none-eabi-objdump (with --placement)")
    i.add_argument("--placement", help="the flashable STM32G431 image whose link places each function in CCM SRAM or "
                                       "flash: adds the cycle estimate")
    i.add_argument("--cycles-max", type=int, help="gate: maximum estimated cycles per whole ISR call (art_miss)")
    i.add_argument("--design-gate", type=design_gate, action="append", metavar="NAME=ADC,WHOLE,CYCLES",
                   help="the three gates of one recorded design instead of the global ones (repeatable)")
    a = ap.parse_args()
    return mode_routines(a) if a.mode == "routines" else mode_isr(a)


if __name__ == "__main__":
    sys.exit(main())
