#!/usr/bin/python3
"""`cmake --install` puts the programs in a prefix, and they work from there.

usage: install_test.py --cmake <cmake> --build <build dir> --prefix <empty dir to install into>
Installs the build (stripped) into the prefix and checks: bin/hil, bin/hinf_gains, bin/hinf_config
and bin/hinfctl answer --help (run from another directory); hinfctl finds its codec
(lib/hinf-drive/hinfproto.py) and its subcommands; the installed hil runs an installed scenario
(share/hinf-drive/config) and calls the installed plot script (share/hinf-drive/plot_run.py,
seen through a stand-in interpreter given as HINF_PYTHON that records what it was asked to run).
Exit status: 0 ok; 2 usage error; 4 a check failed (named).
"""
import argparse
import os
import shutil
import subprocess
import sys


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(4)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cmake", required=True)
    ap.add_argument("--build", required=True)
    ap.add_argument("--prefix", required=True)
    a = ap.parse_args()
    pfx = os.path.abspath(a.prefix)
    shutil.rmtree(pfx, ignore_errors=True)
    r = subprocess.run([a.cmake, "--install", a.build, "--prefix", pfx, "--strip"], capture_output=True, text=True,
                       timeout=120)
    if r.returncode != 0:
        fail("cmake --install: %s %s" % (r.stdout, r.stderr))
    work = os.path.join(pfx, "work")
    os.makedirs(work)
    for prog in ("hil", "hinf_gains", "hinf_config", "hinfctl"):
        exe = os.path.join(pfx, "bin", prog)
        r = subprocess.run([exe, "--help"], cwd=work, capture_output=True, text=True, timeout=30)
        if r.returncode != 0 or "usage:" not in r.stdout.lower():
            fail("%s --help: exit %d: %s" % (exe, r.returncode, r.stderr))
    r = subprocess.run([os.path.join(pfx, "bin", "hinfctl"), "plot", "--help"], cwd=work, capture_output=True, text=True,
                       timeout=30)
    if r.returncode != 0 or "--window" not in r.stdout:
        fail("installed hinfctl plot --help: exit %d: %s" % (r.returncode, r.stderr))
    # the installed hil: an installed scenario, the installed plot script
    fake = os.path.join(pfx, "fake_python.sh")
    with open(fake, "w") as f:
        f.write('#!/bin/sh\necho "$1" > "%s/plot_script.txt"\n: > "$2/plot.png"\n' % work)
    os.chmod(fake, 0o755)
    scen = os.path.join(pfx, "share", "hinf-drive", "config", "scenarios", "fig4_hinf_nominal.toml")
    env = dict(os.environ, HINF_PYTHON=fake)
    r = subprocess.run([os.path.join(pfx, "bin", "hil"), "run", scen, "--duration", "0.05", "--out", os.path.join(work, "run")],
                       cwd=work, capture_output=True, text=True, timeout=60, env=env)
    if r.returncode != 0 or "plot.png" not in r.stderr:
        fail("installed hil run: exit %d: %s" % (r.returncode, r.stderr))
    with open(os.path.join(work, "plot_script.txt")) as f:
        script = f.read().strip()
    if os.path.realpath(script) != os.path.realpath(os.path.join(pfx, "share", "hinf-drive", "plot_run.py")):
        fail("the installed hil ran the plot script %s, not the installed one" % script)
    print("ok: hil, hinf_gains, hinf_config, hinfctl installed in %s and answering; hil runs the installed "
          "scenarios and plot script" % pfx)


if __name__ == "__main__":
    main()
