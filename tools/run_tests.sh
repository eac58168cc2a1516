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
echo "== all presets passed in $(( $(date +%s) - start )) s"
