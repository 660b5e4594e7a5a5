# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
RANGE: {mean_truth_m: 10.0}
RANGE-FULL: {mean_truth_m: 3.0}
RANGE-SEMANTIC: {mean_truth_m: 4.5}
RANGE-SEMANTIC-FULL: {mean_truth_m: 0.9}
# The grid tracker (the default): no frame reported `tracking` more than 10 m off, an honest 95 %
# ellipse (the truth inside it on 85-99 % of tracking frames), a fix within the first 4 frames
# (RANGE-SEMANTIC), and better online than the paper's tracker.
RANGE-GRID: {mean_truth_m: 1.5, max_tracking_m: 10.0, calibration_min: 0.85, calibration_max: 0.99, below: RANGE}
RANGE-SEMANTIC-GRID: {mean_truth_m: 1.0, max_tracking_m: 10.0, calibration_min: 0.85, calibration_max: 0.99,
                      first_fix_frame: 3, below: RANGE-GRID}
