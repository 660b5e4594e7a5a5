# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
RANGE: {mean_truth_m: 7.5}
RANGE-FULL: {mean_truth_m: 2.5}
RANGE-SEMANTIC: {mean_truth_m: 6.5}
RANGE-SEMANTIC-FULL: {mean_truth_m: 2.5}
