#!/usr/bin/env bash
# The peer benchmarks: installs CGAL and PCL from Debian 12 (libcgal-dev, libpcl-dev; large),
# builds perf/ with them in build-peers/, and runs perf/peers and perf/normals.
# Usage: scripts/peers.sh [max_n=1000000] [normals_points=100000]
set -euo pipefail
cd "$(dirname "$0")/.."
missing=()
for p in libcgal-dev libpcl-dev; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
LSPROJ_BUILD_DIR=build-peers LSPROJ_CMAKE_ARGS="-DLSPROJ_WITH_PCL=ON -DLSPROJ_BUILD_TESTS=OFF" scripts/setup.sh
build-peers/perf/peers "${1:-1000000}" build-peers/peers.json
build-peers/perf/normals "${2:-100000}" build-peers/normals.json
