#!/usr/bin/env bash
# Refreshes the gate baselines of the regression suite (docs/SWEEPS.md, "Gates"): runs
# scenarios/sweeps/regression.yaml (every suite scenario at seeds 1..3, as its ctest entry runs
# it) from scratch through GNU parallel and writes scenarios/baselines/<name>.json from each
# result, with the commit that made them. Commit the new baselines together with the change that
# moved them.
# Usage: scripts/sweep-refresh-baselines.sh [BUILD_DIR]   (default build; about 10 min on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
ugvreg=$build/tools/ugvreg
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
