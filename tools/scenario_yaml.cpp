#include "scenario_yaml.hpp"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "sim/scene_io.hpp"
#include "yaml_section.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

namespace {

using yaml::Section;

// Limits of the scenario file itself and of the localizer settings (docs/SCENARIOS.md "Limits");
// the simulation's are sim::k* (simulate.hpp, trajectory.hpp, scene_io.hpp).
constexpr std::uintmax_t kMaxScenarioBytes = 4u << 20;
constexpr std::size_t kMaxNameBytes = 256;
constexpr int kMaxParticles = 1000000;
constexpr int kMaxRansacIterations = 1000000;
constexpr int kMaxRansacMinInliers = 100000;
constexpr int kMaxFramesForPrior = 100000;
constexpr int kMaxDescriptorLines = 64;
constexpr int kMaxRegionPx = 1000000;
constexpr int kMaxArcades = 1000;
constexpr int kMaxChangeCount = static_cast<int>(sim::kMaxSceneObjects);

sim::Season parse_season(Section& s, const std::string& key, sim::Season fallback) {
  std::string name;
  s.get_string(key, name);
  if (name.empty()) return fallback;
  if (name == "summer") return sim::Season::kSummer;
  if (name == "autumn") return sim::Season::kAutumn;
  if (name == "winter") return sim::Season::kWinter;
  s.fail(key, "must be summer, autumn or winter");
}

sim::Appearance parse_appearance(Section s) {
  sim::Appearance a;
  a.season = parse_season(s, "season", a.season);
  s.get_float("sun_azimuth_deg", a.sun_azimuth_deg);
  s.get_float("sun_elevation_deg", a.sun_elevation_deg);
  s.get_float("overcast", a.overcast);
  if (const auto gain = s.get_numbers("colour_gain", 3, "[r, g, b]")) {
    a.colour_gain = Eigen::Vector3d((*gain)[0], (*gain)[1], (*gain)[2]).cast<float>();
  }
  s.get_seed("texture_seed", a.texture_seed);
  return a;
}

void parse_scene(Section s, const fs::path& file, sim::SimulationConfig& c) {
  std::string scene_file;
  s.get_string("file", scene_file);
  if (!scene_file.empty()) {
    c.scene_file = file.parent_path() / scene_file;
    std::error_code ec;
    if (!fs::exists(c.scene_file, ec))
      s.fail("file", "names a missing file: " + c.scene_file.string());
    if (!fs::is_regular_file(c.scene_file, ec))
      s.fail("file", "names something that is not a file: " + c.scene_file.string());
    if (s.has("generate")) s.fail("generate", "cannot be combined with 'file'");
    return;
  }
  Section g = s.sub("generate");
  sim::SceneGeneratorConfig& gc = c.generator;
  g.get_seed("seed", gc.seed);
  g.get_float("size_m", gc.size_m);
  {
    std::string layout;
    g.get_string("layout", layout);
    if (layout == "organic")
      gc.layout = sim::SiteLayout::kOrganic;
    else if (!layout.empty() && layout != "grid")
      g.fail("layout", "must be grid or organic");
  }
  g.get_float("max_grade", gc.max_grade);
  g.get_float("parking_fraction", gc.parking_fraction);
  g.get_float("plaza_fraction", gc.plaza_fraction);
  g.get_int("num_cul_de_sacs", gc.num_cul_de_sacs, 0, 1000);
  g.get_float("road_width_m", gc.road_width_m);
  g.get_float("block_min_m", gc.block_min_m);
  g.get_float("block_max_m", gc.block_max_m);
  g.get_float("park_fraction", gc.park_fraction);
  g.get_float("lawn_fraction", gc.lawn_fraction);
  g.get_float("building_min_height_m", gc.building_min_height_m);
  g.get_float("building_max_height_m", gc.building_max_height_m);
  g.get_int("num_arcades", gc.num_arcades, 0, kMaxArcades);
  g.get_float("street_tree_spacing_m", gc.street_tree_spacing_m);
  g.get_float("lawn_tree_density_per_ha", gc.lawn_tree_density_per_ha);
  g.get_int("num_vehicles", gc.num_vehicles, 0, sim::kMaxGeneratedVehicles);
  g.get_int("num_containers", gc.num_containers, 0, sim::kMaxGeneratedContainers);
  if (!(gc.size_m >= 20.0f && gc.size_m <= sim::kMaxSiteSize_m)) {
    g.fail("size_m",
           "must be in [20, " + std::to_string(static_cast<int>(sim::kMaxSiteSize_m)) + "]");
  }
  // The generator's ground grid has at most 4000 tiles a side: above a 4 km site they grow.
  if (gc.size_m > 4000.0f * gc.ground_cell_m) gc.ground_cell_m = gc.size_m / 4000.0f * 1.0001f;
}

void parse_route(Section s, sim::SimulationConfig& c) {
  c.waypoints_m = s.get_points("waypoints_m", sim::kMaxRouteWaypoints);
  if (s.has("waypoints_m") && c.waypoints_m.size() < 2)
    s.fail("waypoints_m", "needs at least 2 waypoints");
  if (!c.waypoints_m.empty() && s.has("streets"))
    s.fail("streets", "cannot be combined with 'waypoints_m'");
  {
    Section streets = s.sub("streets");
    streets.get_double("length_m", c.street_route_length_m);
    streets.get_seed("seed", c.route_seed);
    if (!(c.street_route_length_m > 0.0 && c.street_route_length_m <= sim::kMaxRouteLength_m)) {
      streets.fail(
          "length_m",
          "must be in (0, " + std::to_string(static_cast<int>(sim::kMaxRouteLength_m)) + "] m");
    }
  }
  s.get_double("speed_mps", c.speed_mps);
  s.get_double("corner_radius_m", c.corner_radius_m);
}

void parse_changes(Section s, sim::StructuralChangeConfig& ch) {
  s.get_int("move", ch.move_count, 0, kMaxChangeCount);
  s.get_float("move_distance_m", ch.move_distance_m);
  s.get_int("remove", ch.remove_count, 0, kMaxChangeCount);
  s.get_int("add", ch.add_count, 0, sim::kMaxAddedObstacles);
  ch.remove_ids = s.get_strings("remove_ids", sim::kMaxSceneObjects);
  s.get_seed("seed", ch.seed);
  if (const auto r = s.get_numbers("region_m", 4, "[xmin, ymin, xmax, ymax]")) {
    const std::vector<double>& b = *r;
    if (!(b[0] < b[2] && b[1] < b[3])) s.fail("region_m", "needs xmin < xmax and ymin < ymax");
    ch.region_m = Eigen::AlignedBox2f(Eigen::Vector2d(b[0], b[1]).cast<float>(),
                                      Eigen::Vector2d(b[2], b[3]).cast<float>());
  }
}

void parse_localizer(Section s, localizer::LocalizerConfig& l) {
  std::string method;
  s.get_string("method", method);
  if (method == "range")
    l.method = localizer::Method::kRange;
  else if (method == "range-semantic" || method.empty())
    l.method = localizer::Method::kRangeSemantic;
  else
    s.fail("method", "must be range or range-semantic");
  // Every LocalizerConfig setting but the tracker (a variant: `run` runs both, `localize
  // --tracker` picks one) and descriptor_cache_dir (the tools' --cache option);
  // docs/SCENARIOS.md "The localizer's settings" lists them. The values are checked once the
  // whole file is read, by LocalizerConfig::IsValid.
  s.get_int("num_lines", l.descriptor.num_lines, 1, kMaxDescriptorLines);
  s.get_double("max_range_m", l.descriptor.max_range_m);
  s.get_double("range_quantum_m", l.descriptor.range_quantum_m);
  s.get_double("range_threshold_m", l.score.range_threshold_m);
  std::string weighting;
  s.get_string("semantic_weighting", weighting);
  if (weighting == "paper")
    l.score.semantic_weighting = localizer::SemanticWeighting::kPaper;
  else if (weighting == "fixed" || weighting.empty())
    l.score.semantic_weighting = localizer::SemanticWeighting::kFixed;
  else
    s.fail("semantic_weighting", "must be fixed or paper (the paper's N / v)");
  s.get_double("semantic_weight", l.score.semantic_weight);
  s.get_double("passed_threshold_m", l.score.passed_threshold_m);
  s.get_bool("surface_gating", l.surface_gating);
  s.get_double("crown_base_m", l.canopy.crown_base_m);
  s.get_double("lidar_max_elevation_deg", l.canopy.lidar_max_elevation_deg);
  s.get_double("label_halo_px", l.label_halo_px);
  {
    Section d = s.sub("dem_ground");
    d.get_double("edge_step_m", l.dem_ground.edge_step_m);
    d.get_double("grow_step_m", l.dem_ground.grow_step_m);
    d.get_int("min_region_px", l.dem_ground.min_region_px, 0, kMaxRegionPx);
    d.get_double("edge_band_px", l.dem_ground.edge_band_px);
  }
  {
    Section o = s.sub("scan_obstacles");
    o.get_double("cell_m", l.scan_obstacles.cell_m);
    o.get_double("step_m", l.scan_obstacles.step_m);
    o.get_double("max_range_m", l.scan_obstacles.max_range_m);
    o.get_double("min_range_m", l.scan_obstacles.min_range_m);
  }
  s.get_int("num_particles", l.particle_filter.num_particles, 1, kMaxParticles);
  s.get_double("lambda_px", l.particle_filter.lambda_px);
  s.get_double("prior_sigma_scale", l.particle_filter.prior_sigma_scale);
  s.get_int("ransac_iterations", l.ransac.iterations, 1, kMaxRansacIterations);
  s.get_double("ransac_inlier_threshold_m", l.ransac.inlier_threshold_m);
  s.get_bool("ransac_with_scale", l.ransac.with_scale);
  s.get_int("ransac_min_inliers", l.ransac.min_inliers, 2, kMaxRansacMinInliers);
  s.get_double("ransac_min_sample_separation_m", l.ransac.min_sample_separation_m);
  s.get_double("ransac_residual_floor_m", l.ransac.residual_floor_m);
  s.get_int("min_frames_for_prior", l.min_frames_for_prior, 2, kMaxFramesForPrior);
  s.get_double("relocalize_sigmas", l.relocalize_sigmas);
  {
    Section g = s.sub("grid");
    localizer::GridTrackerConfig& c = l.grid;
    g.get_int("cell_px", c.cell_px, 1, 64);
    g.get_int("num_headings", c.num_headings, 4, 720);
    g.get_double("score_beta_range", c.score_beta_range);
    g.get_double("score_beta_semantic", c.score_beta_semantic);
    g.get_double("score_cap", c.score_cap);
    g.get_double("heading_sigma_deg", c.heading_sigma_deg);
    g.get_double("heading_floor", c.heading_floor);
    g.get_double("motion_sigma_m", c.motion_sigma_m);
    g.get_double("motion_sigma_per_m", c.motion_sigma_per_m);
    g.get_double("heading_drift_deg_per_sqrt_m", c.heading_drift_deg_per_sqrt_m);
    g.get_double("uniform_mix", c.uniform_mix);
    g.get_double("widen_mix", c.widen_mix);
    g.get_double("max_speed_mps", c.max_speed_mps);
    g.get_double("max_yaw_rate_dps", c.max_yaw_rate_dps);
    g.get_double("cluster_radius_m", c.cluster_radius_m);
    g.get_double("tracking_mass", c.tracking_mass);
    g.get_double("max_tracking_sigma_m", c.max_tracking_sigma_m);
    g.get_double("lost_score_gap", c.lost_score_gap);
    g.get_int("confirm_frames", c.confirm_frames, 1, 1000);
    g.get_double("reacquire_mass", c.reacquire_mass);
    g.get_double("jump_m", c.jump_m);
    g.get_double("window_m", c.window_m);
    g.get_double("window_mass", c.window_mass);
  }
}

// faults: a list of {type: ..., t_s: ..., ...} (docs/SCENARIOS.md "Faults"). Each entry's keys
// are those of its type; the values are checked here with the entry's line (Fault::IsValid), the
// time line once the whole scenario is read (SimulationConfig::IsValid).
void parse_faults(Section& top, const fs::path& file, std::vector<sim::Fault>& faults) {
  const std::vector<YAML::Node> entries =
      top.get_list("faults", sim::kMaxFaults, "a list of faults");
  for (std::size_t i = 0; i < entries.size(); ++i) {
    Section f(entries[i], top.full_key("faults[" + std::to_string(i) + "]"), file);
    sim::Fault fault;
    f.require("type");
    std::string type;
    f.get_string("type", type);
    const std::optional<sim::FaultType> t = sim::fault_type_from_name(type);
    if (!t) f.fail("type", "must be one of " + sim::fault_type_names() + ", not '" + type + "'");
    fault.type = *t;
    f.require("t_s");
    f.get_double("t_s", fault.t_s);
    std::string keys = "type, t_s";
    switch (fault.type) {
      case sim::FaultType::kKidnap:
        f.require("waypoints_m");
        fault.waypoints_m = f.get_points("waypoints_m", sim::kMaxRouteWaypoints);
        keys += ", waypoints_m";
        break;
      case sim::FaultType::kSlamReset:
        break;
      case sim::FaultType::kSlamJump:
        f.get_double("step_m", fault.step_m);
        f.get_double("direction_deg", fault.direction_deg);
        f.get_double("yaw_deg", fault.yaw_deg);
        keys += ", step_m, direction_deg, yaw_deg";
        break;
      case sim::FaultType::kLidarBlackout:
      case sim::FaultType::kCameraBlackout:
        f.require("duration_s");
        f.get_double("duration_s", fault.duration_s);
        keys += ", duration_s";
        break;
      case sim::FaultType::kLidarOcclusion:
        for (const char* k : {"duration_s", "centre_deg", "width_deg", "distance_m"}) f.require(k);
        f.get_double("duration_s", fault.duration_s);
        f.get_double("centre_deg", fault.centre_deg);
        f.get_double("width_deg", fault.width_deg);
        f.get_double("distance_m", fault.distance_m);
        f.get_double("height_m", fault.height_m);
        keys += ", duration_s, centre_deg, width_deg, distance_m, height_m";
        break;
    }
    f.set_unknown_key_hint("of a " + type + " fault (its keys: " + keys + ")");
    f.finish();  // unknown keys before values
    std::string why, key;
    if (!fault.IsValid(&why, &key)) f.fail(key, why);
    faults.push_back(std::move(fault));
  }
}

void parse_name(Section& top, std::string& name) {
  top.get_string("name", name);
  if (name.size() > kMaxNameBytes)
    top.fail("name", "is longer than " + std::to_string(kMaxNameBytes) + " bytes");
  for (const char ch : name) {
    const unsigned char u = static_cast<unsigned char>(ch);
    if ((u < 0x20 && ch != '\n' && ch != '\t') || u == 0x7f)
      top.fail("name", "contains a control character");
  }
}

// lidar: the HDL-32E's settings (docs/SCENARIOS.md).
void parse_lidar(Section lidar, sim::SimulationConfig& c) {
  lidar.get_double("rotation_hz", c.lidar.rotation_hz);
  lidar.get_float("range_noise_sigma_m", c.lidar.range_noise_sigma_m);
  lidar.get_float("dropout_probability", c.lidar.dropout_probability);
  lidar.get_float("max_range_m", c.lidar.max_range_m);
  if (!(c.lidar.max_range_m > c.lidar.min_range_m &&
        c.lidar.max_range_m <= sim::kMaxLidarRange_m)) {
    lidar.fail("max_range_m", "must be > min_range_m and <= " +
                                  std::to_string(static_cast<int>(sim::kMaxLidarRange_m)) +
                                  " (an HDL-32E packet holds at most 65535 x 2 mm)");
  }
  lidar.get_bool("continuous", c.lidar_continuous);
  lidar.get_bool("scans_all", c.write_scans_all);
  lidar.get_int("sub_rays", c.lidar.sub_rays, 1, sim::kHdl32eMaxSubRays);
  lidar.get_float("divergence_mrad", c.lidar.divergence_mrad);
  if (!(c.lidar.divergence_mrad > 0.0f && c.lidar.divergence_mrad <= 20.0f))
    lidar.fail("divergence_mrad", "must be in (0, 20]");
  std::string mode = sim::hdl32e_return_mode_name(c.lidar.return_mode);
  lidar.get_string("return_mode", mode);
  if (mode == "strongest") {
    c.lidar.return_mode = sim::Hdl32eReturnMode::kStrongest;
  } else if (mode == "last") {
    c.lidar.return_mode = sim::Hdl32eReturnMode::kLast;
  } else if (mode == "dual") {
    c.lidar.return_mode = sim::Hdl32eReturnMode::kDual;
  } else {
    lidar.fail("return_mode", "must be strongest, last or dual, not '" + mode.substr(0, 40) + "'");
  }
}

// actors: moving vehicles, cyclists and pedestrians.
void parse_actors(Section actors, sim::SimulationConfig& c) {
  actors.get_int("vehicles", c.actors.vehicles, 0, sim::kMaxActorsPerKind);
  actors.get_int("cyclists", c.actors.cyclists, 0, sim::kMaxActorsPerKind);
  actors.get_int("pedestrians", c.actors.pedestrians, 0, sim::kMaxActorsPerKind);
  actors.get_double("vehicle_speed_mps", c.actors.vehicle_speed_mps);
  actors.get_double("cyclist_speed_mps", c.actors.cyclist_speed_mps);
  actors.get_double("pedestrian_speed_mps", c.actors.pedestrian_speed_mps);
  for (const auto& [key, v] : {std::pair{"vehicle_speed_mps", c.actors.vehicle_speed_mps},
                               {"cyclist_speed_mps", c.actors.cyclist_speed_mps},
                               {"pedestrian_speed_mps", c.actors.pedestrian_speed_mps}}) {
    if (!(v > 0.0 && v <= 30.0)) actors.fail(key, "must be in (0, 30]");
  }
}

// camera: the UGV camera's image size and field of view.
void parse_camera(Section camera, sim::SimulationConfig& c) {
  int width = c.robot.camera.width_px, height = c.robot.camera.height_px;
  double hfov = 90.0;
  camera.get_int("width_px", width, sim::kMinImageSide_px, sim::kMaxImageSide_px);
  camera.get_int("height_px", height, sim::kMinImageSide_px, sim::kMaxImageSide_px);
  camera.get_double("hfov_deg", hfov);
  camera.get_bool("enabled", c.robot.render_camera);
  if (!(hfov > 10.0 && hfov < 170.0)) camera.fail("hfov_deg", "must be in (10, 170)");
  c.robot.camera = sim::PinholeCamera::from_hfov(width, height, hfov);
}

// slam, gps, aerial: the odometry's drift, the GPS's noise, the map's resolution and DEM.
void parse_slam_gps_aerial(Section& top, sim::SimulationConfig& c) {
  {
    Section slam = top.sub("slam");
    slam.get_double("scale_error", c.slam.scale_error);
    slam.get_double("heading_walk_rad_per_sqrt_m", c.slam.heading_walk_rad_per_sqrt_m);
    slam.get_double("position_noise_m_per_sqrt_m", c.slam.position_noise_m_per_sqrt_m);
  }
  {
    Section gps = top.sub("gps");
    gps.get_double("sigma_m", c.gps.sigma_m);
    gps.get_double("correlation_time_s", c.gps.correlation_time_s);
  }
  {
    Section aerial = top.sub("aerial");
    aerial.get_double("resolution_m", c.aerial_resolution_m);
    Section dem = aerial.sub("dem");
    dem.get_bool("photogrammetric", c.dem.photogrammetric);
    dem.get_float("edge_smoothing_px", c.dem.edge_smoothing_px);
    dem.get_float("noise_sigma_m", c.dem.noise_sigma_m);
    dem.get_float("hole_fraction", c.dem.hole_fraction);
  }
}

// The scenario file as YAML, its size bounded before it is parsed.
YAML::Node read_yaml(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) throw ConfigError(file.string() + ": file not found");
  if (!fs::is_regular_file(file, ec)) throw ConfigError(file.string() + ": not a regular file");
  const std::uintmax_t bytes = fs::file_size(file, ec);
  if (ec) throw ConfigError(file.string() + ": cannot read its size: " + ec.message());
  if (bytes > kMaxScenarioBytes) {
    throw ConfigError(file.string() + ": " + std::to_string(bytes) +
                      " bytes, more than the limit of " + std::to_string(kMaxScenarioBytes >> 20) +
                      " MiB for a scenario");
  }
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::DeepRecursion& e) {  // its own message says "bad file"
    throw ConfigError(file.string() + ": malformed YAML: nested too deeply (" +
                      std::to_string(e.depth()) + " levels, line " +
                      std::to_string(e.mark.line + 1) + ")");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": malformed YAML: " + e.what());
  }
}

}  // namespace

Scenario load_scenario(const fs::path& file) {
  const YAML::Node root = read_yaml(file);
  if (!root.IsMap()) throw ConfigError(file.string() + ": a scenario must be a YAML mapping");
  Scenario sc;
  sim::SimulationConfig& c = sc.simulation;
  try {
    Section top(root, "", file);
    std::string format;
    top.get_string("format", format);
    if (format != "ugvreg-scenario-1") top.fail("format", "must be 'ugvreg-scenario-1'");
    parse_name(top, c.name);
    top.get_seed("seed", c.seed);
    parse_scene(top.sub("scene"), file, c);
    parse_route(top.sub("route"), c);
    {
      Section frames = top.sub("frames");
      frames.get_double("period_s", c.frame_period_s);
    }
    parse_lidar(top.sub("lidar"), c);
    parse_actors(top.sub("actors"), c);
    parse_camera(top.sub("camera"), c);
    parse_slam_gps_aerial(top, c);
    c.flight_appearance = parse_appearance(top.sub("flight"));
    c.mission_appearance = parse_appearance(top.sub("mission"));
    parse_changes(top.sub("changes"), c.changes);
    parse_localizer(top.sub("localizer"), sc.localizer);
    parse_faults(top, file, c.faults);
  } catch (const YAML::Exception& e) {  // not expected: every access above is checked
    throw ConfigError(file.string() + ": YAML error: " + e.what());
  }
  std::string why;
  if (!c.IsValid(&why)) throw ConfigError(file.string() + ": " + why);
  if (!sc.localizer.IsValid(&why)) throw ConfigError(file.string() + ": localizer: " + why);
  if (!c.scene_file.empty()) {
    // The checks that need the scene file's site: waypoints inside it, the map's size.
    Eigen::AlignedBox2f site;
    try {
      site = sim::load_scene_bounds(c.scene_file);
    } catch (const std::runtime_error& e) {
      throw ConfigError(file.string() + ": 'scene.file': " + e.what());
    }
    if (!c.fits_site(site, &why))
      throw ConfigError(file.string() + ": " + why + " (bounds_m of " + c.scene_file.string() +
                        ")");
  }
  return sc;
}

}  // namespace ugvreg
