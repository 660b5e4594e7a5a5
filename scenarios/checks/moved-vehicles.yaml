# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
RANGE: {mean_truth_m: 8.0}
RANGE-FULL: {mean_truth_m: 1.2}
RANGE-SEMANTIC: {mean_truth_m: 5.0}
RANGE-SEMANTIC-FULL: {mean_truth_m: 0.9}
