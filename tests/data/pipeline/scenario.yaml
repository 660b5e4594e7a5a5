# The scenario of the committed localizer fixture (tests/data/pipeline/README.md): a 60 m site,
# a 24 m drive north along one street, one frame every 2 s (9 frames), no camera, and a LiDAR
# that keeps one return in 25 (dropout 0.96) so the nine scans stay small.
format: ugvreg-scenario-1
name: pipeline-fixture
seed: 1
scene:
  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}
route:
  streets: {length_m: 24, seed: 3}
  speed_mps: 1.5
frames: {period_s: 2.0}
lidar: {rotation_hz: 10, range_noise_sigma_m: 0.01, dropout_probability: 0.96, max_range_m: 40}
camera: {width_px: 688, height_px: 550, hfov_deg: 90, enabled: false}
slam: {scale_error: 0.01, heading_walk_rad_per_sqrt_m: 0.002, position_noise_m_per_sqrt_m: 0.01}
gps: {sigma_m: 2.5, correlation_time_s: 60}
aerial:
  resolution_m: 0.5
  dem: {photogrammetric: true}
flight: {season: summer, sun_azimuth_deg: 135, sun_elevation_deg: 50}
mission: {season: summer, sun_azimuth_deg: 200, sun_elevation_deg: 40}
