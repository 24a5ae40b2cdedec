#!/usr/bin/env bash
# Installs lsproj's build dependencies from Debian 12 packages (only what is missing) and builds
# it in build/ (Release). Used by scripts/test.sh, scripts/demo.sh, the Dockerfile and CI.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake libeigen3-dev libtbb-dev libxsimd-dev libnanoflann-dev doctest-dev nlohmann-json3-dev libpng-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

build_dir=${LSPROJ_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release ${LSPROJ_CMAKE_ARGS:-}
cmake --build "$build_dir" -j"$(nproc)"
