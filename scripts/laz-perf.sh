#!/usr/bin/env bash
# Installs laz-perf 0.0.7 from the npm registry (a test-only tool: Debian has no LAZ package) under
# build/laz-perf/, where tests/io/test_laz.cpp finds it, with the machine's node and npm (Debian's
# nodejs and npm where they are missing). Outside CI it never fails: without it those checks are
# skipped. Under CI (CI=true) laz-perf is required: a failed install fails here, naming what is missing.
set -uo pipefail
cd "$(dirname "$0")/.."
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  scripts/install-packages.sh nodejs npm >/dev/null 2>&1 || echo "laz-perf: no node/npm; its checks will be skipped" >&2
fi
dir=${LSPROJ_BUILD_DIR:-build}/laz-perf
if command -v npm >/dev/null && [ ! -f "$dir/node_modules/laz-perf/package.json" ]; then
  mkdir -p "$dir"
  npm install --prefix "$dir" --no-audit --no-fund laz-perf@0.0.7 >/dev/null 2>&1 ||
    echo "laz-perf: npm install failed; its checks will be skipped" >&2
fi
if [ ! -f "$dir/node_modules/laz-perf/package.json" ] && [ "${CI:-}" = true ]; then
  echo "laz-perf: required under CI=true and not installed in $dir (npm install laz-perf@0.0.7 failed)" >&2
  exit 1
fi
exit 0
