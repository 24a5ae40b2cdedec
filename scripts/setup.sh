#!/usr/bin/env bash
# Installs lsproj's build dependencies from Debian 12 packages (only what is missing) and builds
# it in build/ (Release). Used by scripts/test.sh, scripts/demo.sh, the Dockerfile and CI.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake libeigen3-dev libtbb-dev libxsimd-dev libnanoflann-dev doctest-dev nlohmann-json3-dev libpng-dev libpugixml-dev libcli11-dev help2man
  python3-dev pybind11-dev python3-numpy python3-pytest
  libocct-data-exchange-dev libocct-modeling-algorithms-dev)
scripts/install-packages.sh "${packages[@]}"

build_dir=${LSPROJ_BUILD_DIR:-build}
# STEP and IGES are required here (LSPROJ_REQUIRE_CAD): a build without them is a CMake option away.
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release -DLSPROJ_REQUIRE_CAD=ON ${LSPROJ_CMAKE_ARGS:-}
cmake --build "$build_dir" -j"$(nproc)"
