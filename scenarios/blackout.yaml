# Sensor outages (docs/SCENARIOS.md "Faults"): default.yaml's small site, a 273 m route east,
# north and west; a 4 s LiDAR blackout at 60 s (frames listed without a scan), a 5 s camera
# blackout at 80 s (frames without an image), and from 120 s for 10 s a truck alongside on the
# right that blocks 60 degrees of the LiDAR's view (its side 2.5 m away, 3.5 m high). 60 s before
# the first fault, 52 s after the last.
format: ugvreg-scenario-1
name: blackout
seed: 1
scene:
  generate: {seed: 7, size_m: 140, num_vehicles: 20, num_containers: 3}
route:
  waypoints_m: [[6, 30.5], [107.5, 30.5], [107.5, 103.5], [6, 103.5]]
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
  - {type: lidar_blackout, t_s: 60, duration_s: 4}     # frames 60-63: on the south street, heading east
  - {type: camera_blackout, t_s: 80, duration_s: 5}    # frames 80-84: on the east street, heading north
  - {type: lidar_occlusion, t_s: 120, duration_s: 10,  # frames 120-129: on the north street, heading west
     centre_deg: -90, width_deg: 60, distance_m: 2.5, height_m: 3.5}
