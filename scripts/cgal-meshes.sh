#!/usr/bin/env bash
# Fetches the real shapes of the thinning benchmark: Debian 12's libcgal-demo package, whose
# data.tar.gz holds data/meshes/*.off. Extracts the benchmark's shapes into DIR (default
# build-peers/meshes). armadillo, bunny00, elephant, femur, man and diplodocus are never extracted:
# they are kept for independent checks.
# Usage: scripts/cgal-meshes.sh [DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:-build-peers/meshes}
shapes=(camel cow dino homer lion-head nefertiti knot1 fandisk bull pig triceratops)
mkdir -p "$dir"
if [ -f "$dir/fandisk.off" ]; then exit 0; fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && apt-get download libcgal-demo >/dev/null 2>&1)
dpkg-deb -x "$work"/libcgal-demo_*.deb "$work/x"
members=()
for s in "${shapes[@]}"; do members+=("data/meshes/$s.off"); done
tar -xzf "$work/x/usr/share/doc/libcgal-dev/data.tar.gz" -C "$work" "${members[@]}"
mv "$work"/data/meshes/*.off "$dir/"
echo "meshes in $dir: ${shapes[*]}"
