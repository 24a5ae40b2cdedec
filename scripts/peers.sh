#!/usr/bin/env bash
# The peer benchmarks: installs CGAL, PCL and MeshLab from Debian 12 (libcgal-dev, libpcl-dev,
# meshlab and xvfb for perf/thinning_quality's apss= and rimls=; large), builds perf/ with them in
# build-peers/, and runs perf/peers and perf/normals.
# Usage: scripts/peers.sh [max_n=1000000] [normals_points=100000]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-packages.sh libcgal-dev libpcl-dev meshlab xvfb xauth
LSPROJ_BUILD_DIR=build-peers LSPROJ_CMAKE_ARGS="-DLSPROJ_WITH_PCL=ON -DLSPROJ_BUILD_TESTS=OFF" scripts/setup.sh
build-peers/perf/peers "${1:-1000000}" build-peers/peers.json
build-peers/perf/normals "${2:-100000}" build-peers/normals.json
