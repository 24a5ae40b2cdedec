#!/usr/bin/env bash
# Planned jobs on a real (one-node) Slurm cluster through examples/slurm's scripts: a ~10^5-point
# scan planned into 8 parts, the parts submitted as a job array, one part killed mid-run and
# resubmitted, the merge submitted with --dependency=afterok; its output must have the bytes of one
# `lsproj thin`. Then a projection plan of 4 parts against one `lsproj project`.
# Usage: tests/slurm/run.sh [BUILD_DIR]   (run by .ci/run; starts and stops scripts/slurm-local.sh)
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
lsproj=$root/${1:-build}/lsproj
work=$(mktemp -d /tmp/lsproj-slurm-test.XXXXXX)
scripts/slurm-local.sh start
export SLURM_CONF=${LSPROJ_SLURM_DIR:-/tmp/lsproj-slurm}/slurm.conf
cleanup() { "$root/scripts/slurm-local.sh" stop >/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
cd "$work"

"$lsproj" demo --surface wave --points 100000 --noise 0.004 -o demo --quiet
"$lsproj" thin demo/scan.ply -o single.ply --min-support 256 --quiet
"$lsproj" plan demo/scan.ply --parts 8 -o plan --min-support 256 --quiet

# The parts through examples/slurm's scripts, each task on one CPU (so that two run at once).
export LSPROJ=$lsproj
parts="$root/examples/slurm/part-array.sbatch"
merge="$root/examples/slurm/merge.sbatch"
one_cpu=(--cpus-per-task=1 --mem=1G --output="$work/part-%a.out")

jid=$(sbatch --parsable "${one_cpu[@]}" --array=0-7 "$parts" "$work/plan")
# Kill part 3 while its lsproj runs.
killed=no
for _ in $(seq 600); do
  if pgrep -f "thin --plan $work/plan .*report-part-3.json" >/dev/null; then
    scancel --signal=KILL "${jid}_3" && killed=yes
    break
  fi
  sleep 0.02
done
# The array's end, waited for without polling: a trivial job that depends on all of it, with --wait.
sbatch --wait --dependency=afterany:"$jid" --cpus-per-task=1 --mem=100M --output=/dev/null --wrap=true >/dev/null
echo "part 3 killed mid-run: $killed"
# The merge's check of a missing part is what this case is for: a kill that missed fails it.
[ "$killed" = yes ] || { echo "FAIL: part 3 ended before it could be killed" >&2; exit 1; }
[ ! -f plan/part-0003.json ] || { echo "FAIL: the killed part 3 left its result" >&2; exit 1; }
if "$lsproj" merge plan -o early.ply --quiet 2>merge-early.err; then
  echo "FAIL: merge went ahead without part 3" >&2
  exit 1
fi
grep -q "part 3 missing" merge-early.err || { echo "FAIL: merge did not name part 3:" >&2; cat merge-early.err >&2; exit 1; }
[ ! -e early.ply ] || { echo "FAIL: a failed merge left early.ply" >&2; exit 1; }

# Resubmit the killed part, then the merge after it.
jid2=$(sbatch --parsable "${one_cpu[@]}" --array=3 "$parts" "$work/plan")
sbatch --parsable --mem=1G --dependency=afterok:"$jid2" --output="$work/merge.out" --wait "$merge" "$work/plan" "$work/merged.ply" >/dev/null
cmp single.ply merged.ply
echo "slurm: merged output of 8 parts (part 3 resubmitted) equals one process's, byte for byte"

# A projection job through the same scripts: the bytes of one lsproj project.
"$lsproj" demo --surface wave --points 20000 --noise 0.02 --seed 2 -o probes --quiet
"$lsproj" project --cloud demo/scan.ply --queries probes/scan.ply -o projected.ply --min-support 256 --quiet
"$lsproj" plan demo/scan.ply --queries probes/scan.ply --parts 4 -o qplan --min-support 256 --quiet
jid4=$(sbatch --parsable "${one_cpu[@]}" --array=0-3 "$parts" "$work/qplan")
sbatch --parsable --mem=1G --dependency=afterok:"$jid4" --output="$work/merge-q.out" --wait "$merge" "$work/qplan" "$work/qmerged.ply" >/dev/null
cmp projected.ply qmerged.ply
echo "slurm: merged projection of 4 parts equals one process's, byte for byte"
