#!/usr/bin/env bash
# Installs the build into a scratch prefix, builds a 15-line consumer project that finds it with
# find_package(lsproj) and thins a PLY through <lsproj/lsproj.hpp>, and compares its output with the
# CLI's.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${1:-build}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
mkdir -p "$work/consumer"
cat > "$work/consumer/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.25)
project(consumer CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(lsproj REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE lsproj::lsproj)
CMAKE
cat > "$work/consumer/main.cpp" <<'CPP'
#include <lsproj/lsproj.hpp>
#include <cstdio>
#include <string>
// The version macros are numbers and the string is theirs.
static_assert(LSPROJ_VERSION_MAJOR >= 0 && LSPROJ_VERSION_MINOR >= 0 && LSPROJ_VERSION_PATCH >= 0);
int main(int argc, char** argv) {
  const std::string parts = std::to_string(LSPROJ_VERSION_MAJOR) + "." + std::to_string(LSPROJ_VERSION_MINOR) +
                            "." + std::to_string(LSPROJ_VERSION_PATCH);
  if (parts != LSPROJ_VERSION_STRING) return 3;
  if (argc != 3) return 2;
  lsproj::PointFile scan = lsproj::read(argv[1]);
  const lsproj::Report r = lsproj::thin(scan.cloud);  // the library's defaults, on the fast path
  lsproj::write(argv[2], scan);
  std::printf("lsproj %s: h = %g, min-support %zu\n", lsproj::kVersion, r.params.h, r.params.min_support);
  return 0;
}
CPP
cmake -S "$work/consumer" -B "$work/consumer/build" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer/build" >/dev/null
# The consumer must give the CLI's bytes: the same defaults, the same path.
"$build_dir/lsproj" demo --points 5000 -o "$work/demo" --quiet >/dev/null
"$work/consumer/build/consumer" "$work/demo/scan.ply" "$work/consumer.ply" >/dev/null
"$work/prefix/bin/lsproj" thin "$work/demo/scan.ply" -o "$work/cli.ply" --quiet
cmp "$work/consumer.ply" "$work/cli.ply"
# Only the public headers are installed.
# (each test on its own line: set -e ignores the left side of && and a negated pipeline)
fail() { echo "install-check: FAIL: $*" >&2; exit 1; }
[ -f "$work/prefix/include/lsproj/lsproj.hpp" ] || fail "lsproj/lsproj.hpp is not installed"
[ -f "$work/prefix/include/lsproj/version.hpp" ] || fail "lsproj/version.hpp is not installed"
internal=$(find "$work/prefix/include" -path '*engine*' -o -path '*kernels*')
[ -z "$internal" ] || fail "internal headers installed: $internal"
[ -x "$work/prefix/bin/lsproj" ] || fail "bin/lsproj is not installed"
echo "install-check: 1 passed, 0 failed"
