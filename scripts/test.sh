#!/usr/bin/env bash
# The test command: installs what is missing (laz-perf from npm for the LAZ checks), builds, runs
# every doctest suite through ctest, and
# checks that an installed lsproj is usable from another CMake project via find_package(lsproj).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/laz-perf.sh  # the independent LAZ decoder the tests compare against
build_dir=${LSPROJ_BUILD_DIR:-build}
(cd "$build_dir" && ctest --output-on-failure -j"$(nproc)")
scripts/check-install.sh "$build_dir"
