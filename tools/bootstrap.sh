#!/usr/bin/env bash
# Installs the Debian packages the project needs, only when one is missing.
# Called by tools/run_main.sh and tools/run_tests.sh; safe to run again.
case "${1:-}" in
  -h | --help)
    cat <<'TXT'
usage: tools/bootstrap.sh [--help]
Checks that the Debian packages the project needs are installed (dpkg-query) and installs the
missing ones with apt-get (as root). Does nothing when all are there.
exit status: 0 all installed; 2 usage error, or packages missing and not root (the list is
printed); 3 apt-get failed.
TXT
    exit 0 ;;
  "") ;;
  *) echo "bootstrap.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
esac
set -euo pipefail

pkgs=(
  cmake ninja-build g++ clang                      # host build (clang: libFuzzer)
  libclang-rt-14-dev                               # libFuzzer / sanitizer runtimes for clang
  libgtest-dev libgmock-dev libbenchmark-dev       # tests, benchmarks
  libeigen3-dev libtomlplusplus-dev                # gain tool, config files
  gcc-arm-none-eabi libnewlib-arm-none-eabi        # Cortex-M cross build
  libstdc++-arm-none-eabi-newlib
  qemu-system-arm                                  # runs the Cortex-M4 build
  openocd                                          # flashing a board
  python3 python3-matplotlib                       # plots (Debian's Python, not pyenv's)
)

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  exit 0
fi

echo "bootstrap: installing ${missing[*]}"
if [ "$(id -u)" -ne 0 ]; then
  echo "bootstrap: missing packages and not root: install them with apt-get as root" >&2
  exit 2
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq || exit 3
apt-get install -y -qq --no-install-recommends "${missing[@]}" || exit 3
