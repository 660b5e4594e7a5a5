#pragma once
// The whole simulation: scene (T0 flight, T1 mission after changes) -> aerial map, robot route,
// HDL-32E scans, camera images, SLAM and GPS -> a dataset folder (docs/DATASET.md).

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sim/actors.hpp"
#include "sim/aerial.hpp"
#include "sim/appearance.hpp"
#include "sim/changes.hpp"
#include "sim/faults.hpp"
#include "sim/georeference.hpp"
#include "sim/hdl32e.hpp"
#include "sim/renderer.hpp"
#include "sim/scene_generator.hpp"
#include "sim/trajectory.hpp"

namespace sim {

// Limits of one simulation (docs/SCENARIOS.md "Limits"; the route's in trajectory.hpp, the
// scene's in scene_io.hpp): they bound its time, memory and output. SimulationConfig::IsValid and
// simulate() refuse anything beyond them.
inline constexpr std::size_t kMaxFrames =
    100000;                                   // localisation frames (route / speed / period + 1)
inline constexpr int kMaxMapSide_px = 16384;  // aerial map: site size / resolution_m, each side
inline constexpr int kMinImageSide_px = 16;   // camera width_px, height_px
inline constexpr int kMaxImageSide_px = 8192;
inline constexpr float kMaxLidarRange_m = 130.0f;      // an HDL-32E packet's range: 65535 x 2 mm
inline constexpr float kMaxRangeNoise_m = 1.0f;        // lidar range_noise_sigma_m
inline constexpr double kMaxCornerRadius_m = 100.0;    // route corner_radius_m
inline constexpr int kMaxGeneratedVehicles = 10000;    // scene.generate num_vehicles
inline constexpr int kMaxGeneratedContainers = 10000;  // scene.generate num_containers
inline constexpr int kMaxAddedObstacles =
    10000;  // changes.add (objects: kMaxSceneObjects, scene_io.hpp)

// Husky-like robot: LiDAR on a mast, camera looking forward (calibration.yaml).
struct RobotConfig {
  Eigen::Isometry3d T_base_lidar = default_T_base_lidar();
  Eigen::Isometry3d T_base_camera = default_T_base_camera();
  PinholeCamera camera = PinholeCamera::from_hfov(688, 550, 90.0);
  bool render_camera = true;

  static Eigen::Isometry3d default_T_base_lidar();  // 0.85 m above the base, level
  static Eigen::Isometry3d
  default_T_base_camera();  // 0.35 m forward, 0.70 m up, optical axis = base +x
};

struct SimulationConfig {
  std::string name = "unnamed";
  // Scene: a scene file, or the procedural generator.
  std::filesystem::path scene_file;  // empty: generate
  SceneGeneratorConfig generator;
  // Route: explicit waypoints, or a random walk of this length over the street graph.
  std::vector<Eigen::Vector2d> waypoints_m;
  double street_route_length_m = 200.0;
  std::uint64_t route_seed = 1;
  double speed_mps = 1.5;
  double corner_radius_m = 4.0;
  double frame_period_s = 1.0;  // one localisation frame (scan + image) every period
  // Sensors and noise.
  Hdl32eConfig lidar;
  RobotConfig robot;
  SlamDriftConfig slam;
  GpsConfig gps;
  // The UAV flight (T0) and the mission (T1).
  double aerial_resolution_m = 0.34;
  DemConfig dem;
  Appearance flight_appearance;
  Appearance mission_appearance;
  StructuralChangeConfig changes;
  // Interoperability (docs/INTEROP.md): the map's place in a projected CRS, raw packets.
  GeoReference georeference;
  bool write_pcap = true;  // sensor/lidar.pcap: the scans as the HDL-32E's UDP stream
  // The continuous stream (docs/DATASET.md): every revolution at rotation_hz from t = 0 to the
  // last frame into lidar.pcap (frames are the revolutions nearest their period's times), and
  // with scans_all also into sensor/scans_all/. Off: one revolution per frame.
  bool lidar_continuous = false;
  bool write_scans_all = false;
  // Moving actors in the mission (actors.hpp); none by default.
  ActorConfig actors;
  // Faults injected into the mission (faults.hpp, docs/SCENARIOS.md "Faults"), in scenario order.
  std::vector<Fault> faults;
  std::uint64_t seed = 1;

  // False (and why, naming the scenario key) when a value is out of range or beyond a limit. For
  // a generated scene it includes fits_site() for the generator's square. The faults are
  // checked against the time line (check_faults): exactly for route waypoints, for a streets
  // route against street_route_length_m (simulate() checks again with the driven route).
  bool IsValid(std::string* why) const;
  // The route's planned length: street_route_length_m, or the waypoint polyline (corners make
  // the driven route a little shorter); the mission's planned duration (the last kidnap's time
  // plus its route, else the route's), and the frames it gives at most.
  double planned_route_length_m() const;
  double planned_duration_s() const;
  std::size_t planned_frames() const;
  // The checks that need the site (the generator's [0, size_m]^2 or a scene file's bounds_m):
  // every waypoint inside it, the kidnaps' too (why names the waypoint's index), the aerial map
  // at most kMaxMapSide_px a side.
  bool fits_site(const Eigen::AlignedBox2f& site_m, std::string* why) const;
};

struct SimulationProgress {
  std::string stage;  // "scene", "aerial", "frames", "write"
  std::size_t done = 0, total = 0;
};

struct SimulationSummary {
  std::size_t num_frames = 0;
  std::size_t num_points = 0;
  std::size_t num_triangles = 0;
  std::size_t num_changes = 0;
  double route_length_m = 0.0;
  double seconds_total = 0.0;
};

// Writes the dataset to `out_dir` atomically (nothing is left behind on failure). Throws
// std::invalid_argument for an invalid config (also: a route that does not fit the loaded scene,
// more than kMaxFrames frames or kMaxSceneObjects objects), std::runtime_error for I/O and scene
// errors. Every YAML file is written with yaml-cpp's emitter, so any scenario name is safe.
SimulationSummary simulate(const SimulationConfig& config, const std::filesystem::path& out_dir,
                           const std::function<void(const SimulationProgress&)>& progress = {});

}  // namespace sim
