#!/bin/bash
# One part of a planned job (thinning, or projection with lsproj plan --queries) per array task:
#   lsproj plan scan.las --parts 16 -o /shared/plan
#   jid=$(sbatch --parsable --array=0-15 examples/slurm/part-array.sbatch /shared/plan)
#   sbatch --dependency=afterok:$jid examples/slurm/merge.sbatch /shared/plan /shared/thinned.las
# A failed or pre-empted task is simply resubmitted (sbatch --array=7 ...): a part's results are
# written atomically and a rerun replaces them.
#SBATCH --job-name=lsproj-part
#SBATCH --cpus-per-task=2
#SBATCH --mem=4G
#SBATCH --time=02:00:00
#SBATCH --output=lsproj-part-%A_%a.out
set -euo pipefail
plan=${1:?usage: sbatch --array=0-(N-1) part-array.sbatch PLAN_DIR}
# The job the plan holds: "thin" or "project" (its manifest's "job").
command=$(sed -n 's/^ *"job": "\([a-z]*\)".*/\1/p' "$plan/manifest.json")
# The part comes from SLURM_ARRAY_TASK_ID, the threads from SLURM_CPUS_PER_TASK.
exec ${LSPROJ:-lsproj} "${command:?no job in $plan/manifest.json}" --plan "$plan" --memory "${LSPROJ_MEMORY:-3G}" \
  --quiet --report "$plan/report-part-${SLURM_ARRAY_TASK_ID}.json"
