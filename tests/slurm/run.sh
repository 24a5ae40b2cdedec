#!/usr/bin/env bash
# A planned thinning job on a real (one-node) Slurm cluster: a ~10^5-point scan planned into 8
# parts, the parts submitted as a job array, one part killed mid-run and resubmitted, the merge
# submitted with --dependency=afterok; its output must have the bytes of one `lsproj thin`.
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

"$lsproj" demo --surface wave --points 100000 --noise 0.004 --out demo --quiet
"$lsproj" thin demo/scan.ply -o single.ply --min-support 256 --quiet
"$lsproj" plan demo/scan.ply --parts 8 -o plan --min-support 256 --quiet

# The parts: each task runs one part on one thread (so that several run at once).
cat > part.sbatch <<SB
#!/bin/bash
#SBATCH --cpus-per-task=1
#SBATCH --output=$work/part-%a.out
exec "$lsproj" thin --plan "$work/plan" --part "\$SLURM_ARRAY_TASK_ID" --threads 1 --quiet
SB
cat > merge.sbatch <<SB
#!/bin/bash
#SBATCH --output=$work/merge.out
exec "$lsproj" merge "$work/plan" -o "$work/merged.ply" --quiet --report "$work/merge.json"
SB

jid=$(sbatch --parsable --array=0-7 part.sbatch)
# Kill part 3 while its lsproj runs.
killed=no
for _ in $(seq 600); do
  if pgrep -f "thin --plan $work/plan --part 3 " >/dev/null; then
    scancel --signal=KILL "${jid}_3" && killed=yes
    break
  fi
  sleep 0.02
done
while squeue -h -j "$jid" 2>/dev/null | grep -q .; do sleep 0.5; done
echo "part 3 killed mid-run: $killed"
if [ "$killed" = yes ] && [ ! -f plan/part-0003.json ]; then
  if "$lsproj" merge plan -o early.ply --quiet 2>merge-early.err; then
    echo "FAIL: merge went ahead without part 3" >&2
    exit 1
  fi
  grep -q "part 3 missing" merge-early.err || { echo "FAIL: merge did not name part 3:" >&2; cat merge-early.err >&2; exit 1; }
  [ ! -e early.ply ] || { echo "FAIL: a failed merge left early.ply" >&2; exit 1; }
fi

# Resubmit the killed part, then the merge after it.
jid2=$(sbatch --parsable --array=3 part.sbatch)
jid3=$(sbatch --parsable --dependency=afterok:"$jid2" --wait merge.sbatch)
cmp single.ply merged.ply
echo "slurm: merged output of 8 parts (part 3 resubmitted) equals one process's, byte for byte"
