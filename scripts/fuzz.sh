#!/usr/bin/env bash
# Coverage-guided fuzzing of every reader: builds tests/fuzz/ with clang's libFuzzer, ASan and
# UBSan in build-fuzz/, then runs each harness for SECONDS (default 60) on a copy of its seed
# corpus (tests/fuzz/corpus/<target>, plus ../shared/data/pdal-las for LAS and ../shared/data/e57 for
# E57 where present).
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (targets: ply xyz csv las laz e57 pgm png json txt)
# With LSPROJ_FUZZ_RUNS=N each target runs N executions instead (a campaign: SECONDS is then a cap),
# on the committed seeds alone with inputs up to 4 KiB (the shared 18-66 KB LAS/LAZ files cost a
# campaign most of its rate; the short runs keep them).
# A finding (crash, sanitizer report, non-InputError exception, allocation over 64 MB, input
# taking over 2 s) fails the run; its input is kept in build-fuzz/artifacts/<target>/ and belongs,
# once fixed, in tests/fuzz/regressions/<target>/, which the normal suite replays.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(ply xyz csv las laz e57 pgm png json txt)

packages=(clang-14 libclang-rt-14-dev)
scripts/install-packages.sh "${packages[@]}"
scripts/setup.sh >/dev/null  # the library's own dependencies

cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++-14 -DLSPROJ_FUZZ=ON >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target "${targets[@]/#/fuzz_}" >/dev/null

declare -A dict=([ply]=ply [las]=las [laz]=las [xyz]=text [csv]=text [pgm]=text [json]=text [txt]=text)
tmp=$(mktemp -d -p /dev/shm 2>/dev/null || mktemp -d)
trap 'rm -rf "$tmp"' EXIT
max_len=65536
[ -n "${LSPROJ_FUZZ_RUNS:-}" ] && max_len=4096
status=0
printf '%-6s %10s %8s %8s %s\n' target execs cov ft result
for t in "${targets[@]}"; do
  work=build-fuzz/corpus/$t
  mkdir -p "$work" "build-fuzz/artifacts/$t"
  find tests/fuzz/corpus/"$t" -type f ! -name README.md -exec cp -n {} "$work"/ \;
  seeds=("$work")
  if [ "$t" = las ] && [ -z "${LSPROJ_FUZZ_RUNS:-}" ] && [ -d ../shared/data/pdal-las ]; then seeds+=(../shared/data/pdal-las ../shared/data/pdal-las/permutations); fi
  # The E57 seeds are the reference files other software wrote (../shared/data/e57, licences there).
  if [ "$t" = e57 ] && [ -d ../shared/data/e57 ]; then seeds+=(../shared/data/e57); fi
  args=(-max_total_time="$seconds" ${LSPROJ_FUZZ_RUNS:+-runs=$LSPROJ_FUZZ_RUNS} -timeout=2 -malloc_limit_mb=64 -rss_limit_mb=1024 -max_len="$max_len"
        -artifact_prefix="build-fuzz/artifacts/$t/" -print_final_stats=1)
  [ -n "${dict[$t]:-}" ] && args+=(-dict="tests/fuzz/${dict[$t]}.dict")
  log=build-fuzz/fuzz_$t.log
  result=ok
  # Seeds beyond max_len (PDAL's larger files) are merged in whole by libFuzzer's reading of them.
  LSPROJ_FUZZ_TMP=$tmp ASAN_OPTIONS=detect_leaks=1 build-fuzz/tests/fuzz/fuzz_"$t" "${args[@]}" "${seeds[@]}" >"$log" 2>&1 || { result="FINDING (see $log)"; status=1; }
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo 0)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo 0)
  printf '%-6s %10s %8s %8s %s\n' "$t" "$execs" "$cov" "$ft" "$result"
done
exit $status
