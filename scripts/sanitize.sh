#!/usr/bin/env bash
# The reader, engine and kernel suites (fuzzing included) built with AddressSanitizer and UBSan, in
# build-asan/. Any memory error or undefined behaviour fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh >/dev/null  # dependencies (and the normal build)
# -O1 with line tables (-g1), as the sanitizers' documentation advises: the reports keep their file
# and line, and the build takes about half as long as at -O2 -g (docs/notes/2026-12-24-perf-log.md).
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLSPROJ_BUILD_PERF=OFF \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DCMAKE_CXX_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined" >/dev/null
cmake --build build-asan -j"$(nproc)" --target test_io test_engine test_ops test_kernels
LSPROJ_BUILD_DIR=build-asan scripts/decoders.sh  # the LAZ and E57 suites compare with them (required under CI)
# OpenCASCADE's one-time globals are not leaks of ours (tests/lsan.supp says which).
(cd build-asan && LSAN_OPTIONS="suppressions=$PWD/../tests/lsan.supp" ctest --output-on-failure -j"$(nproc)" -R "^(io|engine|ops|kernels):")
