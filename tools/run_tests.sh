#!/usr/bin/env bash
# The whole test suite: host (unit, gains, sim), fuzz (the libFuzzer targets of tests/fuzz, clang,
# HINF_FUZZ_SECONDS each: default 10, from the committed corpus; it uses the host build's gain
# tool, so it runs after host), host-asan (the same under ASan+UBSan, except the gain tool's own
# tests), and the Cortex-M4 cross build with its QEMU tests and budget checks. host-asan and cm4
# take their host tools (gain tables, config headers) from the host build: the Eigen gain tool is
# compiled and tested once, in the host tree. Stops at the first failure.
usage() {
  cat <<'TXT'
usage: tools/run_tests.sh [--help]
Builds and tests every preset in turn (host, fuzz, host-asan, cm4, with the host-trap fixed-point
core beside the cm4 tests): about 11 minutes on 2 cores from a clean tree (tests/README.md, "Time
of the full test command"). Installs missing Debian packages first
(tools/bootstrap.sh). Environment: HINF_FUZZ_SECONDS (per fuzz target, default 10).
exit status: 0 all passed; 2 usage error or missing packages (not root); 3 a configure or build
step failed (or the package installation); 4 a test failed; 128 + N interrupted by signal N.
TXT
}
case "${1:-}" in
  -h | --help) usage; exit 0 ;;
  "") ;;
  *) echo "run_tests.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
esac
set -euo pipefail
cd "$(dirname "$0")/.."
tools/bootstrap.sh

jobs=$(nproc)
start=$(date +%s)
fuzz_seconds="${HINF_FUZZ_SECONDS:-10}"
host_tools=(-DHINF_GAIN_TOOL="${PWD}/build/host/tools/hinf_gains/hinf_gains"
            -DHINF_CONFIG_TOOL="${PWD}/build/host/tools/config/hinf_config")
# Trapping overflow debug mode (preset host-trap): the fixed-point core's unit tests and the
# trap death tests only (about 50 s of CPU). The whole unit label under host-trap also builds the
# gain tool (about 7 minutes): run it on request with
#   cmake --preset host-trap && cmake --build --preset host-trap && ctest --preset host-trap -L unit
host_trap() {
  cmake --preset host-trap >/dev/null || return 3
  cmake --build --preset host-trap -j "${jobs}" --target unit_tests trap_tests || return 3
  build/host-trap/tests/unit/unit_tests || return 4
  build/host-trap/tests/unit/trap_tests || return 4
}
trap_pid=""
for preset in host fuzz host-asan cm4; do
  echo "== preset ${preset}"
  args=()
  case "${preset}" in
    fuzz) args=(-DHINF_FUZZ_SECONDS="${fuzz_seconds}") ;;
    host-asan | cm4) args=("${host_tools[@]}") ;;
  esac
  t0=$(date +%s)
  cmake --preset "${preset}" "${args[@]}" >/dev/null || exit 3
  cmake --build --preset "${preset}" -j "${jobs}" || exit 3
  t1=$(date +%s)
  if [[ "${preset}" == cm4 ]]; then
    # host-trap builds and runs beside the cm4 tests, whose longest (the ISR trace) holds one core.
    mkdir -p build
    host_trap > build/host-trap.log 2>&1 &
    trap_pid=$!
  fi
  ctest --preset "${preset}" -j "${jobs}" || { [[ -n "${trap_pid}" ]] && kill "${trap_pid}" 2>/dev/null; exit 4; }
  echo "== preset ${preset}: build $(( t1 - t0 )) s, tests $(( $(date +%s) - t1 )) s"
done
echo "== preset host-trap (fixed-point core + trap death tests; built beside the cm4 tests; log build/host-trap.log)"
trap_rc=0
wait "${trap_pid}" || trap_rc=$?
tail -n 5 build/host-trap.log
if (( trap_rc != 0 )); then
  echo "== preset host-trap failed (exit ${trap_rc}): build/host-trap.log" >&2
  cat build/host-trap.log >&2
  exit "${trap_rc}"
fi
echo "== all presets passed in $(( $(date +%s) - start )) s"
