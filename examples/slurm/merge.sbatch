#!/bin/bash
# The merge of a planned job, once every array task has succeeded (--dependency=afterok:JOBID).
#SBATCH --job-name=lsproj-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=lsproj-merge-%j.out
set -euo pipefail
plan=${1:?usage: sbatch merge.sbatch PLAN_DIR OUTPUT}
out=${2:?usage: sbatch merge.sbatch PLAN_DIR OUTPUT}
exec ${LSPROJ:-lsproj} merge "$plan" -o "$out" --memory "${LSPROJ_MEMORY:-3G}" --report "$plan/report-merge.json"
