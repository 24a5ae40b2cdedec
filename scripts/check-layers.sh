#!/usr/bin/env bash
# The layers' include rule (docs/architecture.md): each folder includes only its own files and the
# folders below it, and the public headers of its floor or below. Fails naming each include that
# runs up or across.
#   kernels/          kernels/
#   core/             core/, the ground floor's public headers (cloud, params, errors, bspline,
#                     projection, version)
#   engine/           engine/, kernels/, core/, the ground floor's headers     } side by side:
#   io/               io/, core/, the ground floor's headers, <lsproj/io.hpp>  } neither the other
#   ops/              ops/, engine/, io/, kernels/, core/, every public header
#   cli/              cli/, ops/, every public header
#   include/lsproj/   the ground floor's headers; io.hpp and operations.hpp those; jobs.hpp those
#                     and operations.hpp; lsproj.hpp all
# The commands whose file work is not yet a library job (curve, contour, register) still call io/
# directly; they are listed in scripts/layer-exceptions.txt, which may only shrink: a new such
# include fails.
set -euo pipefail
cd "$(dirname "$0")/.."
ground='lsproj/(cloud|params|errors|bspline|projection|version)\.hpp'
declare -A allowed=(
  [kernels]='^kernels/'
  [core]="^(core/|$ground)"
  [engine]="^(engine/|kernels/|core/|$ground)"
  [io]="^(io/|core/|$ground|lsproj/io\.hpp)"
  [ops]='^(ops/|engine/|io/|kernels/|core/|lsproj/)'
  [cli]='^(cli/|ops/|lsproj/)'
)
bad=0
checked=0
while IFS= read -r line; do
  file=${line%%:*}
  target=$(sed -E 's/^[^:]*:[0-9]+:#include ["<]([^">]*)[">].*/\1/' <<<"$line")
  # Standard and third-party headers (no folder of ours, no lsproj/) are not layers.
  [[ $target =~ ^(kernels|core|engine|io|ops|cli|lsproj)/ ]] || continue
  checked=$((checked + 1))
  folder=${file%%/*}
  if [ "$folder" = include ]; then
    [ "$(basename "$file")" = lsproj.hpp ] && continue  # the umbrella includes every public header
    rule="^$ground"
    [ "$(basename "$file")" = jobs.hpp ] && rule="^($ground|lsproj/operations\.hpp)"
  else
    rule=${allowed[$folder]}
  fi
  [[ $target =~ $rule ]] && continue
  grep -qxF "$file $target" scripts/layer-exceptions.txt && continue
  echo "layers: $file includes $target, which runs up or across" >&2
  bad=1
done < <(grep -rnE '^#include ["<](kernels|core|engine|io|ops|cli|lsproj)/' kernels core engine io ops cli include)
# An exception that no longer happens is removed from the list.
while IFS=' ' read -r file target; do
  [[ -z $file || $file == \#* ]] && continue
  grep -qE "^#include [\"<]$target[\">]" "$file" ||
    { echo "layers: $file no longer includes $target: remove it from scripts/layer-exceptions.txt" >&2; bad=1; }
done < scripts/layer-exceptions.txt
[ "$bad" -eq 0 ] || exit 1
echo "layers: $checked includes checked, $(grep -cv '^#' scripts/layer-exceptions.txt) known exceptions in cli/"
