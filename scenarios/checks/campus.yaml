# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values (20 runs) in
# docs/RESULTS.md, "The campus scenario": RANGE 13.86, RANGE-FULL 0.51, RANGE-SEMANTIC 3.84,
# RANGE-SEMANTIC-FULL 0.46 m; the grid tracker RANGE 16.18, RANGE-SEMANTIC 0.48 m (over tracking
# frames 0.48 m, p95 0.92 m, max 1.31 m, first fix at frame 2, calibration 1.000). RANGE's online
# error is a wrong first fix (frame 27-29, 78 m off until it recovers): its bounds leave that
# room, the semantic variants' do not. Not bounded: the grid tracker's calibration_max (1.000
# here, over-cautious as RANGE on paper-site) and RANGE-GRID's tracking figures.
RANGE: {mean_truth_m: 18.0}
RANGE-FULL: {mean_truth_m: 0.8}
RANGE-SEMANTIC: {mean_truth_m: 5.0, below: RANGE}
RANGE-SEMANTIC-FULL: {mean_truth_m: 0.8}
RANGE-GRID: {mean_truth_m: 20.0}
RANGE-SEMANTIC-GRID: {mean_truth_m: 0.9, mean_tracking_m: 0.8, p95_tracking_m: 1.6, max_tracking_m: 3.0,
                      mean_heading_tracking_deg: 2.5, first_fix_frame: 4, calibration_min: 0.85, below: RANGE-GRID}
