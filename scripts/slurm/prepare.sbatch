#!/usr/bin/env bash
# The first job of a sweep (docs/SWEEPS.md, "Slurm"): simulates each dataset once and trains the
# segmenters once; the shard array waits for it (--dependency=afterok). Submitted by submit.sh
# with UGVREG and PLAN in the environment.
#SBATCH --job-name=ugvreg-prepare
#SBATCH --cpus-per-task=1
set -euo pipefail
exec "$UGVREG" --threads "${SLURM_CPUS_PER_TASK:-1}" sweep prepare --plan "$PLAN"
