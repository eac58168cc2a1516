#!/usr/bin/env bash
# The whole test suite: host (unit, gains, sim), fuzz (the libFuzzer targets of tests/fuzz, clang,
# HINF_FUZZ_SECONDS each: default 20; it uses the host build's gain tool, so it runs after host),
# host-asan (the same under ASan+UBSan), and the Cortex-M4 cross build with its QEMU tests and
# budget checks. Fails on the first failure.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/bootstrap.sh

jobs=$(nproc)
start=$(date +%s)
for preset in host fuzz host-asan cm4; do
  echo "== preset ${preset}"
  cmake --preset "${preset}" >/dev/null
  cmake --build --preset "${preset}" -j "${jobs}"
  ctest --preset "${preset}" -j "${jobs}"
done
# Trapping overflow debug mode (preset host-trap): the fixed-point core's unit tests and the
# trap death tests only (about 20 s from scratch on 2 cores). The whole unit label under
# host-trap also builds the gain tool (about 7 minutes): run it on request with
#   cmake --preset host-trap && cmake --build --preset host-trap && ctest --preset host-trap -L unit
echo "== preset host-trap (fixed-point core + trap death tests)"
cmake --preset host-trap >/dev/null
cmake --build --preset host-trap -j "${jobs}" --target unit_tests trap_tests
build/host-trap/tests/unit/unit_tests
build/host-trap/tests/unit/trap_tests
echo "== all presets passed in $(( $(date +%s) - start )) s"
