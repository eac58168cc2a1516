#!/usr/bin/python3
"""Dependencies of the firmware point down only (firmware/README.md, "Layers").

Every #include in firmware/<folder>/ must name a folder that <folder> may depend on (LAYERS
below): a lower layer, a generated header (board/, motor/, tables/) or, for app/ only, the HAL
contract (hal/hal.h). Anything else fails: an upward include (control -> drive, drive -> app,
...), the emulator (sim/...), a HAL back end (hal_host/..., hal_stm32g4/..., hal_board/...), a
path out of the tree (../...). A quoted include without a folder must name a file of the same
folder; <header> without a folder is the standard library.

Usage: check_layers.py <firmware dir>
Exit status (the project's table, host_sim/README.md "Exit status"): 0 every include allowed;
4 an include against the layer order (each one named with file:line); 2 bad input (no such
directory, a folder missing from LAYERS); 1 internal error.
"""
import os
import re
import sys

# folder -> the folders its sources may include (itself included). Bottom to top.
GENERATED = {"board", "motor", "tables", "build_info"}
LAYERS = {
    "fixed": {"fixed"},
    "util": {"util"},
    "proto": {"proto"},
    "foc": {"foc", "fixed"},
    "units": {"units", "fixed", "board"},
    "control": {"control", "foc", "fixed", "util", "units"} | GENERATED,
    # (image/: the designs the image carries, drive/image.h)
    "drive": {"drive", "control", "foc", "fixed", "util", "units", "image"} | GENERATED,
    "app": {"app", "drive", "control", "foc", "fixed", "util", "units", "proto", "hal", "image"} | GENERATED,
}
SOURCES = (".h", ".hpp", ".cpp", ".cc", ".inc")
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def check(root):
    bad, files = [], 0
    for folder in sorted(os.listdir(root)):
        path = os.path.join(root, folder)
        if not os.path.isdir(path):
            continue
        if folder not in LAYERS:
            print(f"check_layers.py: {path}: folder '{folder}' is not in the layer table (tools/check_layers.py LAYERS)",
                  file=sys.stderr)
            sys.exit(2)
        allowed = LAYERS[folder]
        for dirpath, _, names in os.walk(path):
            for name in sorted(names):
                if not name.endswith(SOURCES):
                    continue
                files += 1
                src = os.path.join(dirpath, name)
                rel = os.path.relpath(src, root)
                with open(src, encoding="utf-8", errors="replace") as f:
                    for lineno, line in enumerate(f, 1):
                        m = INCLUDE.match(line)
                        if not m:
                            continue
                        kind, inc = m.groups()
                        if "/" not in inc:
                            if kind == "<" or os.path.exists(os.path.join(dirpath, inc)):
                                continue
                            why = "a quoted include without a folder must be a file of the same folder"
                        else:
                            top = inc.split("/", 1)[0]
                            if top in allowed:
                                continue
                            why = f"{folder}/ may include only {', '.join(sorted(allowed))}"
                        bad.append(f"{rel}:{lineno}: #include {kind}{inc}{'>' if kind == '<' else kind}: {why}")
    return bad, files


def main():
    if sys.argv[1:2] in (["--help"], ["-h"]):
        print(__doc__)
        return 0
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        print(__doc__.strip().split("\n\n")[2], file=sys.stderr)
        return 2
    bad, files = check(sys.argv[1])
    if bad:
        print("\n".join(bad))
        print(f"check_layers.py: {len(bad)} includes against the layer order in {sys.argv[1]} (firmware/README.md, \"Layers\")")
        return 4
    print(f"check_layers.py: {files} files, every include follows the layer order")
    return 0


if __name__ == "__main__":
    sys.exit(main())
