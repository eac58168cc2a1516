#!/usr/bin/python3
"""Every host program and script answers --help without doing its job.

usage: help_test.py --src <source dir> -- <program> [<program> ...]
Runs `<program> --help` (scripts: with their shebang's interpreter, as a user would) in an empty
temporary directory for each program given plus the repository's scripts, and checks: exit status
0, a usage text on stdout ("usage:"), nothing written into the directory, done within 30 s (no job ran).
Exit status: 0 all answered; 2 usage error; 4 a program did not (each named).
"""
import os
import subprocess
import sys
import tempfile

SCRIPTS = ["tools/hinfctl.py", "tools/run_tests.sh", "tools/run_main.sh", "tools/bootstrap.sh", "host_sim/plot/plot_run.py",
           "tests/proto/e2e_test.py", "tests/proto/test_hinfproto.py", "tests/proto/test_hinfctl.py",
           "tests/sim/hil_signal_test.py", "tests/sim/hil_report_test.py", "tools/check_layers.py", "tests/fuzz/make_corpus.py",
           "tests/target/icount.py", "tests/help_test.py", "tests/install_test.py"]


def main():
    if "--help" in sys.argv[1:2] or "-h" in sys.argv[1:2]:
        print(__doc__)
        return 0
    if len(sys.argv) < 4 or sys.argv[1] != "--src" or "--" not in sys.argv:
        print(__doc__, file=sys.stderr)
        return 2
    src = sys.argv[2]
    programs = sys.argv[sys.argv.index("--") + 1:] + [os.path.join(src, s) for s in SCRIPTS]
    bad = []
    for p in programs:
        with tempfile.TemporaryDirectory() as cwd:
            try:
                r = subprocess.run([p, "--help"], cwd=cwd, capture_output=True, text=True, timeout=30)
            except (OSError, subprocess.TimeoutExpired) as e:
                bad.append("%s: %s" % (p, e))
                continue
            left = os.listdir(cwd)
            if r.returncode != 0 or "usage:" not in r.stdout.lower() or left:
                bad.append("%s --help: exit %d, %d characters of usage on stdout, wrote %s; stderr: %s"
                           % (p, r.returncode, len(r.stdout), left or "nothing", r.stderr.strip()[:300]))
    if bad:
        print("FAIL:\n  " + "\n  ".join(bad))
        return 4
    print("ok: %d programs and scripts answer --help" % len(programs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
