#include "scenario_yaml.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

namespace ugvreg {
namespace fs = std::filesystem;

namespace {

// A YAML mapping read strictly: every key must be consumed by a getter, else finish() throws.
class Section {
 public:
  Section(YAML::Node node, std::string path, const fs::path& file) : node_(std::move(node)), path_(std::move(path)), file_(file) {
    if (node_ && node_.IsNull()) node_ = YAML::Node(YAML::NodeType::Undefined);
    if (node_.IsDefined() && !node_.IsMap()) fail(path_, "must be a mapping");
  }
  ~Section() noexcept(false) {
    if (std::uncaught_exceptions() == 0) finish();
  }

  template <typename T>
  void get(const std::string& key, T& value) {
    used_.insert(key);
    const YAML::Node c = child(key);
    if (!c) return;
    try {
      value = c.as<T>();
    } catch (const YAML::Exception&) {
      fail(key, "has the wrong type");
    }
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(value)) fail(key, "is not finite");
    }
  }
  void get_seed(const std::string& key, std::uint64_t& value) {
    long long v = static_cast<long long>(value);
    get(key, v);
    if (v < 0) fail(key, "must be >= 0");
    value = static_cast<std::uint64_t>(v);
  }
  void get_float(const std::string& key, float& value) {
    double v = value;
    get(key, v);
    value = static_cast<float>(v);
  }
  bool has(const std::string& key) const { return static_cast<bool>(child(key)); }
  Section sub(const std::string& key) {
    used_.insert(key);
    return Section(child(key), path_.empty() ? key : path_ + "." + key, file_);
  }
  YAML::Node raw(const std::string& key) {
    used_.insert(key);
    return child(key);
  }
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const {
    const std::string where = path_.empty() ? key : (key == path_ ? key : path_ + "." + key);
    throw ConfigError(file_.string() + ": '" + where + "' " + problem);
  }
  void finish() const {
    if (!node_.IsDefined()) return;
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (!used_.count(key)) fail(key, "is not a known key");
    }
  }

 private:
  // Const access: yaml-cpp's non-const operator[] would insert the key.
  YAML::Node child(const std::string& key) const {
    if (!node_.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& n = node_;
    const YAML::Node c = n[key];
    return c && !c.IsNull() ? c : YAML::Node(YAML::NodeType::Undefined);
  }

  YAML::Node node_;
  std::string path_;
  const fs::path& file_;
  std::set<std::string> used_;
};

sim::Season parse_season(Section& s, const std::string& key, sim::Season fallback) {
  std::string name;
  s.get(key, name);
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
  std::vector<float> gain;
  s.get("colour_gain", gain);
  if (!gain.empty()) {
    if (gain.size() != 3) s.fail("colour_gain", "needs 3 values");
    a.colour_gain = Eigen::Vector3f(gain[0], gain[1], gain[2]);
  }
  long long texture_seed = static_cast<long long>(a.texture_seed);
  s.get("texture_seed", texture_seed);
  a.texture_seed = static_cast<std::uint64_t>(texture_seed);
  return a;
}

void parse_scene(Section s, const fs::path& file, sim::SimulationConfig& c) {
  std::string scene_file;
  s.get("file", scene_file);
  if (!scene_file.empty()) {
    c.scene_file = file.parent_path() / scene_file;
    if (!fs::exists(c.scene_file)) s.fail("file", "names a missing file: " + c.scene_file.string());
    if (s.has("generate")) s.fail("generate", "cannot be combined with 'file'");
    return;
  }
  Section g = s.sub("generate");
  sim::SceneGeneratorConfig& gc = c.generator;
  g.get_seed("seed", gc.seed);
  g.get_float("size_m", gc.size_m);
  g.get_float("road_width_m", gc.road_width_m);
  g.get_float("block_min_m", gc.block_min_m);
  g.get_float("block_max_m", gc.block_max_m);
  g.get_float("park_fraction", gc.park_fraction);
  g.get_float("lawn_fraction", gc.lawn_fraction);
  g.get_float("building_min_height_m", gc.building_min_height_m);
  g.get_float("building_max_height_m", gc.building_max_height_m);
  g.get("num_arcades", gc.num_arcades);
  g.get_float("street_tree_spacing_m", gc.street_tree_spacing_m);
  g.get_float("lawn_tree_density_per_ha", gc.lawn_tree_density_per_ha);
  g.get("num_vehicles", gc.num_vehicles);
  g.get("num_containers", gc.num_containers);
}

void parse_route(Section s, sim::SimulationConfig& c) {
  if (const YAML::Node w = s.raw("waypoints_m")) {
    try {
      for (const auto& p : w.as<std::vector<std::vector<double>>>()) {
        if (p.size() != 2 || !std::isfinite(p[0]) || !std::isfinite(p[1])) s.fail("waypoints_m", "entries must be [x, y]");
        c.waypoints_m.emplace_back(p[0], p[1]);
      }
    } catch (const YAML::Exception&) {
      s.fail("waypoints_m", "must be a list of [x, y]");
    }
  }
  Section streets = s.sub("streets");
  streets.get("length_m", c.street_route_length_m);
  streets.get_seed("seed", c.route_seed);
  s.get("speed_mps", c.speed_mps);
  s.get("corner_radius_m", c.corner_radius_m);
}

void parse_changes(Section s, sim::StructuralChangeConfig& ch) {
  s.get("move", ch.move_count);
  s.get_float("move_distance_m", ch.move_distance_m);
  s.get("remove", ch.remove_count);
  s.get("add", ch.add_count);
  s.get("remove_ids", ch.remove_ids);
  s.get_seed("seed", ch.seed);
  std::vector<float> region;
  s.get("region_m", region);
  if (!region.empty()) {
    if (region.size() != 4) s.fail("region_m", "needs [xmin, ymin, xmax, ymax]");
    ch.region_m = Eigen::AlignedBox2f(Eigen::Vector2f(region[0], region[1]), Eigen::Vector2f(region[2], region[3]));
  }
}

void parse_localizer(Section s, localizer::LocalizerConfig& l) {
  std::string method;
  s.get("method", method);
  if (method == "range") l.method = localizer::Method::kRange;
  else if (method == "range-semantic" || method.empty()) l.method = localizer::Method::kRangeSemantic;
  else s.fail("method", "must be range or range-semantic");
  s.get("num_lines", l.descriptor.num_lines);
  s.get("max_range_m", l.descriptor.max_range_m);
  s.get("range_threshold_m", l.score.range_threshold_m);
  s.get("semantic_weight", l.score.semantic_weight);
  s.get("passed_threshold_m", l.score.passed_threshold_m);
  s.get("surface_gating", l.surface_gating);
  s.get("crown_base_m", l.canopy.crown_base_m);
  s.get("num_particles", l.particle_filter.num_particles);
  s.get("lambda_px", l.particle_filter.lambda_px);
  s.get("prior_sigma_scale", l.particle_filter.prior_sigma_scale);
  s.get("ransac_iterations", l.ransac.iterations);
  s.get("ransac_inlier_threshold_m", l.ransac.inlier_threshold_m);
  s.get("ransac_with_scale", l.ransac.with_scale);
  s.get("ransac_min_inliers", l.ransac.min_inliers);
  s.get("min_frames_for_prior", l.min_frames_for_prior);
}

}  // namespace

Scenario load_scenario(const fs::path& file) {
  if (!fs::exists(file)) throw ConfigError(file.string() + ": file not found");
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": malformed YAML: " + e.what());
  }
  if (!root.IsMap()) throw ConfigError(file.string() + ": a scenario must be a YAML mapping");
  Scenario sc;
  sim::SimulationConfig& c = sc.simulation;
  {
    Section top(root, "", file);
    std::string format;
    top.get("format", format);
    if (format != "ugvreg-scenario-1") top.fail("format", "must be 'ugvreg-scenario-1'");
    top.get("name", c.name);
    top.get_seed("seed", c.seed);
    parse_scene(top.sub("scene"), file, c);
    parse_route(top.sub("route"), c);
    Section frames = top.sub("frames");
    frames.get("period_s", c.frame_period_s);
    Section lidar = top.sub("lidar");
    lidar.get("rotation_hz", c.lidar.rotation_hz);
    lidar.get_float("range_noise_sigma_m", c.lidar.range_noise_sigma_m);
    lidar.get_float("dropout_probability", c.lidar.dropout_probability);
    lidar.get_float("max_range_m", c.lidar.max_range_m);
    Section camera = top.sub("camera");
    int width = c.robot.camera.width_px, height = c.robot.camera.height_px;
    double hfov = 90.0;
    camera.get("width_px", width);
    camera.get("height_px", height);
    camera.get("hfov_deg", hfov);
    camera.get("enabled", c.robot.render_camera);
    if (!(hfov > 10.0 && hfov < 170.0)) camera.fail("hfov_deg", "must be in (10, 170)");
    c.robot.camera = sim::PinholeCamera::from_hfov(width, height, hfov);
    Section slam = top.sub("slam");
    slam.get("scale_error", c.slam.scale_error);
    slam.get("heading_walk_rad_per_sqrt_m", c.slam.heading_walk_rad_per_sqrt_m);
    slam.get("position_noise_m_per_sqrt_m", c.slam.position_noise_m_per_sqrt_m);
    Section gps = top.sub("gps");
    gps.get("sigma_m", c.gps.sigma_m);
    gps.get("correlation_time_s", c.gps.correlation_time_s);
    Section aerial = top.sub("aerial");
    aerial.get("resolution_m", c.aerial_resolution_m);
    Section dem = aerial.sub("dem");
    dem.get("photogrammetric", c.dem.photogrammetric);
    dem.get_float("edge_smoothing_px", c.dem.edge_smoothing_px);
    dem.get_float("noise_sigma_m", c.dem.noise_sigma_m);
    dem.get_float("hole_fraction", c.dem.hole_fraction);
    c.flight_appearance = parse_appearance(top.sub("flight"));
    c.mission_appearance = parse_appearance(top.sub("mission"));
    parse_changes(top.sub("changes"), c.changes);
    parse_localizer(top.sub("localizer"), sc.localizer);
  }
  std::string why;
  if (!c.IsValid(&why)) throw ConfigError(file.string() + ": " + why);
  if (!sc.localizer.IsValid(&why)) throw ConfigError(file.string() + ": localizer: " + why);
  return sc;
}

}  // namespace ugvreg
