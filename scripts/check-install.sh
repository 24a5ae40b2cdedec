#!/usr/bin/env bash
# Installs the build into a scratch prefix, builds a small consumer project that finds it with
# find_package(lsproj) and thins a PLY through <lsproj/lsproj.hpp>, in memory (lsproj::thin) and as
# a file job out of core (lsproj::thin_file within 64 MiB), and through the installed Python package,
# and compares every output with the CLI's; the consumer also fits a B-spline surface to a patch.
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
#include <vector>
// The version macros are numbers and the string is theirs.
static_assert(LSPROJ_VERSION_MAJOR >= 0 && LSPROJ_VERSION_MINOR >= 0 && LSPROJ_VERSION_PATCH >= 0);
int main(int argc, char** argv) try {
  const std::string parts = std::to_string(LSPROJ_VERSION_MAJOR) + "." + std::to_string(LSPROJ_VERSION_MINOR) +
                            "." + std::to_string(LSPROJ_VERSION_PATCH);
  if (parts != LSPROJ_VERSION_STRING) return 3;
  if (argc != 4) return 2;
  lsproj::PointFile scan = lsproj::read(argv[1]);
  const lsproj::Report r = lsproj::thin(scan.cloud);  // the library's defaults, on the fast path
  lsproj::write(argv[2], scan);
  lsproj::JobOptions job;
  job.memory_budget = 64u << 20;  // 64 MiB: the file job runs out of core
  const lsproj::JobReport j = lsproj::thin_file(argv[1], argv[3], {}, job);
  // A paraboloid patch inside a square outline fitted with one B-spline surface.
  lsproj::Cloud patch;
  for (int i = 0; i < 200; ++i)
    for (int k = 0; k < 200; ++k) {
      const double x = -1.1 + 2.2 * i / 199, y = -1.1 + 2.2 * k / 199;
      patch.push_point(x, y, 0.2 * (x * x + y * y));
    }
  std::vector<lsproj::Vec3> outline;
  const double cx[5] = {-1, 1, 1, -1, -1}, cy[5] = {-1, -1, 1, 1, -1};
  for (int side = 0; side < 4; ++side)
    for (int t = 0; t < 20; ++t) {
      const double x = cx[side] + (cx[side + 1] - cx[side]) * t / 20, y = cy[side] + (cy[side + 1] - cy[side]) * t / 20;
      outline.emplace_back(x, y, 0.2 * (x * x + y * y));
    }
  const lsproj::SurfaceResult fit = lsproj::fit_surface(patch, outline);
  std::printf("lsproj %s: h = %g, min-support %zu, out of core %d; surface %zu x %zu, rms %g\n", lsproj::kVersion,
              r.params.h, r.params.min_support, j.out_of_core, fit.surface.count_u, fit.surface.count_v,
              fit.report.rms);
  if (fit.report.fold_overs != 0 || !(fit.report.rms < 1e-3) || !fit.surface.check().empty()) return 5;
  return j.out_of_core ? 0 : 4;
} catch (const lsproj::Error& e) {
  std::fprintf(stderr, "consumer: %s\n", e.what());
  return 1;
}
CPP
cmake -S "$work/consumer" -B "$work/consumer/build" -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer/build" >/dev/null
# The consumer must give the CLI's bytes: the same defaults, the same path, in memory and out of core.
"$build_dir/lsproj" demo --points 300000 -o "$work/demo" --quiet >/dev/null
"$work/consumer/build/consumer" "$work/demo/scan.ply" "$work/consumer.ply" "$work/consumer-ooc.ply" >/dev/null
"$work/prefix/bin/lsproj" thin "$work/demo/scan.ply" -o "$work/cli.ply" --quiet
cmp "$work/consumer.ply" "$work/cli.ply"
cmp "$work/consumer-ooc.ply" "$work/cli.ply"
# The Python package from the same prefix, with Debian's python3: the CLI's bytes too.
site=$(find "$work/prefix" -path '*dist-packages/lsproj/__init__.py' -printf '%h\n' | head -1)
[ -n "$site" ] || { echo "install-check: FAIL: the lsproj Python package is not installed" >&2; exit 1; }
PYTHONPATH=$(dirname "$site") /usr/bin/python3 -c '
import sys, lsproj
xyz, attrs = lsproj.read(sys.argv[1])
lsproj.write(sys.argv[2], lsproj.thin(xyz), attrs)
' "$work/demo/scan.ply" "$work/python.ply"
cmp "$work/python.ply" "$work/cli.ply"
# Only the public headers are installed.
# (each test on its own line: set -e ignores the left side of && and a negated pipeline)
fail() { echo "install-check: FAIL: $*" >&2; exit 1; }
[ -f "$work/prefix/include/lsproj/lsproj.hpp" ] || fail "lsproj/lsproj.hpp is not installed"
[ -f "$work/prefix/include/lsproj/version.hpp" ] || fail "lsproj/version.hpp is not installed"
internal=$(find "$work/prefix/include" -path '*engine*' -o -path '*kernels*')
[ -z "$internal" ] || fail "internal headers installed: $internal"
[ -x "$work/prefix/bin/lsproj" ] || fail "bin/lsproj is not installed"
echo "install-check: 1 passed, 0 failed"
