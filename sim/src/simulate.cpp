// The simulation run: SimulationConfig's rules, the dataset's YAML files (calibration, changes,
// dataset.yaml) and simulate() in named steps (scene, aerial products, frames, trajectories).
// Over 500 lines because these are one concept, the writing of one dataset, read top to bottom.
#include "sim/simulate.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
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
#include "ugvreg/constants.hpp"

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

namespace {

std::string num(double v) {
  std::ostringstream text;
  text << v;
  return text.str();
}

}  // namespace

double SimulationConfig::planned_route_length_m() const {
  if (waypoints_m.empty()) return street_route_length_m;
  double length = 0.0;
  for (std::size_t i = 0; i + 1 < waypoints_m.size(); ++i)
    length += (waypoints_m[i + 1] - waypoints_m[i]).norm();
  return length;
}

double SimulationConfig::planned_duration_s() const {
  double duration_s = planned_route_length_m() / speed_mps;
  double last_kidnap_s = -1.0;
  for (const Fault& f : faults) {
    if (f.type != FaultType::kKidnap || !(f.t_s >= last_kidnap_s)) continue;
    double length = 0.0;
    for (std::size_t i = 0; i + 1 < f.waypoints_m.size(); ++i)
      length += (f.waypoints_m[i + 1] - f.waypoints_m[i]).norm();
    last_kidnap_s = f.t_s;
    duration_s = f.t_s + length / speed_mps;
  }
  return duration_s;
}

std::size_t SimulationConfig::planned_frames() const {
  const double frames = std::floor(planned_duration_s() / frame_period_s + 1e-9) + 1.0;
  if (!(frames >= 1.0)) return 1;
  return frames < 1e18 ? static_cast<std::size_t>(frames) : static_cast<std::size_t>(1e18);
}

bool SimulationConfig::fits_site(const Eigen::AlignedBox2f& site_m, std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (site_m.isEmpty() || !site_m.min().allFinite() || !site_m.max().allFinite())
    return fail("the site is empty");
  const std::string site = "[" + num(site_m.min().x()) + ", " + num(site_m.max().x()) + "] x [" +
                           num(site_m.min().y()) + ", " + num(site_m.max().y()) + "]";
  for (std::size_t i = 0; i < waypoints_m.size(); ++i) {
    const Eigen::Vector2d& p = waypoints_m[i];
    if (!site_m.cast<double>().contains(p)) {
      return fail("route.waypoints_m[" + std::to_string(i) + "] (" + num(p.x()) + ", " +
                  num(p.y()) + ") lies outside the site " + site);
    }
  }
  for (std::size_t k = 0; k < faults.size(); ++k) {
    for (std::size_t i = 0; i < faults[k].waypoints_m.size(); ++i) {
      const Eigen::Vector2d& p = faults[k].waypoints_m[i];
      if (!site_m.cast<double>().contains(p)) {
        return fail("faults[" + std::to_string(k) + "].waypoints_m[" + std::to_string(i) + "] (" +
                    num(p.x()) + ", " + num(p.y()) + ") lies outside the site " + site);
      }
    }
  }
  const double side_px =
      std::ceil(static_cast<double>(site_m.sizes().maxCoeff()) / aerial_resolution_m - 1e-6);
  if (!(side_px <= kMaxMapSide_px)) {
    return fail("aerial.resolution_m: the site " + site + " at " + num(aerial_resolution_m) +
                " m/px is a map of " + num(side_px) + " px a side, more than the limit of " +
                std::to_string(kMaxMapSide_px) + " (use a coarser resolution_m)");
  }
  return true;
}

bool SimulationConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (scene_file.empty() && !generator.IsValid(&sub)) return fail("scene.generate: " + sub);
  if (scene_file.empty() && generator.num_vehicles > kMaxGeneratedVehicles)
    return fail("scene.generate.num_vehicles must be in [0, " +
                std::to_string(kMaxGeneratedVehicles) + "]");
  if (scene_file.empty() && generator.num_containers > kMaxGeneratedContainers)
    return fail("scene.generate.num_containers must be in [0, " +
                std::to_string(kMaxGeneratedContainers) + "]");
  if (waypoints_m.empty() &&
      !(street_route_length_m > 0.0 && street_route_length_m <= kMaxRouteLength_m))
    return fail("route.streets.length_m must be in (0, " + num(kMaxRouteLength_m) + "]");
  if (waypoints_m.size() > kMaxRouteWaypoints)
    return fail("route.waypoints_m has " + std::to_string(waypoints_m.size()) +
                " waypoints, more than the limit of " + std::to_string(kMaxRouteWaypoints));
  for (std::size_t i = 0; i < waypoints_m.size(); ++i) {
    if (!waypoints_m[i].allFinite())
      return fail("route.waypoints_m[" + std::to_string(i) + "] is not finite");
  }
  if (!waypoints_m.empty() && !(planned_route_length_m() <= kMaxRouteLength_m))
    return fail("route.waypoints_m: the route is " + num(planned_route_length_m()) +
                " m long, more than the limit of " + num(kMaxRouteLength_m) + " m");
  if (!(speed_mps > 0.0 && speed_mps <= 10.0)) return fail("route.speed_mps must be in (0, 10]");
  if (!(corner_radius_m >= 0.0 && corner_radius_m <= kMaxCornerRadius_m))
    return fail("route.corner_radius_m must be in [0, " + num(kMaxCornerRadius_m) + "]");
  if (!(frame_period_s >= 0.05 && frame_period_s <= 60.0))
    return fail("frames.period_s must be in [0.05, 60]");
  if (faults.size() > kMaxFaults)
    return fail("faults: " + std::to_string(faults.size()) + " faults, more than the limit of " +
                std::to_string(kMaxFaults));
  std::size_t all_waypoints = waypoints_m.size();
  for (std::size_t i = 0; i < faults.size(); ++i) {
    std::string key;
    if (!faults[i].IsValid(&sub, &key))
      return fail("faults[" + std::to_string(i) + "]." + key + " " + sub);
    all_waypoints += faults[i].waypoints_m.size();
  }
  if (all_waypoints > kMaxRouteWaypoints)
    return fail("faults: the route and the kidnaps' routes have " + std::to_string(all_waypoints) +
                " waypoints, more than the limit of " + std::to_string(kMaxRouteWaypoints));
  const bool kidnapped = std::any_of(faults.begin(), faults.end(),
                                     [](const Fault& f) { return f.type == FaultType::kKidnap; });
  if (planned_frames() > kMaxFrames && !kidnapped)
    return fail("frames: the route gives " + std::to_string(planned_frames()) + " frames (" +
                num(planned_route_length_m()) +
                " m / route.speed_mps / frames.period_s + 1), more than the limit of " +
                std::to_string(kMaxFrames));
  if (planned_frames() > kMaxFrames)
    return fail("frames: the mission gives " + std::to_string(planned_frames()) + " frames (" +
                num(planned_duration_s()) +
                " s with the kidnaps' routes / frames.period_s + 1), more than the limit of " +
                std::to_string(kMaxFrames));
  if (!faults.empty()) {
    double first_route_s = street_route_length_m / speed_mps;
    if (!waypoints_m.empty()) {
      try {
        first_route_s = Route(waypoints_m, speed_mps, corner_radius_m).duration_s();
      } catch (const std::invalid_argument& e) {
        return fail(std::string("route.waypoints_m: ") + e.what());
      }
    }
    if (!check_faults(faults, first_route_s, speed_mps, corner_radius_m, frame_period_s, kMaxFrames,
                      &sub))
      return fail(sub);
  }
  if (!lidar.IsValid(&sub)) return fail("lidar: " + sub);
  if (!(lidar.max_range_m <= kMaxLidarRange_m))
    return fail("lidar.max_range_m must be <= " + num(kMaxLidarRange_m) +
                " (an HDL-32E packet's range field: 65535 x 2 mm)");
  if (!(lidar.range_noise_sigma_m <= kMaxRangeNoise_m))
    return fail("lidar.range_noise_sigma_m must be in [0, " + num(kMaxRangeNoise_m) + "]");
  if (!slam.IsValid(&sub)) return fail("slam: " + sub);
  if (!gps.IsValid(&sub)) return fail("gps: " + sub);
  if (!dem.IsValid(&sub)) return fail("aerial.dem: " + sub);
  if (!(aerial_resolution_m >= 0.05 && aerial_resolution_m <= 5.0))
    return fail("aerial.resolution_m must be in [0.05, 5]");
  if (!flight_appearance.IsValid(&sub)) return fail("flight: " + sub);
  if (!mission_appearance.IsValid(&sub)) return fail("mission: " + sub);
  if (!changes.IsValid(&sub)) return fail("changes: " + sub);
  if (changes.add_count > kMaxAddedObstacles)
    return fail("changes.add must be in [0, " + std::to_string(kMaxAddedObstacles) + "]");
  if (changes.move_count > static_cast<int>(kMaxSceneObjects) ||
      changes.remove_count > static_cast<int>(kMaxSceneObjects))
    return fail("changes.move and changes.remove must be in [0, " +
                std::to_string(kMaxSceneObjects) + "]");
  if (changes.remove_ids.size() > kMaxSceneObjects)
    return fail("changes.remove_ids has more than " + std::to_string(kMaxSceneObjects) +
                " entries");
  if (!georeference.IsValid(&sub)) return fail("georeference: " + sub);
  if (!actors.IsValid(&sub)) return fail("actors." + sub);
  if (write_scans_all && !lidar_continuous)
    return fail("lidar.scans_all needs lidar.continuous: true");
  if (lidar_continuous && frame_period_s < hdl32e_revolution_duration_s(lidar.rotation_hz))
    return fail(
        "lidar.continuous: frames.period_s must be at least one revolution (1 / "
        "lidar.rotation_hz)");
  const PinholeCamera& k = robot.camera;
  const std::string sides =
      "[" + std::to_string(kMinImageSide_px) + ", " + std::to_string(kMaxImageSide_px) + "]";
  if (k.width_px < kMinImageSide_px || k.width_px > kMaxImageSide_px)
    return fail("camera.width_px must be in " + sides);
  if (k.height_px < kMinImageSide_px || k.height_px > kMaxImageSide_px)
    return fail("camera.height_px must be in " + sides);
  if (!(k.fx_px > 0) || !(k.fy_px > 0) || !std::isfinite(k.fx_px) || !std::isfinite(k.fy_px) ||
      !std::isfinite(k.cx_px) || !std::isfinite(k.cy_px))
    return fail("camera intrinsics out of range (fx_px, fy_px > 0, all finite)");
  if (scene_file.empty()) {
    const Eigen::AlignedBox2f site(Eigen::Vector2f::Zero(),
                                   Eigen::Vector2f::Constant(generator.size_m));
    if (!fits_site(site, &sub)) return fail(sub);
  }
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

std::vector<Eigen::Vector2d> plan_route(const SimulationConfig& config,
                                        const std::optional<StreetNetwork>& streets) {
  if (!config.waypoints_m.empty()) return config.waypoints_m;
  if (!streets)
    throw std::invalid_argument("route: the scene has no street network; give route.waypoints_m");
  return random_street_route(streets->nodes_m, streets->edges, config.street_route_length_m,
                             config.route_seed);
}

// Height of the ground under xy (the robot drives on roads on the terrain and on raised ground a
// kerb higher): a downward ray from just above the highest kerb.
double ground_z(const Raycaster& raycaster, const Terrain& terrain, const Eigen::Vector2d& xy) {
  const double h = terrain.height(xy);
  const float top = static_cast<float>(h) + 0.5f;
  const auto hit = raycaster.intersect(
      Eigen::Vector3f(static_cast<float>(xy.x()), static_cast<float>(xy.y()), top),
      Eigen::Vector3f(0.0f, 0.0f, -1.0f), 2.0f);
  return hit ? static_cast<double>(top) - hit->range_m : h;
}

// The YAML files below are written with yaml-cpp's emitter, which quotes any string that needs
// it; numbers are formatted here (fixed decimals), so the files stay byte-identical for a seed.
std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

// A string that reads back as the same string: plain when it is an identifier-like word that
// YAML would not take for a number, a bool or null, double-quoted (with escapes) otherwise.
void emit_string(YAML::Emitter& y, const std::string& s) {
  bool plain = !s.empty() && (std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_');
  for (const char ch : s) {
    plain = plain &&
            (std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' || ch == '.');
  }
  std::string lower;
  for (const char ch : s) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  for (const char* word :
       {"true", "false", "yes", "no", "on", "off", "y", "n", "null", "nan", "inf"}) {
    plain = plain && lower != word;
  }
  if (!plain) y << YAML::DoubleQuoted;
  y << s;
}

std::string emitted(const YAML::Emitter& y, const char* file) {
  if (!y.good())
    throw std::runtime_error(std::string(file) + ": YAML emitter error: " + y.GetLastError());
  return std::string(y.c_str()) + "\n";
}

void emit_transform(YAML::Emitter& y, const char* name, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  y << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "translation_m" << YAML::Value << YAML::Flow << YAML::BeginSeq
    << fixed(T.translation().x(), 4) << fixed(T.translation().y(), 4)
    << fixed(T.translation().z(), 4) << YAML::EndSeq;
  y << YAML::Key << "rotation_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq
    << fixed(q.x(), 7) << fixed(q.y(), 7) << fixed(q.z(), 7) << fixed(q.w(), 7) << YAML::EndSeq;
  y << YAML::EndMap;
}

std::string calibration_yaml(const SimulationConfig& config) {
  const PinholeCamera& k = config.robot.camera;
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "format" << YAML::Value << "ugvreg-calibration-1";
  emit_transform(y, "T_base_lidar", config.robot.T_base_lidar);
  if (config.robot.render_camera) {
    emit_transform(y, "T_base_camera", config.robot.T_base_camera);
    y << YAML::Key << "camera" << YAML::Value << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "model" << YAML::Value << "pinhole";
    y << YAML::Key << "width_px" << YAML::Value << k.width_px << YAML::Key << "height_px"
      << YAML::Value << k.height_px;
    y << YAML::Key << "fx_px" << YAML::Value << fixed(k.fx_px, 4) << YAML::Key << "fy_px"
      << YAML::Value << fixed(k.fy_px, 4);
    y << YAML::Key << "cx_px" << YAML::Value << fixed(k.cx_px, 4) << YAML::Key << "cy_px"
      << YAML::Value << fixed(k.cy_px, 4);
    y << YAML::EndMap;
  }
  y << YAML::Key << "lidar" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "model"
    << YAML::Value << "HDL-32E" << YAML::Key << "rotation_hz" << YAML::Value
    << num(config.lidar.rotation_hz) << YAML::EndMap;
  y << YAML::EndMap;
  return emitted(y, "calibration.yaml");
}

const char* season_name(Season s) {
  return s == Season::kSummer ? "summer" : s == Season::kAutumn ? "autumn" : "winter";
}

const char* change_kind_name(SceneChange::Kind k) {
  return k == SceneChange::Kind::kMoved     ? "moved"
         : k == SceneChange::Kind::kRemoved ? "removed"
                                            : "added";
}

void emit_appearance(YAML::Emitter& y, const char* key, const Appearance& a) {
  y << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "season" << YAML::Value << season_name(a.season);
  y << YAML::Key << "sun_azimuth_deg" << YAML::Value << fixed(a.sun_azimuth_deg, 1);
  y << YAML::Key << "sun_elevation_deg" << YAML::Value << fixed(a.sun_elevation_deg, 1);
  y << YAML::Key << "overcast" << YAML::Value << fixed(a.overcast, 2);
  y << YAML::Key << "colour_gain" << YAML::Value << YAML::Flow << YAML::BeginSeq
    << fixed(a.colour_gain.x(), 3) << fixed(a.colour_gain.y(), 3) << fixed(a.colour_gain.z(), 3)
    << YAML::EndSeq;
  y << YAML::EndMap;
}

// truth/changes.yaml (docs/DATASET.md): the appearance of both times and the structural changes.
std::string changes_yaml(const SimulationConfig& config, const std::vector<SceneChange>& changes) {
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "format" << YAML::Value << "ugvreg-changes-1";
  emit_appearance(y, "flight", config.flight_appearance);
  emit_appearance(y, "mission", config.mission_appearance);
  y << YAML::Key << "structural" << YAML::Value << YAML::BeginSeq;
  for (const SceneChange& c : changes) {
    y << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "kind" << YAML::Value << change_kind_name(c.kind);
    y << YAML::Key << "id" << YAML::Value;
    emit_string(y, c.id);
    y << YAML::Key << "mesh" << YAML::Value;
    emit_string(y, c.mesh);
    y << YAML::Key << "from_m" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << fixed(c.from_m.x(), 3) << fixed(c.from_m.y(), 3) << YAML::EndSeq;
    y << YAML::Key << "to_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << fixed(c.to_m.x(), 3)
      << fixed(c.to_m.y(), 3) << YAML::EndSeq;
    y << YAML::Key << "yaw_deg" << YAML::Value << fixed(ugvreg::rad_to_deg(c.yaw_rad), 2);
    y << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  return emitted(y, "changes.yaml");
}

// dataset.yaml: what was simulated; the scenario name may be any text.
std::string dataset_yaml(const SimulationConfig& config, std::size_t frames, double route_length_m,
                         std::size_t triangles) {
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "format" << YAML::Value << "ugvreg-dataset-1";
  y << YAML::Key << "scenario" << YAML::Value;
  emit_string(y, config.name);
  y << YAML::Key << "seed" << YAML::Value << std::to_string(config.seed);
  y << YAML::Key << "frames" << YAML::Value << std::to_string(frames);
  y << YAML::Key << "route_length_m" << YAML::Value << num(route_length_m);
  y << YAML::Key << "scene_triangles" << YAML::Value << std::to_string(triangles);
  y << YAML::EndMap;
  return emitted(y, "dataset.yaml");
}

std::string frame_name(std::size_t k) {
  char text[32];
  std::snprintf(text, sizeof text, "%06zu", k);
  return text;
}

// The mission's scene: the flight's after the structural changes, within the object limit.
ChangedScene mission_scene(const SimulationConfig& config, const SceneAndStreets& base) {
  ChangedScene mission =
      apply_structural_changes(base.scene, config.changes, base.streets ? &*base.streets : nullptr);
  if (mission.scene.objects.size() > kMaxSceneObjects) {
    throw std::invalid_argument("scene: " + std::to_string(mission.scene.objects.size()) +
                                " objects after the changes, more than the limit of " +
                                std::to_string(kMaxSceneObjects));
  }
  return mission;
}

// The UAV flight's products: orthophoto, DEM and map grid (sensor), labels and overview (truth),
// and their georeference.
void write_aerial(DatasetWriter& out, const SimulationConfig& config,
                  const FlatScene& flight_flat) {
  const AerialProducts aerial =
      render_aerial(flight_flat, config.flight_appearance, config.aerial_resolution_m, config.dem,
                    hash_combine(config.seed, 0xAE01));
  write_image(out.path("sensor/aerial/orthophoto.png"), aerial.orthophoto);
  write_image(out.path("sensor/aerial/dem.tiff"), aerial.dem_m);
  write_map_yaml(out.path("sensor/aerial/map.yaml"), aerial.grid);
  write_image(out.path("truth/aerial/labels.png"), aerial.labels);
  write_image(out.path("truth/aerial/overview.png"), aerial_overview(aerial));
  write_georeference(out.path("sensor").parent_path(), aerial.grid, config.georeference);
}

// The frames' times. The continuous stream: frame k is revolution round(t_k / revolution), its
// time that revolution's start, so that the frames are a subset of the stream
// (*frame_revolution: 0 for every frame without the stream).
std::vector<double> frame_times(const SimulationConfig& config, const MissionMotion& motion,
                                double revolution_s, std::vector<std::uint64_t>* frame_revolution) {
  std::vector<double> times =
      mission_frame_times(motion.duration_s(), config.frame_period_s, kMaxFrames);
  frame_revolution->assign(times.size(), 0);
  if (config.lidar_continuous) {
    for (std::size_t k = 0; k < times.size(); ++k) {
      (*frame_revolution)[k] = static_cast<std::uint64_t>(std::llround(times[k] / revolution_s));
      times[k] = static_cast<double>((*frame_revolution)[k]) * revolution_s;
    }
  }
  return times;
}

// Each fault's frames, and a kidnap's poses before and after (truth/faults.yaml).
std::vector<FaultRecord> fault_records(const SimulationConfig& config,
                                       const std::vector<double>& times,
                                       const MissionMotion& motion) {
  std::vector<FaultRecord> records(config.faults.size());
  for (std::size_t i = 0; i < config.faults.size(); ++i) {
    fault_frames(config.faults[i], times, &records[i].first_frame,
                 &records[i].last_frame);  // check_faults: there is one
    if (config.faults[i].type == FaultType::kKidnap) {
      const std::size_t leg = motion.leg_at(config.faults[i].t_s);
      records[i].before = motion.leg_pose(leg - 1, config.faults[i].t_s);
      records[i].after = motion.leg_pose(leg, config.faults[i].t_s);
    }
  }
  return records;
}

// Frame `name`'s camera image (sensor) with its labels and depth (truth), the actors where they
// are at t_k; returns the image's name in sensor/.
std::string write_camera_frame(DatasetWriter& out, const SimulationConfig& config, Renderer& camera,
                               const Actors* actors, const Eigen::Isometry3d& T_wb,
                               const std::string& name, double t_k) {
  if (actors) camera.set_moving(actors->flat_at(t_k));
  const CameraImage image =
      camera.render_camera(T_wb * config.robot.T_base_camera, config.robot.camera);
  const std::string image_name = "images/" + name + ".png";
  write_image(out.path("sensor/" + image_name), image.rgb);
  write_image(out.path("truth/images/" + name + "_label.png"), image.labels);
  write_image(out.path("truth/images/" + name + "_depth.tiff"), image.depth_m);
  return image_name;
}

// Frame k's rows of truth/actors.csv: every actor's pose at t_k.
void append_actor_rows(const Actors& actors, std::size_t k, double t_k,
                       std::ostringstream& actors_csv) {
  for (std::size_t a = 0; a < actors.size(); ++a) {
    const Eigen::Isometry3f T = actors.T_world_actor(a, t_k);
    char row[200];
    std::snprintf(row, sizeof row, "%zu,%.6f,%u,%s,%u,%.3f,%.3f,%.3f,%.4f,%.3f\n", k, t_k,
                  static_cast<unsigned>(actors.instance(a)), actor_kind_name(actors.kind(a)),
                  static_cast<unsigned>(actor_kitti_id(actors.kind(a))), T.translation().x(),
                  T.translation().y(), T.translation().z(), actors.pose(a, t_k).yaw_rad,
                  actors.speed_mps(a));
    actors_csv << row;
  }
}

// The trajectories: GPS-free SLAM (sensor), truth and GPS (truth); *records get each SLAM
// fault's estimate before and after (simulate_slam).
void write_trajectories(DatasetWriter& out, const SimulationConfig& config,
                        const MissionMotion& motion, const std::vector<double>& times,
                        const std::vector<StampedPose>& truth_poses,
                        std::vector<FaultRecord>* records) {
  const std::vector<Pose2> slam = simulate_slam(motion, times, config.faults, config.slam,
                                                hash_combine(config.seed, 0x51A), records);
  const std::vector<Eigen::Vector2d> gps =
      simulate_gps(motion, times, config.gps, hash_combine(config.seed, 0x695));
  std::vector<StampedPose> slam_poses, gps_fixes;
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
  if (!config.fits_site(base.scene.bounds_m, &why)) {
    throw std::invalid_argument(why + (config.scene_file.empty()
                                           ? ""
                                           : " (bounds_m of " + config.scene_file.string() + ")"));
  }
  const ChangedScene mission = mission_scene(config, base);
  const FlatScene flight_flat = flatten(base.scene);
  const FlatScene mission_flat = flatten(mission.scene);
  const Raycaster raycaster(mission_flat);
  summary.num_triangles = mission_flat.triangles.size();
  summary.num_changes = mission.changes.size();
  report("scene", 1, 1);

  // The UAV flight's products (T0).
  report("aerial", 0, 1);
  write_aerial(out, config, flight_flat);
  report("aerial", 1, 1);

  // The mission (T1): the route, and after each kidnap the kidnap's route (faults.hpp).
  const Route route(plan_route(config, base.streets), config.speed_mps, config.corner_radius_m);
  if (!check_faults(config.faults, route.duration_s(), config.speed_mps, config.corner_radius_m,
                    config.frame_period_s, kMaxFrames, &why)) {
    throw std::invalid_argument(
        why + (config.waypoints_m.empty()
                   ? " (with the driven street route of " + num(route.length_m()) + " m)"
                   : ""));
  }
  const MissionMotion motion(route, config.faults, config.speed_mps, config.corner_radius_m);
  summary.route_length_m = motion.length_m();
  const double revolution_s = hdl32e_revolution_duration_s(config.lidar.rotation_hz);
  std::vector<std::uint64_t> frame_revolution;
  const std::vector<double> times = frame_times(config, motion, revolution_s, &frame_revolution);
  auto T_world_base = [&](double t) {
    const Pose2 pose = motion.at_time(t);
    return to_isometry3(pose, ground_z(raycaster, base.scene.terrain, pose.position_m),
                        base.scene.terrain.gradient(pose.position_m));
  };
  auto active = [&](FaultType type, double t) -> const Fault* {
    for (const Fault& f : config.faults) {
      if (f.type == type && f.hits(t)) return &f;
    }
    return nullptr;
  };
  std::vector<FaultRecord> records = fault_records(config, times, motion);
  std::optional<Renderer> camera;
  if (config.robot.render_camera) camera.emplace(mission_flat, config.mission_appearance);

  // Moving actors (mission only): instances after the scene's objects (flatten's numbering).
  std::optional<Actors> actors;
  MovingInstances moving_instances;
  if (config.actors.any()) {
    if (!base.streets)
      throw std::invalid_argument(
          "actors: the scene has no streets for them (a scene file without streets)");
    actors.emplace(config.actors, *base.streets, config.generator.sidewalk_width_m,
                   motion.duration_s() + 1.0, hash_combine(config.seed, 0xAC7025),
                   static_cast<std::uint16_t>(mission.scene.objects.size() + 1),
                   [&raycaster, &base](const Eigen::Vector2d& xy) {
                     return ground_z(raycaster, base.scene.terrain, xy);
                   });
    moving_instances.first_instance = actors->first_instance();
    for (std::size_t a = 0; a < actors->size(); ++a)
      moving_instances.kitti_id.push_back(actor_kitti_id(actors->kind(a)));
  }
  MovingRaycaster moving;
  // One revolution starting at t0 (noise stream `index`), with the actors where they are at
  // each firing's time and the occlusion fault applied; *occluded gets the truck's points.
  auto lidar_scan = [&](double t_rev, std::uint64_t index, std::size_t* occluded) {
    auto T_world_lidar = [&](double t) {
      return Eigen::Isometry3f((T_world_base(t) * config.robot.T_base_lidar).cast<float>());
    };
    if (actors) {
      const Eigen::Vector2d centre = T_world_lidar(t_rev).translation().head<2>().cast<double>();
      moving.commit(actors->moving_triangles(t_rev, t_rev + revolution_s, 5, centre,
                                             config.lidar.max_range_m));
    }
    LidarScan scan =
        simulate_revolution(raycaster, T_world_lidar, t_rev, config.lidar, config.seed, index,
                            Hdl32eTracing::kPacket16, actors ? &moving : nullptr);
    if (const Fault* occlusion = active(FaultType::kLidarOcclusion, t_rev)) {
      const std::size_t n =
          occlude_scan(scan, *occlusion, config.robot.T_base_lidar.translation().z(), config.lidar,
                       config.seed, index);
      if (occluded != nullptr) *occluded += n;
    }
    return scan;
  };
  std::uint64_t next_revolution = 0;  // continuous: the first not yet simulated
  std::ostringstream scans_all_csv;
  scans_all_csv << "index,t_s,scan\n";

  std::optional<VelodynePcapWriter> pcap;
  if (config.write_pcap) pcap.emplace(out.path("sensor/lidar.pcap"));
  std::ostringstream frames_csv, actors_csv;
  frames_csv << "index,t_s,scan,image\n";
  actors_csv << "frame,t_s,instance,kind,kitti_id,x_m,y_m,z_m,yaw_rad,speed_mps\n";
  std::vector<StampedPose> truth_poses;
  for (std::size_t k = 0; k < times.size(); ++k) {
    report("frames", k, times.size());
    const std::string name = frame_name(k);
    const double t_k = times[k];
    std::string scan_name;  // empty in a lidar_blackout: no scan, no labels, no packets
    std::size_t* occluded = nullptr;
    if (const Fault* occlusion = active(FaultType::kLidarOcclusion, t_k)) {
      occluded = &records[static_cast<std::size_t>(occlusion - config.faults.data())].truck_points;
    }
    if (config.lidar_continuous) {
      // The stream's revolutions up to this frame's (none while the LiDAR is blacked out).
      for (; next_revolution <= frame_revolution[k]; ++next_revolution) {
        const std::uint64_t r = next_revolution;
        const double t_rev = static_cast<double>(r) * revolution_s;
        if (active(FaultType::kLidarBlackout, t_rev)) continue;
        const bool frame = r == frame_revolution[k];
        const LidarScan scan = lidar_scan(t_rev, r, frame ? occluded : nullptr);
        if (pcap) pcap->write(scan, config.lidar.rotation_hz);
        if (config.write_scans_all) {
          const std::string all = "scans_all/" + frame_name(r) + ".pcd";
          write_pcd(out.path("sensor/" + all), scan);
          char row[96];
          std::snprintf(row, sizeof row, "%llu,%.6f,%s\n", static_cast<unsigned long long>(r),
                        t_rev, all.c_str());
          scans_all_csv << row;
        }
        if (!frame) continue;
        scan_name = "scans/" + name + ".pcd";
        write_pcd(out.path("sensor/" + scan_name), scan);
        write_semantickitti_labels(out.path("truth/labels/" + name + ".label"), scan,
                                   actors ? &moving_instances : nullptr);
        summary.num_points += scan.points.size();
      }
    } else if (!active(FaultType::kLidarBlackout, t_k)) {
      const LidarScan scan = lidar_scan(t_k, k, occluded);
      scan_name = "scans/" + name + ".pcd";
      write_pcd(out.path("sensor/" + scan_name), scan);
      write_semantickitti_labels(out.path("truth/labels/" + name + ".label"), scan,
                                 actors ? &moving_instances : nullptr);
      if (pcap) pcap->write(scan, config.lidar.rotation_hz);
      summary.num_points += scan.points.size();
    }
    const Eigen::Isometry3d T_wb = T_world_base(t_k);
    truth_poses.push_back({t_k, T_wb});
    if (actors) append_actor_rows(*actors, k, t_k, actors_csv);
    std::string image_name;  // empty without a camera or in a camera_blackout
    if (camera && !active(FaultType::kCameraBlackout, t_k)) {
      image_name =
          write_camera_frame(out, config, *camera, actors ? &*actors : nullptr, T_wb, name, t_k);
    }
    char row[160];
    std::snprintf(row, sizeof row, "%zu,%.6f,%s,%s\n", k, t_k, scan_name.c_str(),
                  image_name.c_str());
    frames_csv << row;
  }
  if (pcap) pcap->close();
  summary.num_frames = times.size();
  report("frames", times.size(), times.size());

  // Trajectories: GPS-free SLAM (sensor), truth and GPS (truth).
  report("write", 0, 1);
  write_trajectories(out, config, motion, times, truth_poses, &records);
  write_text(out.path("sensor/frames.csv"), frames_csv.str());
  write_text(out.path("sensor/calibration.yaml"), calibration_yaml(config));
  write_text(out.path("truth/changes.yaml"), changes_yaml(config, mission.changes));
  write_semantickitti_yaml(out.path("truth/labels.yaml"), actors.has_value());
  if (actors) write_text(out.path("truth/actors.csv"), actors_csv.str());
  if (config.write_scans_all) write_text(out.path("sensor/scans_all.csv"), scans_all_csv.str());
  write_text(out.path("truth/faults.yaml"), faults_yaml(config.faults, records));
  write_text(out.path("dataset.yaml"),
             dataset_yaml(config, times.size(), motion.length_m(), summary.num_triangles));
  out.commit();
  report("write", 1, 1);
  summary.seconds_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace sim
