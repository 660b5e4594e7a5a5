#include "sim/training_export.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "sim/dataset_writer.hpp"
#include "sim/raycaster.hpp"
#include "sim/rng.hpp"
#include "sim/semantic_class.hpp"
#include "sim/simulate.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/constants.hpp"

namespace sim {
namespace fs = std::filesystem;

std::vector<Appearance> default_training_appearances() {
  auto make = [](Season s, float az, float el, float overcast, Eigen::Vector3f gain,
                 std::uint64_t tex) {
    Appearance a;
    a.season = s;
    a.sun_azimuth_deg = az;
    a.sun_elevation_deg = el;
    a.overcast = overcast;
    a.colour_gain = gain;
    a.texture_seed = tex;
    return a;
  };
  const Eigen::Vector3f one(1.0f, 1.0f, 1.0f);
  return {make(Season::kSummer, 135.0f, 45.0f, 0.0f, one, 11),
          make(Season::kSummer, 250.0f, 30.0f, 0.0f, Eigen::Vector3f(1.05f, 1.0f, 0.92f), 12),
          make(Season::kAutumn, 160.0f, 35.0f, 0.1f, one, 13),
          make(Season::kWinter, 190.0f, 25.0f, 0.0f, one, 14),
          make(Season::kSummer, 90.0f, 60.0f, 0.8f, Eigen::Vector3f(0.95f, 1.0f, 1.08f), 15),
          make(Season::kWinter, 120.0f, 40.0f, 0.6f, Eigen::Vector3f(1.0f, 1.0f, 1.05f), 16)};
}

SceneGeneratorConfig TrainingExportConfig::default_generator() {
  SceneGeneratorConfig g;
  g.num_vehicles = 16;
  g.num_containers = 3;
  return g;
}

bool TrainingExportConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (scene_seeds.empty()) return fail("scene_seeds must not be empty");
  if (!(size_m >= 40.0f && size_m <= 1000.0f)) return fail("size_m must be in [40, 1000]");
  SceneGeneratorConfig g = generator;
  g.size_m = size_m;
  if (!g.IsValid(&sub)) return fail("generator: " + sub);
  if (!(resolution_m >= 0.05 && resolution_m <= 5.0))
    return fail("resolution_m must be in [0.05, 5]");
  if (aerial_tiles_per_scene < 0 || ground_images_per_scene < 0 || lawn_images_per_scene < 0)
    return fail("tile and image counts must be >= 0");
  if (tile_px < 16 || tile_px > 4096) return fail("tile_px must be in [16, 4096]");
  if (!dem.IsValid(&sub)) return fail("dem: " + sub);
  if (!(shadow_ratio > 0.0 && shadow_ratio < 1.0)) return fail("shadow_ratio must be in (0, 1)");
  if (camera.width_px < 16 || camera.height_px < 16 || !(camera.fx_px > 0) || !(camera.fy_px > 0))
    return fail("camera intrinsics out of range");
  if (!(camera_height_m > 0.05 && camera_height_m < 10.0))
    return fail("camera_height_m must be in (0.05, 10)");
  if (appearances.empty()) return fail("appearances must not be empty");
  for (const Appearance& a : appearances)
    if (!a.IsValid(&sub)) return fail("appearance: " + sub);
  return true;
}

cv::Mat label_shadows(const cv::Mat& labels, const cv::Mat& rgb, const cv::Mat& rgb_overcast,
                      double ratio) {
  CV_Assert(labels.type() == CV_8U && rgb.type() == CV_8UC3 && rgb_overcast.type() == CV_8UC3);
  CV_Assert(labels.size() == rgb.size() && rgb.size() == rgb_overcast.size());
  cv::Mat out = labels.clone();
  auto luminance = [](const cv::Vec3b& bgr) {
    return 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2];
  };
  for (int r = 0; r < labels.rows; ++r) {
    for (int c = 0; c < labels.cols; ++c) {
      std::uint8_t& l = out.at<std::uint8_t>(r, c);
      const bool ground = l == static_cast<std::uint8_t>(SemanticClass::kRoad) ||
                          l == static_cast<std::uint8_t>(SemanticClass::kSidewalk) ||
                          l == static_cast<std::uint8_t>(SemanticClass::kGrass);
      const double lit = luminance(rgb.at<cv::Vec3b>(r, c)),
                   diffuse = luminance(rgb_overcast.at<cv::Vec3b>(r, c));
      if (ground && diffuse >= 8.0 && lit < ratio * diffuse) l = kShadowTrainingClass;
    }
  }
  return out;
}

namespace {

std::string numbered(std::size_t k, const char* suffix) {
  char text[64];
  std::snprintf(text, sizeof text, "%06zu_%s", k, suffix);
  return text;
}

const char* season_name(Season s) {
  return s == Season::kSummer ? "summer" : s == Season::kAutumn ? "autumn" : "winter";
}

std::string classes_yaml() {
  std::ostringstream y;
  y << "format: ugvreg-classes-1\nclasses:\n";
  char row[160];
  for (int i = 0; i < kNumSemanticClasses; ++i) {
    const ClassInfo& c = class_info(static_cast<SemanticClass>(i));
    std::snprintf(row, sizeof row, "  - {id: %d, name: %.*s, colour: [%d, %d, %d]}\n", i,
                  static_cast<int>(c.name.size()), c.name.data(), c.r, c.g, c.b);
    y << row;
  }
  y << "  - {id: " << int(kShadowTrainingClass)
    << ", name: shadow, colour: [40, 40, 60]}  # aerial only\n";
  return y.str();
}

// Appearance index of item k of scene s (tiles and images cycle through the appearances).
std::size_t appearance_of(const TrainingExportConfig& config, std::size_t s, std::size_t k) {
  return (s * 7 + k) % config.appearances.size();
}

struct Manifest {
  std::ostringstream csv;
  Manifest() { csv << "domain,index,scene_seed,appearance,season,rgb,dem,label\n"; }
  void add(const char* domain, std::size_t index, std::uint64_t scene_seed, std::size_t app,
           Season season, const std::string& rgb, const std::string& dem,
           const std::string& label) {
    csv << domain << ',' << index << ',' << scene_seed << ',' << app << ',' << season_name(season)
        << ',' << rgb << ',' << dem << ',' << label << '\n';
  }
};

// The tiles of one site: each appearance used by the site is rendered once, tiles are crops.
void export_aerial(const TrainingExportConfig& config, const FlatScene& flat, std::size_t s,
                   DatasetWriter& out, Manifest& manifest, TrainingExportSummary& summary) {
  const std::uint64_t scene_seed = config.scene_seeds[s];
  std::map<std::size_t, AerialProducts> renders;
  for (int k = 0; k < config.aerial_tiles_per_scene; ++k) {
    const std::size_t app = appearance_of(config, s, static_cast<std::size_t>(k));
    if (renders.count(app)) continue;
    const Appearance& a = config.appearances[app];
    AerialProducts p = render_aerial(flat, a, config.resolution_m, config.dem,
                                     hash_combine(config.seed, scene_seed * 31 + app));
    if (config.shadow_class && a.overcast <= 0.3f) {
      Appearance diffuse = a;
      diffuse.overcast = 1.0f;
      Renderer renderer(flat, diffuse);
      p.labels = label_shadows(p.labels, p.orthophoto, renderer.render_ortho(p.grid).rgb,
                               config.shadow_ratio);
    }
    renders.emplace(app, std::move(p));
  }
  for (int k = 0; k < config.aerial_tiles_per_scene; ++k) {
    const std::size_t app = appearance_of(config, s, static_cast<std::size_t>(k));
    const AerialProducts& p = renders.at(app);
    const int w = std::min(config.tile_px, p.orthophoto.cols),
              h = std::min(config.tile_px, p.orthophoto.rows);
    const std::uint64_t key = hash_combine(hash_combine(config.seed, scene_seed),
                                           0xA7000ull + static_cast<std::uint64_t>(k));
    const int x = static_cast<int>(to_unit(splitmix64(key)) * (p.orthophoto.cols - w + 1));
    const int y = static_cast<int>(to_unit(splitmix64(key + 1)) * (p.orthophoto.rows - h + 1));
    const cv::Rect roi(x, y, w, h);
    const std::size_t index = summary.aerial_tiles++;
    const std::string rgb = numbered(index, "rgb.png"), dem = numbered(index, "dem.tiff"),
                      label = numbered(index, "label.png");
    write_image(out.path("aerial/" + rgb), p.orthophoto(roi).clone());
    write_image(out.path("aerial/" + dem), p.dem_m(roi).clone());
    const cv::Mat labels = p.labels(roi).clone();
    summary.shadow_pixels +=
        static_cast<std::size_t>(cv::countNonZero(labels == kShadowTrainingClass));
    write_image(out.path("aerial/" + label), labels);
    manifest.add("aerial", index, scene_seed, app, config.appearances[app].season, "aerial/" + rgb,
                 "aerial/" + dem, "aerial/" + label);
  }
}

// T_world_camera of the robot's camera, the base standing on the ground (z = 0) at p, heading yaw.
Eigen::Isometry3d camera_pose_at(const TrainingExportConfig& config, const Eigen::Vector2d& p,
                                 double yaw_rad) {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  T_world_base.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_world_base.translation() << p.x(), p.y(), 0.0;
  Eigen::Isometry3d T_base_camera = RobotConfig::default_T_base_camera();
  T_base_camera.translation().z() = config.camera_height_m;
  return T_world_base * T_base_camera;
}

// A camera pose on a street: a random edge, a random point along it, a lateral offset within
// the road, heading along the edge in either direction; the base stands on the road (z = 0).
Eigen::Isometry3d street_camera_pose(const TrainingExportConfig& config,
                                     const StreetNetwork& streets, std::uint64_t key) {
  Rng rng(key);
  const auto& e = streets.edges[rng.below(streets.edges.size())];
  Eigen::Vector2d a = streets.nodes_m[static_cast<std::size_t>(e.first)].cast<double>();
  Eigen::Vector2d b = streets.nodes_m[static_cast<std::size_t>(e.second)].cast<double>();
  if (rng.uniform() < 0.5) std::swap(a, b);
  const Eigen::Vector2d dir = (b - a).normalized();
  const Eigen::Vector2d left(-dir.y(), dir.x());
  const double lateral = rng.uniform(-1.0, 1.0) * std::max(0.0, 0.5 * streets.road_width_m - 1.5);
  const Eigen::Vector2d p = a + rng.uniform(0.1, 0.9) * (b - a) + lateral * left;
  return camera_pose_at(config, p, std::atan2(dir.y(), dir.x()));
}

// A camera pose standing on lawn: a random point whose ground is grass at z ~ 0 with nothing
// within 2 m around (rays at 0.5 m height), heading at random; nullopt if 400 draws find none.
std::optional<Eigen::Isometry3d> lawn_camera_pose(const TrainingExportConfig& config,
                                                  const Raycaster& raycaster, std::uint64_t key) {
  Rng rng(key);
  for (int attempt = 0; attempt < 400; ++attempt) {
    const Eigen::Vector3f p(static_cast<float>(rng.uniform(2.0, config.size_m - 2.0)),
                            static_cast<float>(rng.uniform(2.0, config.size_m - 2.0)), 0.0f);
    const double yaw = rng.uniform(0.0, ugvreg::kTwoPi);
    const auto down = raycaster.intersect(p + Eigen::Vector3f(0.0f, 0.0f, 60.0f),
                                          Eigen::Vector3f(0.0f, 0.0f, -1.0f), 70.0f);
    if (!down || std::abs(60.0f - down->range_m) > 0.2f ||
        raycaster.triangle_class(down->triangle) != SemanticClass::kGrass)
      continue;
    bool clear = true;
    for (int k = 0; k < 16 && clear; ++k) {
      const float a = static_cast<float>(k * ugvreg::kPi / 8.0);
      clear = !raycaster.intersect(p + Eigen::Vector3f(0.0f, 0.0f, 0.5f),
                                   Eigen::Vector3f(std::cos(a), std::sin(a), 0.0f), 2.0f);
    }
    if (clear) return camera_pose_at(config, p.head<2>().cast<double>(), yaw);
  }
  return std::nullopt;
}

void export_ground(const TrainingExportConfig& config, const GeneratedSite& site,
                   const FlatScene& flat, std::size_t s, DatasetWriter& out, Manifest& manifest,
                   TrainingExportSummary& summary) {
  const int total = config.ground_images_per_scene + config.lawn_images_per_scene;
  if (site.streets.edges.empty() || total == 0) return;
  const std::uint64_t scene_seed = config.scene_seeds[s];
  std::optional<Raycaster> raycaster;
  if (config.lawn_images_per_scene > 0) raycaster.emplace(flat);
  // Poses first (images k >= ground_images_per_scene stand on lawn), then one Renderer per
  // appearance.
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < total; ++k) {
    const std::uint64_t key = hash_combine(hash_combine(config.seed, scene_seed),
                                           0x6700ull + static_cast<std::uint64_t>(k));
    std::optional<Eigen::Isometry3d> lawn;
    if (k >= config.ground_images_per_scene) lawn = lawn_camera_pose(config, *raycaster, key);
    poses.push_back(lawn ? *lawn : street_camera_pose(config, site.streets, key));
  }
  std::map<std::size_t, std::vector<int>> images_of_appearance;
  for (int k = 0; k < total; ++k)
    images_of_appearance[appearance_of(config, s, static_cast<std::size_t>(k) + 3)].push_back(k);
  std::vector<std::optional<CameraImage>> images(static_cast<std::size_t>(total));
  for (const auto& [app, ks] : images_of_appearance) {
    Renderer renderer(flat, config.appearances[app]);
    for (int k : ks)
      images[static_cast<std::size_t>(k)] =
          renderer.render_camera(poses[static_cast<std::size_t>(k)], config.camera);
  }
  for (int k = 0; k < total; ++k) {
    const std::size_t app = appearance_of(config, s, static_cast<std::size_t>(k) + 3);
    const std::size_t index = summary.ground_images++;
    const std::string rgb = numbered(index, "rgb.png"), label = numbered(index, "label.png");
    write_image(out.path("ground/" + rgb), images[static_cast<std::size_t>(k)]->rgb);
    write_image(out.path("ground/" + label), images[static_cast<std::size_t>(k)]->labels);
    manifest.add("ground", index, scene_seed, app, config.appearances[app].season, "ground/" + rgb,
                 "", "ground/" + label);
  }
}

}  // namespace

TrainingExportSummary export_training(
    const TrainingExportConfig& config, const fs::path& out_dir,
    const std::function<void(const TrainingExportProgress&)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  ugvreg::validate(config, "training export");
  auto report = [&progress](const char* stage, std::size_t done, std::size_t total) {
    if (progress) progress({stage, done, total});
  };
  DatasetWriter out(out_dir);
  Manifest manifest;
  TrainingExportSummary summary;
  const std::size_t n = config.scene_seeds.size();
  for (std::size_t s = 0; s < n; ++s) {
    report("scene", s, n);
    SceneGeneratorConfig g = config.generator;
    g.seed = config.scene_seeds[s];
    g.size_m = config.size_m;
    const GeneratedSite site = generate_scene(g);
    const FlatScene flat = flatten(site.scene);
    report("aerial", s, n);
    export_aerial(config, flat, s, out, manifest, summary);
    report("ground", s, n);
    export_ground(config, site, flat, s, out, manifest, summary);
  }
  report("write", 0, 1);
  write_text(out.path("classes.yaml"), classes_yaml());
  write_text(out.path("manifest.csv"), manifest.csv.str());
  out.commit();
  report("write", 1, 1);
  summary.seconds_total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace sim
