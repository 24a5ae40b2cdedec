#!/usr/bin/env bash
# Formats the tree's C++ sources with .clang-format (clang-format 14, Debian 12), or with --check
# lists the files that differ from it and fails.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-packages.sh clang-format >/dev/null
# Configured files (*.in) are not C++ until CMake fills them in: clang-format would split @VAR@.
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' | grep -v '^tests/fuzz/corpus/\|^tests/fuzz/regressions/')
if [ "${1:-}" = "--check" ]; then
  bad=0
  for f in "${files[@]}"; do
    if ! clang-format --style=file "$f" | cmp -s - "$f"; then
      echo "not formatted: $f"
      bad=1
    fi
  done
  if [ "$bad" -ne 0 ]; then
    echo "format check: run scripts/format.sh" >&2
    exit 1
  fi
  echo "format check: ${#files[@]} files formatted"
else
  clang-format --style=file -i "${files[@]}"
fi
