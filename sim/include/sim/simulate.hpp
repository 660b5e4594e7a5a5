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

#include "sim/aerial.hpp"
#include "sim/appearance.hpp"
#include "sim/changes.hpp"
#include "sim/georeference.hpp"
#include "sim/hdl32e.hpp"
#include "sim/renderer.hpp"
#include "sim/scene_generator.hpp"
#include "sim/trajectory.hpp"

namespace sim {

// Husky-like robot: LiDAR on a mast, camera looking forward (calibration.yaml).
struct RobotConfig {
  Eigen::Isometry3d T_base_lidar = default_T_base_lidar();
  Eigen::Isometry3d T_base_camera = default_T_base_camera();
  PinholeCamera camera = PinholeCamera::from_hfov(688, 550, 90.0);
  bool render_camera = true;

  static Eigen::Isometry3d default_T_base_lidar();   // 0.85 m above the base, level
  static Eigen::Isometry3d default_T_base_camera();  // 0.35 m forward, 0.70 m up, optical axis = base +x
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
  std::uint64_t seed = 1;

  bool IsValid(std::string* why) const;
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
// std::invalid_argument for an invalid config, std::runtime_error for I/O and scene errors.
SimulationSummary simulate(const SimulationConfig& config, const std::filesystem::path& out_dir,
                           const std::function<void(const SimulationProgress&)>& progress = {});

}  // namespace sim
