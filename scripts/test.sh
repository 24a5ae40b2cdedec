#!/usr/bin/env bash
# The test command: installs what is missing (laz-perf and web-e57 from npm for the LAZ and E57 checks), builds, runs
# every doctest suite through ctest, and
# checks that an installed lsproj is usable from another CMake project via find_package(lsproj).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/decoders.sh  # the independent LAZ and E57 decoders the tests compare against
build_dir=${LSPROJ_BUILD_DIR:-build}
(cd "$build_dir" && ctest --output-on-failure -j"$(nproc)")
scripts/check-install.sh "$build_dir"
