# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
# SLAM restarts at the identity at t = 60 s (frame 60): `lost` within 5 frames, tracking within
# 2 m again within 20, never `tracking` more than 10 m off.
RANGE-GRID: {max_tracking_m: 10.0, lost_within_frames: 5, recovered_within_frames: 20}
RANGE-SEMANTIC-GRID: {max_tracking_m: 10.0, lost_within_frames: 5, recovered_within_frames: 20, mean_tracking_m: 1.0,
                      calibration_min: 0.85, calibration_max: 0.99, first_fix_frame: 3, below: RANGE-SEMANTIC}
