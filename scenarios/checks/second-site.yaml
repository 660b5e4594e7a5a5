# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
RANGE: {mean_truth_m: 10.0}
RANGE-FULL: {mean_truth_m: 3.0}
RANGE-SEMANTIC: {mean_truth_m: 4.5}
RANGE-SEMANTIC-FULL: {mean_truth_m: 0.9}
