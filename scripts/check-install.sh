#!/usr/bin/env bash
# Installs the build into a scratch prefix and builds and runs a tiny consumer project that finds
# it with find_package(lsproj) and projects one point.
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
#include <engine/lsp.hpp>
#include <cstdio>
int main() {
  lsproj::Cloud c;
  for (int i = -5; i <= 5; ++i)
    for (int j = -5; j <= 5; ++j) c.push_point(i, j, 0.0);
  lsproj::DirectScratch s;
  lsproj::ResolvedParams p;
  const auto r = lsproj::project_lsp_direct(c.view(), lsproj::Vec3(0, 0, 2), p, s);
  std::printf("%g %g %g\n", r.point.x(), r.point.y(), r.point.z());
  return (r.point.norm() < 1e-9) ? 0 : 1;
}
CPP
cmake -S "$work/consumer" -B "$work/consumer/build" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer/build" >/dev/null
"$work/consumer/build/consumer" >/dev/null
test -x "$work/prefix/bin/lsproj"
echo "install-check: 1 passed, 0 failed"
