# Kidnapped robot (docs/SCENARIOS.md "Faults"): default.yaml's small site; the robot drives north
# on the west street (x = 35) and at t = 60 s is carried ~90 m to the east street (x = 107.5),
# put down facing north, and drives on along the north street and back onto the west street's
# north end. SLAM does not notice: sensor/slam.txt goes on smoothly with the robot's own motion.
# 60 s before the kidnap, 106 s after it (167 frames, 250 m driven).
format: ugvreg-scenario-1
name: kidnap
seed: 1
scene:
  generate: {seed: 7, size_m: 140, num_vehicles: 20, num_containers: 3}
route:
  waypoints_m: [[6, 30.5], [35, 30.5], [35, 100]]
  speed_mps: 1.5
  corner_radius_m: 4
frames: {period_s: 1.0}
lidar: {rotation_hz: 10, range_noise_sigma_m: 0.01, dropout_probability: 0.0}
camera: {width_px: 688, height_px: 550, hfov_deg: 90}
slam: {scale_error: 0.01, heading_walk_rad_per_sqrt_m: 0.002, position_noise_m_per_sqrt_m: 0.01}
gps: {sigma_m: 2.5, correlation_time_s: 60}
aerial:
  resolution_m: 0.34
  dem: {photogrammetric: true}
flight: {season: summer, sun_azimuth_deg: 135, sun_elevation_deg: 50}
mission: {season: summer, sun_azimuth_deg: 200, sun_elevation_deg: 40}
faults:
  # picked up at about (35, 93) heading north, put down at (107.5, 40) heading north
  - {type: kidnap, t_s: 60, waypoints_m: [[107.5, 40], [107.5, 103.5], [35, 103.5], [35, 130]]}
