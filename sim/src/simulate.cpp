#include "sim/simulate.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "sim/dataset_writer.hpp"
#include "sim/raycaster.hpp"
#include "sim/rng.hpp"
#include "sim/scene_io.hpp"
#include "sim/velodyne_pcap.hpp"

namespace sim {
namespace fs = std::filesystem;

Eigen::Isometry3d RobotConfig::default_T_base_lidar() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() << 0.0, 0.0, 0.85;
  return T;
}

Eigen::Isometry3d RobotConfig::default_T_base_camera() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Columns: the camera's x (right), y (down), z (optical axis) in the base frame.
  T.linear() << 0, 0, 1,  //
      -1, 0, 0,           //
      0, -1, 0;
  T.translation() << 0.35, 0.0, 0.70;
  return T;
}

bool SimulationConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { if (why) *why = m; return false; };
  std::string sub;
  if (scene_file.empty() && !generator.IsValid(&sub)) return fail("scene.generate: " + sub);
  if (waypoints_m.empty() && !(street_route_length_m > 0.0)) return fail("route: street length must be > 0");
  if (!(speed_mps > 0.0 && speed_mps <= 10.0)) return fail("route.speed_mps must be in (0, 10]");
  if (!(frame_period_s >= 0.05 && frame_period_s <= 60.0)) return fail("frames.period_s must be in [0.05, 60]");
  if (!lidar.IsValid(&sub)) return fail("lidar: " + sub);
  if (!slam.IsValid(&sub)) return fail("slam: " + sub);
  if (!gps.IsValid(&sub)) return fail("gps: " + sub);
  if (!dem.IsValid(&sub)) return fail("aerial.dem: " + sub);
  if (!(aerial_resolution_m >= 0.05 && aerial_resolution_m <= 5.0)) return fail("aerial.resolution_m must be in [0.05, 5]");
  if (!flight_appearance.IsValid(&sub)) return fail("flight: " + sub);
  if (!mission_appearance.IsValid(&sub)) return fail("mission: " + sub);
  if (!changes.IsValid(&sub)) return fail("changes: " + sub);
  if (!georeference.IsValid(&sub)) return fail("georeference: " + sub);
  const PinholeCamera& k = robot.camera;
  if (k.width_px < 16 || k.height_px < 16 || k.width_px > 8192 || k.height_px > 8192 || !(k.fx_px > 0) || !(k.fy_px > 0))
    return fail("camera intrinsics out of range");
  return true;
}

namespace {

struct SceneAndStreets {
  Scene scene;
  std::optional<StreetNetwork> streets;
};

SceneAndStreets load_or_generate(const SimulationConfig& config) {
  if (config.scene_file.empty()) {
    GeneratedSite site = generate_scene(config.generator);
    return {std::move(site.scene), std::move(site.streets)};
  }
  return {load_scene(config.scene_file), load_streets(config.scene_file)};
}

std::vector<Eigen::Vector2d> plan_route(const SimulationConfig& config, const std::optional<StreetNetwork>& streets) {
  if (!config.waypoints_m.empty()) return config.waypoints_m;
  if (!streets) throw std::invalid_argument("route: the scene has no street network; give route.waypoints_m");
  return random_street_route(streets->nodes_m, streets->edges, config.street_route_length_m, config.route_seed);
}

// Height of the ground under xy (the robot drives on roads at 0 and raised ground at the kerb
// height): a downward ray from just above the highest kerb.
double ground_z(const Raycaster& raycaster, const Eigen::Vector2d& xy) {
  const auto hit = raycaster.intersect(Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), 0.5f),
                                       Eigen::Vector3f(0.0f, 0.0f, -1.0f), 2.0f);
  return hit ? 0.5 - hit->range_m : 0.0;
}

std::string yaml_transform(const char* name, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  char text[256];
  std::snprintf(text, sizeof text, "%s: {translation_m: [%.4f, %.4f, %.4f], rotation_xyzw: [%.7f, %.7f, %.7f, %.7f]}\n",
                name, T.translation().x(), T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w());
  return text;
}

std::string calibration_yaml(const SimulationConfig& config) {
  const PinholeCamera& k = config.robot.camera;
  std::ostringstream y;
  y << "format: ugvreg-calibration-1\n" << yaml_transform("T_base_lidar", config.robot.T_base_lidar);
  if (config.robot.render_camera) {
    char text[256];
    std::snprintf(text, sizeof text,
                  "camera: {model: pinhole, width_px: %d, height_px: %d, fx_px: %.4f, fy_px: %.4f, cx_px: %.4f, "
                  "cy_px: %.4f}\n",
                  k.width_px, k.height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px);
    y << yaml_transform("T_base_camera", config.robot.T_base_camera) << text;
  }
  y << "lidar: {model: HDL-32E, rotation_hz: " << config.lidar.rotation_hz << "}\n";
  return y.str();
}

const char* season_name(Season s) {
  return s == Season::kSummer ? "summer" : s == Season::kAutumn ? "autumn" : "winter";
}

std::string appearance_yaml(const char* key, const Appearance& a) {
  char text[256];
  std::snprintf(text, sizeof text,
                "%s: {season: %s, sun_azimuth_deg: %.1f, sun_elevation_deg: %.1f, overcast: %.2f, colour_gain: [%.3f, "
                "%.3f, %.3f]}\n",
                key, season_name(a.season), a.sun_azimuth_deg, a.sun_elevation_deg, a.overcast, a.colour_gain.x(),
                a.colour_gain.y(), a.colour_gain.z());
  return text;
}

std::string frame_name(std::size_t k) {
  char text[32];
  std::snprintf(text, sizeof text, "%06zu", k);
  return text;
}

}  // namespace

SimulationSummary simulate(const SimulationConfig& config, const fs::path& out_dir,
                           const std::function<void(const SimulationProgress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument(why);
  auto report = [&progress](const char* stage, std::size_t done, std::size_t total) {
    if (progress) progress({stage, done, total});
  };
  DatasetWriter out(out_dir);
  SimulationSummary summary;

  // Scene before (flight) and after (mission) the structural changes.
  report("scene", 0, 1);
  const SceneAndStreets base = load_or_generate(config);
  const ChangedScene mission = apply_structural_changes(base.scene, config.changes, base.streets ? &*base.streets : nullptr);
  const FlatScene flight_flat = flatten(base.scene);
  const FlatScene mission_flat = flatten(mission.scene);
  const Raycaster raycaster(mission_flat);
  summary.num_triangles = mission_flat.triangles.size();
  summary.num_changes = mission.changes.size();
  report("scene", 1, 1);

  // The UAV flight's products (T0).
  report("aerial", 0, 1);
  const AerialProducts aerial = render_aerial(flight_flat, config.flight_appearance, config.aerial_resolution_m,
                                              config.dem, hash_combine(config.seed, 0xAE01));
  write_image(out.path("sensor/aerial/orthophoto.png"), aerial.orthophoto);
  write_image(out.path("sensor/aerial/dem.tiff"), aerial.dem_m);
  write_map_yaml(out.path("sensor/aerial/map.yaml"), aerial.grid);
  write_image(out.path("truth/aerial/labels.png"), aerial.labels);
  write_image(out.path("truth/aerial/overview.png"), aerial_overview(aerial));
  write_georeference(out.path("sensor").parent_path(), aerial.grid, config.georeference);
  report("aerial", 1, 1);

  // The mission (T1).
  const Route route(plan_route(config, base.streets), config.speed_mps, config.corner_radius_m);
  summary.route_length_m = route.length_m();
  std::vector<double> times;
  for (double t = 0.0; t <= route.duration_s() + 1e-9; t += config.frame_period_s) times.push_back(t);
  auto T_world_base = [&](double t) {
    const Pose2 pose = route.at_time(t);
    return to_isometry3(pose, ground_z(raycaster, pose.position_m));
  };
  std::optional<Renderer> camera;
  if (config.robot.render_camera) camera.emplace(mission_flat, config.mission_appearance);

  std::optional<VelodynePcapWriter> pcap;
  if (config.write_pcap) pcap.emplace(out.path("sensor/lidar.pcap"));
  std::ostringstream frames_csv;
  frames_csv << "index,t_s,scan,image\n";
  std::vector<StampedPose3> truth_poses;
  for (std::size_t k = 0; k < times.size(); ++k) {
    report("frames", k, times.size());
    const std::string name = frame_name(k);
    const LidarScan scan = simulate_revolution(
        raycaster, [&](double t) { return Eigen::Isometry3f((T_world_base(t) * config.robot.T_base_lidar).cast<float>()); },
        times[k], config.lidar, config.seed, k);
    write_pcd(out.path("sensor/scans/" + name + ".pcd"), scan);
    write_semantickitti_labels(out.path("truth/labels/" + name + ".label"), scan);
    if (pcap) pcap->write(scan, config.lidar.rotation_hz);
    summary.num_points += scan.points.size();
    const Eigen::Isometry3d T_wb = T_world_base(times[k]);
    truth_poses.push_back({times[k], T_wb});
    std::string image_name;
    if (camera) {
      const CameraImage image = camera->render_camera(T_wb * config.robot.T_base_camera, config.robot.camera);
      image_name = "images/" + name + ".png";
      write_image(out.path("sensor/" + image_name), image.rgb);
      write_image(out.path("truth/images/" + name + "_label.png"), image.labels);
      write_image(out.path("truth/images/" + name + "_depth.tiff"), image.depth_m);
    }
    char row[160];
    std::snprintf(row, sizeof row, "%zu,%.6f,scans/%s.pcd,%s\n", k, times[k], name.c_str(), image_name.c_str());
    frames_csv << row;
  }
  if (pcap) pcap->close();
  summary.num_frames = times.size();
  report("frames", times.size(), times.size());

  // Trajectories: GPS-free SLAM (sensor), truth and GPS (truth).
  report("write", 0, 1);
  const std::vector<Pose2> slam = simulate_slam(route, times, config.slam, hash_combine(config.seed, 0x51A));
  const std::vector<Eigen::Vector2d> gps = simulate_gps(route, times, config.gps, hash_combine(config.seed, 0x695));
  std::vector<StampedPose3> slam_poses, gps_fixes;
  for (std::size_t k = 0; k < times.size(); ++k) {
    slam_poses.push_back({times[k], to_isometry3(slam[k])});
    Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
    G.translation() << gps[k].x(), gps[k].y(), truth_poses[k].T.translation().z();
    gps_fixes.push_back({times[k], G});
  }
  write_tum(out.path("sensor/slam.txt"), slam_poses);
  write_tum(out.path("truth/poses.txt"), truth_poses);
  write_tum(out.path("truth/gps.txt"), gps_fixes);
  write_gps_wgs84(out.path("truth/gps_wgs84.csv"), times, gps, config.georeference);
  write_text(out.path("sensor/frames.csv"), frames_csv.str());
  write_text(out.path("sensor/calibration.yaml"), calibration_yaml(config));
  write_text(out.path("truth/changes.yaml"),
             changes_to_yaml(mission.changes, appearance_yaml("flight", config.flight_appearance) +
                                                  appearance_yaml("mission", config.mission_appearance)));
  std::ostringstream meta;
  meta << "format: ugvreg-dataset-1\nscenario: " << config.name << "\nseed: " << config.seed
       << "\nframes: " << times.size() << "\nroute_length_m: " << route.length_m()
       << "\nscene_triangles: " << summary.num_triangles << "\n";
  write_text(out.path("dataset.yaml"), meta.str());
  out.commit();
  report("write", 1, 1);
  summary.seconds_total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace sim
