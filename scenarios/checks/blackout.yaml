# Bounds for `ugvreg run --runs 3 --check` (docs/SCENARIOS.md); measured values in docs/RESULTS.md.
# No scans 60-64 s, no images 80-85 s, a truck alongside 120-130 s: the tracker dead-reckons,
# goes on range only, and is tracking within 2 m again within 20 frames of each fault's end;
# never `tracking` more than 10 m off.
RANGE-GRID: {max_tracking_m: 10.0, recovered_within_frames: 20}
RANGE-SEMANTIC-GRID: {max_tracking_m: 10.0, recovered_within_frames: 20, mean_tracking_m: 1.0,
                      calibration_min: 0.85, calibration_max: 0.99, first_fix_frame: 3, below: RANGE-SEMANTIC}
