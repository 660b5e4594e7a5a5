#!/usr/bin/env bash
# One array task = one shard of the plan (docs/SWEEPS.md, "Slurm"): `sbatch --array=0-N` with
# N + 1 the number of shards (`ugvreg sweep list --plan PLAN | wc -l`). A shard that finished
# before is skipped, one that was killed (preempted, timed out, node lost) is run again, so a
# resubmitted array redoes only what is missing. UGVREG and PLAN come from the environment.
#SBATCH --job-name=ugvreg-shard
#SBATCH --cpus-per-task=1
set -euo pipefail
exec "$UGVREG" --threads "${SLURM_CPUS_PER_TASK:-1}" sweep run --plan "$PLAN" --shard "$SLURM_ARRAY_TASK_ID"
