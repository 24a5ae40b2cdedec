#!/usr/bin/env bash
# Installs the independent decoders the tests compare lsproj's files with, from the npm registry
# (test-only tools: Debian has neither): laz-perf 0.0.7 (LASzip's C++ decoder compiled to WASM) and
# web-e57 1.2.0 (an E57 reader compiled to WASM), under build/decoders/, where tests/io/test_laz.cpp
# and tests/io/test_e57.cpp find them, with the machine's node and npm (Debian's nodejs and npm where
# they are missing). Outside CI it never fails: without them those checks are skipped. Under CI
# (CI=true) both are required: a failed install fails here, naming what is missing.
set -uo pipefail
cd "$(dirname "$0")/.."
packages=(laz-perf@0.0.7 web-e57@1.2.0)
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  scripts/install-packages.sh nodejs npm >/dev/null 2>&1 || echo "decoders: no node/npm; their checks will be skipped" >&2
fi
dir=${LSPROJ_BUILD_DIR:-build}/decoders
installed() { [ -f "$dir/node_modules/${1%@*}/package.json" ]; }
for p in "${packages[@]}"; do
  if command -v npm >/dev/null && ! installed "$p"; then
    mkdir -p "$dir"
    npm install --prefix "$dir" --no-audit --no-fund "$p" >/dev/null 2>&1 ||
      echo "decoders: npm install $p failed; its checks will be skipped" >&2
  fi
  if ! installed "$p" && [ "${CI:-}" = true ]; then
    echo "decoders: required under CI=true and not installed in $dir (npm install $p failed)" >&2
    exit 1
  fi
done
exit 0
