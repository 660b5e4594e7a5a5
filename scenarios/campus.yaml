# An irregular campus on rolling ground: an organic street network (curved and diagonal streets
# of several widths, T- and Y-junctions, cul-de-sacs), parking lots with parked cars, plazas,
# footpaths over lawns, on terrain with grades up to 8 %; an autumn mission after a summer
# flight, with moving traffic (cars, cyclists, pedestrians). A 250 m walk over the street graph.
# docs/SCENARIOS.md.
format: ugvreg-scenario-1
name: campus
seed: 1
scene:
  generate: {seed: 21, size_m: 220, layout: organic, max_grade: 0.08, num_vehicles: 30, num_containers: 3}
route:
  streets: {length_m: 250, seed: 5}
  speed_mps: 1.5
frames: {period_s: 1.0}
lidar: {rotation_hz: 10, range_noise_sigma_m: 0.01, dropout_probability: 0.0}
camera: {width_px: 688, height_px: 550, hfov_deg: 90}
slam: {scale_error: 0.01, heading_walk_rad_per_sqrt_m: 0.002, position_noise_m_per_sqrt_m: 0.01}
gps: {sigma_m: 2.5, correlation_time_s: 60}
aerial:
  resolution_m: 0.34
  dem: {photogrammetric: true}
flight: {season: summer, sun_azimuth_deg: 135, sun_elevation_deg: 55}
mission: {season: autumn, sun_azimuth_deg: 230, sun_elevation_deg: 30, overcast: 0.3}
actors: {vehicles: 6, cyclists: 2, pedestrians: 8}
