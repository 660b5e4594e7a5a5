#!/usr/bin/env bash
# Submits a planned sweep to Slurm (docs/SWEEPS.md, "Slurm"): the prerequisites as one job, the
# shards as a job array that starts when it has succeeded, the aggregation after the array.
# Usage: scripts/slurm/submit.sh PLAN [sbatch options, e.g. --partition=cpu --time=1:00:00]
# Environment: UGVREG (default build/tools/ugvreg), AGGREGATE_ARGS (see aggregate.sbatch).
# Prints the three job ids: prepare, shards, aggregate. PLAN must be on a file system every node sees.
set -euo pipefail
plan=$(cd "${1:?usage: submit.sh PLAN [sbatch options]}" && pwd)
shift
here=$(cd "$(dirname "$0")" && pwd)
ugvreg=$(realpath "${UGVREG:-$here/../../build/tools/ugvreg}")
shards=$("$ugvreg" sweep list --plan "$plan" | wc -l)
[ "$shards" -gt 0 ] || { echo "submit.sh: $plan has no shards" >&2; exit 1; }
env=ALL,UGVREG=$ugvreg,PLAN=$plan,AGGREGATE_ARGS=${AGGREGATE_ARGS:-}
prepare=$(sbatch --parsable "$@" --export="$env" --output="$plan/slurm-prepare-%j.out" "$here/prepare.sbatch")
array=$(sbatch --parsable "$@" --export="$env" --dependency="afterok:$prepare" --array="0-$((shards - 1))" \
  --output="$plan/slurm-shard-%A_%a.out" "$here/shard.sbatch")
aggregate=$(sbatch --parsable "$@" --export="$env" --dependency="afterok:$array" --output="$plan/slurm-aggregate-%j.out" \
  "$here/aggregate.sbatch")
echo "$prepare $array $aggregate"
