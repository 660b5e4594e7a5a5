# SLAM restart (docs/SCENARIOS.md "Faults"): default.yaml's small site, a 248 m route over four
# streets; at t = 60 s the SLAM restarts at the identity: sensor/slam.txt's poses from then on
# are relative to the base pose at 60 s, with the same drift model. 60 s before, 105 s after.
format: ugvreg-scenario-1
name: slam-reset
seed: 1
scene:
  generate: {seed: 7, size_m: 140, num_vehicles: 20, num_containers: 3}
route:
  waypoints_m: [[6, 30.5], [35, 30.5], [35, 103.5], [107.5, 103.5], [107.5, 25]]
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
  - {type: slam_reset, t_s: 60}    # on the west street, heading north
