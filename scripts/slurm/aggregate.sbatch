#!/usr/bin/env bash
# The last job of a sweep (docs/SWEEPS.md, "Slurm"): merges the shards into PLAN/aggregate/.
# AGGREGATE_ARGS (optional) is passed on, e.g. "--compare OLD/aggregate/metrics.json
# --baselines scenarios/baselines".
#SBATCH --job-name=ugvreg-aggregate
#SBATCH --cpus-per-task=1
set -euo pipefail
# shellcheck disable=SC2086
exec "$UGVREG" --threads "${SLURM_CPUS_PER_TASK:-1}" sweep aggregate --plan "$PLAN" ${AGGREGATE_ARGS:-}
