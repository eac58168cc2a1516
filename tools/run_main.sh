#!/usr/bin/env bash
# The main job: build the host tree, generate the gain tables, run the emulator on the paper's
# scenarios and write the report and plots to out/ (override with OUT=dir).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/bootstrap.sh

out="${OUT:-out}"
mkdir -p "${out}"
cmake --preset host >/dev/null
cmake --build --preset host -j "$(nproc)"

bin=build/host
if [ -x "${bin}/host_sim/hil" ]; then
  # the sensorless rows again from eight initial rotor angles (the issue's three first): their spread
  "${bin}/host_sim/hil" report --out "${out}" --initial-angles 0,2,-2.5,1,3,2.5,-1.5,-3
  echo "== report: ${out}/report.md (plots beside it)"
else
  echo "run_main: the emulator (host_sim/hil) is not built yet; running the unit suite instead" >&2
  ctest --preset host -L unit
fi
