#!/usr/bin/env bash
# The main job: build the host tree, generate the gain tables, run the emulator on the paper's
# scenarios and write the report and plots to out/ (override with OUT=dir).
usage() {
  cat <<'TXT'
usage: [OUT=dir] tools/run_main.sh [--help]
Builds the host preset (installing missing Debian packages first: tools/bootstrap.sh), then runs
`hil report` on every config/scenarios/fig*.toml (designs robust_adapt and paper, both angle
sources, the sensorless rows again from eight initial rotor angles) into OUT (default out/):
report.md and one directory of trace.csv, metrics.json and plot.png per row; then the tolerance
suite (`hil report --suite tolerance`, design robust_adapt, 32 initial angles) into
OUT/tolerance/report.md.
exit status: as hil (host_sim/README.md, "Exit status"): 0 ok; 2 usage error or missing
packages (not root); 3 the build failed or a report row stopped; 128 + N interrupted by signal N.
TXT
}
case "${1:-}" in
  -h | --help) usage; exit 0 ;;
  "") ;;
  *) echo "run_main.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
esac
set -euo pipefail
cd "$(dirname "$0")/.."
tools/bootstrap.sh

out="${OUT:-out}"
mkdir -p "${out}"
cmake --preset host >/dev/null || exit 3
cmake --build --preset host -j "$(nproc)" || exit 3

bin=build/host
if [ -x "${bin}/host_sim/hil" ]; then
  # the sensorless rows again from eight initial rotor angles (the issue's three first): their spread
  "${bin}/host_sim/hil" report --out "${out}" --initial-angles 0,2,-2.5,1,3,2.5,-1.5,-3
  echo "== report: ${out}/report.md (plots beside it)"
  "${bin}/host_sim/hil" report --suite tolerance --out "${out}/tolerance"
  echo "== tolerance suite: ${out}/tolerance/report.md"
else
  echo "run_main: the emulator (host_sim/hil) is not built yet; running the unit suite instead" >&2
  ctest --preset host -L unit || exit 4
fi
