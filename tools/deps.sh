#!/usr/bin/env bash
# Installs the Debian 12 packages the build, the tests, the plots, the
# loop-timing benchmark (rt-tests: cyclictest), the candump log check
# (can-utils: log2asc) and the fuzz targets (clang-14; libFuzzer and clang's
# sanitizer runtimes are in libclang-rt-14-dev) need, only those that are
# missing. Sourced by tools/quickstart.sh, tools/test.sh and tools/fuzz.sh.
set -euo pipefail

CDPR_DEB_PACKAGES=(
  cmake ninja-build g++ pkg-config clang-format
  libeigen3-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-matplotlib
  rt-tests
  can-utils
  clang-14 libclang-rt-14-dev
)

cdpr_install_deps() {
  local missing=()
  for p in "${CDPR_DEB_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  echo "== installing missing Debian packages: ${missing[*]}"
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}
