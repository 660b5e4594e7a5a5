# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
# Issue 6's targets (RANGE online <= 5 m, RANGE-SEMANTIC-FULL <= 3 m; here with less slack) and
# the paper's finding RANGE-SEMANTIC below RANGE online. FULL: 0.683 vs 0.696 m, too close to
# assert an order.
RANGE: {mean_truth_m: 5.0}
RANGE-FULL: {mean_truth_m: 1.2}
RANGE-SEMANTIC: {mean_truth_m: 4.5, below: RANGE}
RANGE-SEMANTIC-FULL: {mean_truth_m: 1.2}
# The grid tracker (issue 14's targets; docs/RESULTS.md): online RANGE-SEMANTIC over all frames
# 1.86 m (target 1.5 m, not met: the first three frames' observations point 67-161 m away, and no
# causal estimate can be right there), over tracking frames 0.50 m, p95 1.25 m, heading 1.2 deg,
# first fix at frame 4, calibration 0.981; RANGE-SEMANTIC below RANGE.
RANGE-GRID: {mean_truth_m: 3.5, max_tracking_m: 10.0, calibration_min: 0.85, below: RANGE}
RANGE-SEMANTIC-GRID: {mean_truth_m: 2.2, mean_tracking_m: 0.7, p95_tracking_m: 3.0, mean_heading_tracking_deg: 1.5,
                      max_tracking_m: 10.0, first_fix_frame: 4, calibration_min: 0.85, calibration_max: 0.99,
                      below: RANGE-GRID}
