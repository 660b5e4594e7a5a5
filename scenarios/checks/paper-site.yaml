# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
# Issue 6's targets (RANGE online <= 5 m, RANGE-SEMANTIC-FULL <= 3 m; here with less slack) and
# the paper's finding RANGE-SEMANTIC below RANGE online. FULL: 0.683 vs 0.696 m, too close to
# assert an order.
RANGE: {mean_truth_m: 5.0}
RANGE-FULL: {mean_truth_m: 1.2}
RANGE-SEMANTIC: {mean_truth_m: 4.5, below: RANGE}
RANGE-SEMANTIC-FULL: {mean_truth_m: 1.2}
