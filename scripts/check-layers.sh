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
#   python/           python/, ops/, every public header (the Python module, a front end like cli/)
#   include/lsproj/   the ground floor's headers; io.hpp and operations.hpp those; jobs.hpp those
#                     and operations.hpp; lsproj.hpp all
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
  [python]='^(python/|ops/|lsproj/)'
)
bad=0
checked=0
while IFS= read -r line; do
  file=${line%%:*}
  target=$(sed -E 's/^[^:]*:[0-9]+:#include ["<]([^">]*)[">].*/\1/' <<<"$line")
  # Standard and third-party headers (no folder of ours, no lsproj/) are not layers.
  [[ $target =~ ^(kernels|core|engine|io|ops|cli|python|lsproj)/ ]] || continue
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
  echo "layers: $file includes $target, which runs up or across" >&2
  bad=1
done < <(grep -rnE '^#include ["<](kernels|core|engine|io|ops|cli|python|lsproj)/' kernels core engine io ops cli python include)
[ "$bad" -eq 0 ] || exit 1
echo "layers: $checked includes checked, none runs up or across"
