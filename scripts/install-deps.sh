#!/usr/bin/env bash
# Installs the Debian 12 packages flexloc needs, only those that are missing (apt-get, as root).
set -euo pipefail
packages=(
  build-essential cmake pkg-config gfortran
  libeigen3-dev libslicot-dev liblapack-dev libopenblas-dev
  coinor-libipopt-dev libnlopt-cxx-dev libglpk-dev
  libboost-dev libboost-filesystem-dev libfmt-dev libtomlplusplus-dev nlohmann-json3-dev
  libspectra-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  python3-matplotlib libopenmpi-dev openmpi-bin
  clang-14 libclang-rt-14-dev  # the config fuzzer (scripts/fuzz.sh, libFuzzer)
  libmatio-dev pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
