# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
# The paper's finding, asserted here: RANGE-SEMANTIC below RANGE, online and FULL.
RANGE: {mean_truth_m: 5.0}
RANGE-FULL: {mean_truth_m: 1.2}
RANGE-SEMANTIC: {mean_truth_m: 5.0, below: RANGE}
RANGE-SEMANTIC-FULL: {mean_truth_m: 0.9, below: RANGE-FULL}
