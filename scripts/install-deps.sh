#!/usr/bin/env bash
# Installs every build and test dependency of entangle from Debian 12 packages.
# Idempotent: when every package is already installed it does nothing (no apt-get update).
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev
  libsuitesparse-dev libmetis-dev
  # MUMPS's sequential LU (docs/performance.md, "Session 28"): the library and its headers
  # only; libmumps-seq-dev would pull in the MPI build and Open MPI.
  libmumps-seq-5.5 libmumps-headers-dev
  # OpenBLAS, serial (docs/performance.md, "Session 28"): the alternatives system puts it
  # behind libblas.so.3 and liblapack.so.3 (over ATLAS and the reference BLAS). It chooses its
  # kernels for the CPU when loaded; entangle pins them (OPENBLAS_CORETYPE=Haswell on every CPU
  # with AVX2 and FMA), so the same build takes the same kernels on every such machine (the
  # OpenBLAS version and variant still matter). Every run records its BLAS and kernels in
  # metadata.json.
  libopenblas0-serial
  libyaml-cpp-dev
  libcli11-dev
  libspdlog-dev libfmt-dev
  nlohmann-json3-dev
  libhdf5-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-matplotlib python3-numpy python3-scipy
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
