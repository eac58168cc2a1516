#!/usr/bin/env python3
"""Size report and budget check of an STM32G431 image (the image budgets of README.md, Performance).

Usage: size_check.py --size arm-none-eabi-size --elf image.elf --report image.size.md
                     [--code-max 65536] [--image-max 122880] [--ram-max 8192]
                     [--nm arm-none-eabi-nm --absent REGEX ...]

Classes (sections of stm32g431xb.ld):
  code    .isr_vector, .text, .ccmram_text (ISR code run from CCM SRAM), .ARM.exidx, .init_array
  tables  .rodata (constants: gain tables, sin table, reference profiles, strings)
  image   everything stored in flash: code + tables + .data load image
  RAM     static RAM: .data + .bss + .ccmram_data + .ccmram_bss (the stack, 4 KiB, is reported apart)
  (.link_checks: link-time checks, not in the image, not listed)
Budgets: code <= 64 KiB (tables not included), image <= 120 KiB, static RAM <= 8 KiB. The image
budget is the flash's (128 KiB less the parameters' pages); the code budget only guards the code's
growth: 64 KiB since the robust_adapt image (61.1 KiB of code, 113 KiB image) joined the build (60
before; 32 and 96 KiB before the named parameters, the flash record store and the motor
identification). The G431's flash is 128 KiB, its top 4 KiB the parameters' record.
--absent: the image must hold no symbol (demangled) that matches any REGEX: the code and tables
of the designs the image leaves out (firmware/drive/image.h), named when one is there.
Exit status: 0 within budget, 1 a budget exceeded or an absent symbol present (named), 2 bad input.
"""
import argparse
import re
import subprocess
import sys

CODE = (".isr_vector", ".text", ".ccmram_text", ".ARM.exidx", ".init_array")
TABLES = (".rodata",)
RAM = (".data", ".bss", ".ccmram_data", ".ccmram_bss")
FLASH_ONLY = (".isr_vector", ".text", ".rodata", ".ARM.exidx", ".init_array")
LOADED = (".data", ".ccmram_text", ".ccmram_data")  # copied from flash at reset


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", required=True)
    ap.add_argument("--elf", required=True)
    ap.add_argument("--report", required=True)
    ap.add_argument("--code-max", type=int, default=64 * 1024)
    ap.add_argument("--image-max", type=int, default=120 * 1024)
    ap.add_argument("--ram-max", type=int, default=8 * 1024)
    ap.add_argument("--stack", type=int, default=4096)
    ap.add_argument("--nm", default=None)
    ap.add_argument("--absent", action="append", default=[])
    a = ap.parse_args()
    out = subprocess.run([a.size, "-A", "-d", a.elf], capture_output=True, text=True)
    if out.returncode != 0:
        print(f"size_check.py: error: '{a.size} -A -d {a.elf}' failed: {out.stderr.strip()}", file=sys.stderr)
        return 2
    sec = {}
    for line in out.stdout.splitlines():
        p = line.split()
        if len(p) == 3 and p[0].startswith(".") and p[1].isdigit():
            sec[p[0]] = (int(p[1]), int(p[2]))
    if ".text" not in sec or ".isr_vector" not in sec:
        print(f"size_check.py: error: {a.elf}: no .text/.isr_vector section (not an STM32 image?)", file=sys.stderr)
        return 2
    s = lambda names: sum(sec.get(n, (0, 0))[0] for n in names)
    code, tables, ram = s(CODE), s(TABLES), s(RAM)
    image = s(FLASH_ONLY) + s(LOADED)
    rows = [(n, sec[n][0], f"0x{sec[n][1]:08x}") for n in sec if sec[n][0] > 0 and not n.startswith((".debug", ".comment", ".ARM.attributes", ".link_checks"))]
    name = a.elf.rsplit("/", 1)[-1]
    lines = [f"## Size of {name}", "", "| section | bytes | address |", "|---|---:|---|"]
    lines += [f"| {n} | {b} | {addr} |" for n, b, addr in rows]
    lines += ["", "| class | bytes | budget | use |", "|---|---:|---:|---:|",
              f"| code (vectors, .text, CCM ISR code, exidx, init) | {code} | {a.code_max} | {100.0 * code / a.code_max:.1f} % |",
              f"| tables (.rodata: constants, tables) | {tables} | - | - |",
              f"| flash image (code + tables + .data load) | {image} | {a.image_max} | {100.0 * image / a.image_max:.1f} % |",
              f"| static RAM (.data + .bss + CCM data/bss) | {ram} | {a.ram_max} | {100.0 * ram / a.ram_max:.1f} % |",
              f"| main stack (reserved, not in static RAM) | {a.stack} | - | - |", ""]
    text = "\n".join(lines)
    with open(a.report, "w", encoding="utf-8") as f:
        f.write(text + "\n")
    print(text)
    over = []
    if code > a.code_max:
        over.append(f"code {code} B > {a.code_max} B")
    if image > a.image_max:
        over.append(f"flash image {image} B > {a.image_max} B")
    if ram > a.ram_max:
        over.append(f"static RAM {ram} B > {a.ram_max} B")
    if over:
        print(f"size_check.py: {name}: BUDGET EXCEEDED: " + "; ".join(over), file=sys.stderr)
        return 1
    if a.absent:
        if a.nm is None:
            print("size_check.py: error: --absent needs --nm", file=sys.stderr)
            return 2
        nm = subprocess.run([a.nm, "-C", a.elf], capture_output=True, text=True)
        if nm.returncode != 0:
            print(f"size_check.py: error: '{a.nm} -C {a.elf}' failed: {nm.stderr.strip()}", file=sys.stderr)
            return 2
        pats = [re.compile(p) for p in a.absent]
        found = [l.split(" ", 2)[-1] for l in nm.stdout.splitlines() if any(p.search(l) for p in pats)]
        if found:
            print(f"size_check.py: {name}: a design the image leaves out is linked: {found[0]} (and {len(found) - 1} more)",
                  file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
