#!/usr/bin/env bash
# The main job on a generated default: a noisy scan of a sphere is written, thinned by
# `lsproj thin`, and the mean distance to the true surface is printed before and after, with the
# throughput. Extra arguments go to `lsproj demo` (e.g. --points 50000 --threads 1).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null
"${LSPROJ_BUILD_DIR:-build}/lsproj" demo "$@"
