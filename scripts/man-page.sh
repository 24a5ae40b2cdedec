#!/usr/bin/env bash
# Generates the lsproj(1) man page from the CLI's own help: `lsproj --help` and `--version` by
# help2man, and a COMMANDS section holding every command's `--help`.
# Usage: scripts/man-page.sh LSPROJ_BINARY OUT.1
set -euo pipefail
bin=$1 out=$2
include=$(mktemp)
trap 'rm -f "$include"' EXIT
{
  echo "[COMMANDS]"
  for cmd in info project thin normals register curve contour demo plan merge translate; do
    echo ".SS $cmd"
    echo ".nf"
    "$bin" "$cmd" --help | sed 's/\\/\\\\/g; s/^\./\\\&./'
    echo ".fi"
  done
} > "$include"
help2man --no-info --name "least-squares projection of points onto raw point clouds" \
  --include "$include" --output "$out" "$bin"
