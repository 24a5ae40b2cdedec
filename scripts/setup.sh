#!/usr/bin/env bash
# Installs lsproj's build dependencies from Debian 12 packages (only what is missing) and builds
# it in build/ (Release). Used by scripts/test.sh, scripts/demo.sh, the Dockerfile and CI.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake libeigen3-dev libtbb-dev libxsimd-dev libnanoflann-dev doctest-dev nlohmann-json3-dev libpng-dev libcli11-dev help2man
  python3-dev pybind11-dev python3-numpy python3-pytest)
scripts/install-packages.sh "${packages[@]}"

build_dir=${LSPROJ_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${LSPROJ_CMAKE_ARGS:-}
cmake --build "$build_dir" -j"$(nproc)"
