#!/usr/bin/env bash
# Refreshes the gate baselines of the regression suite (docs/SWEEPS.md, "Gates"); commit the new
# scenarios/baselines/*.json together with the change that moved them.
# Usage: scripts/sweep-refresh-baselines.sh [BUILD_DIR]                  (default build)
#   runs scenarios/sweeps/regression.yaml (every suite scenario at seeds 1..3, as its ctest entry
#   runs it) from scratch through GNU parallel into BUILD_DIR/baseline-sweep (about 15 min on 2
#   cores: 11 datasets are simulated) and writes a baseline from each result;
# scripts/sweep-refresh-baselines.sh --from-results [BUILD_DIR]
#   writes them from the results of the last `ctest -L scenario` instead (a scenario entry writes
#   its results/metrics.json before it checks them, so this works after a failing gate too).
set -euo pipefail
cd "$(dirname "$0")/.."
from_results=0
if [ "${1:-}" = --from-results ]; then from_results=1; shift; fi
build=${1:-build}
ugvreg=$build/tools/ugvreg
if [ "$from_results" = 1 ]; then
  for check in scenarios/checks/*.yaml; do
    name=$(basename "$check" .yaml)
    metrics=$build/scenario/$name/results/metrics.json
    [ -f "$metrics" ] || { echo "sweep-refresh-baselines.sh: $metrics missing: run ctest -L scenario first" >&2; exit 1; }
    "$ugvreg" sweep baseline --metrics "$metrics" --out "scenarios/baselines/$name.json"
  done
  exit 0
fi
plan=$build/baseline-sweep
models=()
# The segmenters of the suite's ctest fixture when they exist (else the sweep trains its own).
[ -f "$build/scenario/models/aerial.yml" ] && models=(--models "$build/scenario/models")
rm -rf "$plan"  # a fresh plan: nothing of an earlier build is reused
"$ugvreg" sweep plan --sweep scenarios/sweeps/regression.yaml --out "$plan" "${models[@]}"
UGVREG=$ugvreg scripts/sweep-parallel.sh "$plan"
for check in scenarios/checks/*.yaml; do
  name=$(basename "$check" .yaml)
  "$ugvreg" sweep baseline --metrics "$plan/aggregate/metrics.json" --result "$name@p0" --out "scenarios/baselines/$name.json"
done
