#!/usr/bin/env bash
# The gate bites where the bounds do not (docs/SWEEPS.md, "Gates"): the default scenario with a
# deliberately worse localizer setting (range_threshold_m 4.5 instead of 4.0), on scenario:default's
# dataset, passes every bound of scenarios/checks/default.yaml and fails the gate against
# scenarios/baselines/default.json (exit code 3, the worse figures named). scenario:default itself
# is the unchanged code passing the same gate.
# Usage: test_sweep_gate.sh UGVREG SOURCE_DIR MODELS_DIR DATASET_DIR SCRATCH_DIR
set -uo pipefail
u=$1 src=$2 models=$3 dataset=$4 w=$5
fail() { echo "FAIL: $*" >&2; exit 1; }
[ -f "$dataset/dataset.yaml" ] || fail "$dataset: no dataset (scenario:default makes it)"
rm -rf "$w"
mkdir -p "$w"
ln -s "$dataset" "$w/dataset"  # scenario:default's, not simulated again (hence --overwrite below)
"$u" run --scenario "$src/scenarios/default.yaml" --set localizer.range_threshold_m=4.5 --runs 3 --models "$models" \
  --out "$w" --overwrite --reuse-dataset --check "$src/scenarios/checks/default.yaml" --baseline "$src/scenarios/baselines/default.json" \
  > "$w/run.log" 2>&1
rc=$?
cat "$w/run.log"
[ "$rc" -eq 3 ] || fail "exit code $rc, expected 3 (the gate failing)"
! grep '^check ' "$w/run.log" | grep -q FAILED || fail "a bound of the check file caught it: the test no longer shows the gate's power"
[ "$(grep -c '^check .* ok$' "$w/run.log")" -ge 10 ] || fail "the check file's bounds were not all evaluated"
grep -q '^gate default vs .*: FAILED' "$w/run.log" || fail "the gate did not fail"
grep -q '^gate  RANGE .*mean_truth_m .*WORSE$' "$w/run.log" || fail "the gate did not name RANGE's mean error"
echo PASS
