#!/usr/bin/env bash
# A planned sweep on this machine through GNU parallel (docs/SWEEPS.md, "GNU parallel"):
# prerequisites once, then JOBS shards at a time with one thread each, then the aggregation.
# Usage: scripts/sweep-parallel.sh PLAN [JOBS] [sweep aggregate options]   (JOBS default: nproc)
# Environment: UGVREG (default build/tools/ugvreg). Rerunning it after an interruption runs only
# the shards that are not done.
set -euo pipefail
plan=${1:?usage: sweep-parallel.sh PLAN [JOBS] [aggregate options]}
jobs=${2:-$(nproc)}
shift $(($# >= 2 ? 2 : 1))
ugvreg=${UGVREG:-$(dirname "$0")/../build/tools/ugvreg}
command -v parallel >/dev/null || { echo "sweep-parallel.sh: GNU parallel not found (apt-get install parallel)" >&2; exit 1; }
"$ugvreg" sweep prepare --plan "$plan"
# --halt now,fail=1: the first failing shard stops the sweep (the others are rerun next time).
"$ugvreg" sweep list --plan "$plan" --pending |
  parallel -j "$jobs" --halt now,fail=1 --line-buffer "$ugvreg" --threads 1 sweep run --plan "$plan" --shard {}
"$ugvreg" sweep aggregate --plan "$plan" "$@"
