// The real-log path: a dataset assembled by hand, the way a converted robot log looks
// (docs/DATASET.md "Converting real logs"), without the simulator: a DEM and orthophoto written
// with OpenCV, YAML and CSV written as text, ASCII PCD scans computed analytically, and a SLAM
// trajectory in its own frame. The localizer (RANGE) must recover the whole trajectory.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "localizer/dataset.hpp"
#include "localizer/pipeline.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRes_m = 0.34;
constexpr int kSize_px = 150;                 // 51 m square; map x east [0, 51], y north [0, 51]
constexpr double kLidarHeight_m = 0.85;

struct Box {
  double x0, x1, y0, y1, height_m;
};
// Two buildings of different footprints and heights.
const Box kBuildings[] = {{6.0, 18.0, 30.0, 44.0, 6.0}, {31.0, 45.0, 6.0, 16.0, 4.0}};

struct TruePose {
  double x, y, yaw_rad;
};

// An L-shaped drive: east along y = 22, then north along x = 26, one frame per 2.5 m.
std::vector<TruePose> truth() {
  std::vector<TruePose> poses;
  for (int k = 0; k < 8; ++k) poses.push_back({8.0 + 2.5 * k, 22.0, 0.0});
  for (int k = 0; k < 7; ++k) poses.push_back({26.0, 24.5 + 2.5 * k, kPi / 2});
  return poses;
}

// Nearest hit of the ray o + t d (t > 0) with the ground z = 0 or a building, or -1.
double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = d.z() < 0 ? -o.z() / d.z() : -1.0;
  for (const Box& b : kBuildings) {
    const double lo[3] = {b.x0, b.y0, 0.0}, hi[3] = {b.x1, b.y1, b.height_m};
    double t0 = 0.0, t1 = 1e9;
    for (int a = 0; a < 3; ++a) {  // slab method
      if (std::abs(d[a]) < 1e-12) {
        if (o[a] < lo[a] || o[a] > hi[a]) t1 = -1.0;
        continue;
      }
      double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 <= t1 && t1 > 0 && (best < 0 || t0 < best)) best = t0;
  }
  return best;
}

// One HDL-32E-like revolution (32 beams, -30.67..10.67 deg; 0.5 deg azimuth), LiDAR frame.
void write_scan(const fs::path& pcd, const TruePose& p) {
  const Eigen::Vector3d origin(p.x, p.y, kLidarHeight_m);
  const Eigen::Matrix3d R_map_lidar = Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> points;
  for (int ring = 0; ring < 32; ++ring) {
    const double el = (-30.67 + ring * (41.34 / 31.0)) * kPi / 180.0;
    for (int i = 0; i < 720; ++i) {
      const double az = i * 0.5 * kPi / 180.0;
      const Eigen::Vector3d d_lidar(std::cos(el) * std::cos(az), -std::cos(el) * std::sin(az), std::sin(el));
      const double t = cast(origin, R_map_lidar * d_lidar);
      if (t > 0.5 && t < 60.0) points.push_back(t * d_lidar);
    }
  }
  std::ofstream out(pcd);
  out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << points.size()
      << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size() << "\nDATA ascii\n";
  char line[96];
  for (const Eigen::Vector3d& q : points) {
    std::snprintf(line, sizeof line, "%.4f %.4f %.4f\n", q.x(), q.y(), q.z());
    out << line;
  }
}

// T_slam_map: the SLAM frame is rotated by 30 deg and offset from the map.
Eigen::Isometry2d T_slam_map() {
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  T.rotate(30.0 * kPi / 180.0);
  T.pretranslate(Eigen::Vector2d(5.0, -3.0));
  return T;
}

fs::path assemble(const fs::path& dir) {
  const fs::path sensor = dir / "sensor";
  fs::create_directories(sensor / "aerial");
  fs::create_directories(sensor / "scans");
  // DEM: top-surface height per pixel centre; orthophoto: grey ground, dark roofs.
  cv::Mat dem(kSize_px, kSize_px, CV_32F, cv::Scalar(0.0f));
  cv::Mat ortho(kSize_px, kSize_px, CV_8UC3, cv::Scalar(128, 128, 128));
  for (int r = 0; r < kSize_px; ++r) {
    for (int c = 0; c < kSize_px; ++c) {
      const double x = (c + 0.5) * kRes_m, y = kSize_px * kRes_m - (r + 0.5) * kRes_m;
      for (const Box& b : kBuildings) {
        if (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) {
          dem.at<float>(r, c) = static_cast<float>(b.height_m);
          ortho.at<cv::Vec3b>(r, c) = cv::Vec3b(40, 40, 60);
        }
      }
    }
  }
  REQUIRE(cv::imwrite((sensor / "aerial" / "dem.tiff").string(), dem));
  REQUIRE(cv::imwrite((sensor / "aerial" / "orthophoto.png").string(), ortho));
  std::ofstream(sensor / "aerial" / "map.yaml")
      << "format: ugvreg-map-1\nresolution_m: 0.34\norigin_x_m: 0.0\norigin_y_m: " << kSize_px * kRes_m
      << "\nwidth_px: " << kSize_px << "\nheight_px: " << kSize_px << "\n";
  std::ofstream(sensor / "calibration.yaml")
      << "format: ugvreg-calibration-1\n"
         "T_base_lidar: {translation_m: [0.0, 0.0, 0.85], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}\n"
         "lidar: {model: HDL-32E, rotation_hz: 10}\n";
  std::ofstream frames(sensor / "frames.csv");
  std::ofstream slam(sensor / "slam.txt");
  frames << "index,t_s,scan,image\n";
  slam << "# t x y z qx qy qz qw (T_slam_base)\n";
  const std::vector<TruePose> poses = truth();
  for (std::size_t k = 0; k < poses.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "scans/%06zu.pcd", k);
    write_scan(sensor / name, poses[k]);
    frames << k << ',' << k << ".0," << name << ",\n";
    const Eigen::Vector2d p_slam = T_slam_map() * Eigen::Vector2d(poses[k].x, poses[k].y);
    const double yaw = poses[k].yaw_rad + 30.0 * kPi / 180.0;
    char row[160];
    std::snprintf(row, sizeof row, "%zu.0 %.6f %.6f 0.0 0.0 0.0 %.9f %.9f\n", k, p_slam.x(), p_slam.y(),
                  std::sin(yaw / 2), std::cos(yaw / 2));
    slam << row;
  }
  return dir;
}

}  // namespace

TEST_CASE("a hand-assembled log (no simulator) is localized to within half a metre") {
  const fs::path dir = fs::temp_directory_path() / ("ugvreg_test_real_log_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  assemble(dir);
  const localizer::Dataset dataset = localizer::Dataset::open(dir);
  REQUIRE(dataset.frames().size() == 15);
  REQUIRE_FALSE(dataset.calibration().camera.has_value());

  localizer::LocalizerConfig config;
  config.method = localizer::Method::kRange;
  // Exact geometry (no photogrammetric DEM noise): a 1 m range tolerance instead of the 4 m
  // default, whose wide plateaus of equal S let the lowest-index tie-break pull x^_t north-west.
  config.score.range_threshold_m = 1.0;
  const localizer::Observations observations = localizer::observe(dataset, config, nullptr);
  const localizer::LocalizationResult result = localizer::track(observations, dataset.slam(), config, 1);

  const std::vector<TruePose> poses = truth();
  REQUIRE(result.full.size() == poses.size());
  double worst_m = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector2d est = result.full[k].T.translation().head<2>();
    UNSCOPED_INFO(k << " full err " << (est - Eigen::Vector2d(poses[k].x, poses[k].y)).norm() << " pred err "
                    << (observations.frames[k].prediction_map - Eigen::Vector2d(poses[k].x, poses[k].y)).norm());
    worst_m = std::max(worst_m, (est - Eigen::Vector2d(poses[k].x, poses[k].y)).norm());
    const Eigen::Matrix3d R = result.full[k].T.linear();
    const double yaw_err = std::remainder(std::atan2(R(1, 0), R(0, 0)) - poses[k].yaw_rad, 2 * kPi);
    CHECK(std::abs(yaw_err) < 3.0 * kPi / 180.0);
  }
  INFO("worst FULL position error " << worst_m << " m, " << result.full_inliers << " inliers");
  CHECK(worst_m < 0.5);
  CHECK(result.full_inliers >= 10);
  fs::remove_all(dir);
}

namespace {

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::temp_directory_path() / ("ugvreg_test_real_log_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    assemble(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
};

bool same_descriptors(const localizer::MapDescriptors& a, const localizer::MapDescriptors& b) {
  return a.pixels == b.pixels && a.range == b.range && a.label == b.label && a.passed == b.passed &&
         a.num_lines == b.num_lines;
}

// Labels from the map itself, as a segmentation might give them: the west half of the map is
// lawn, the east half road, the roofs building; every scan point a building; the surface under
// the robot as the test sets it.
class CraftedSemantics final : public localizer::SemanticSource {
 public:
  std::optional<localizer::Surface> under_robot;
  cv::Mat aerial_labels(const localizer::AerialMap& map) const override {
    const cv::Mat& dem = map.dem_m;
    cv::Mat labels(dem.size(), CV_8U);
    for (int r = 0; r < dem.rows; ++r)
      for (int c = 0; c < dem.cols; ++c)
        labels.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(
            dem.at<float>(r, c) > 1.0f ? localizer::MatchClass::kBuilding
                                       : (c < dem.cols / 2 ? localizer::MatchClass::kGrass : localizer::MatchClass::kRoad));
    return labels;
  }
  localizer::FrameLabels frame_labels(const localizer::SensorFrame&, const localizer::Calibration&,
                                      const std::vector<int>& wanted) const override {
    return {std::vector<std::uint8_t>(wanted.size(), static_cast<std::uint8_t>(localizer::MatchClass::kBuilding)), under_robot};
  }
};

}  // namespace

TEST_CASE("the descriptor cache is reused for the same inputs and recomputed when they change") {
  const Scratch scratch("cache");
  localizer::LocalizerConfig config;
  config.method = localizer::Method::kRange;
  config.score.range_threshold_m = 1.0;
  config.descriptor_cache_dir = scratch.dir.string() + "-cache";
  const RemoveAtExit remove_cache{config.descriptor_cache_dir};
  auto observe = [&](const localizer::LocalizerConfig& c) {
    return localizer::observe(localizer::Dataset::open(scratch.dir), c, nullptr);
  };
  localizer::LocalizerConfig no_cache = config;
  no_cache.descriptor_cache_dir.clear();
  const localizer::Observations fresh = observe(no_cache);
  CHECK_FALSE(fresh.descriptors_from_cache);

  auto files_of = [](const fs::path& dir) {
    std::vector<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(dir)) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    return files;
  };
  const std::vector<std::string> dataset_files = files_of(scratch.dir);
  const localizer::Observations first = observe(config);
  CHECK_FALSE(first.descriptors_from_cache);
  const localizer::Observations second = observe(config);
  CHECK(second.descriptors_from_cache);
  CHECK(same_descriptors(second.map.descriptors, fresh.map.descriptors));
  CHECK(second.frames[3].scores == fresh.frames[3].scores);
  CHECK(files_of(scratch.dir) == dataset_files);  // the cache is not in the dataset
  const std::vector<std::string> cached = files_of(config.descriptor_cache_dir);
  REQUIRE(cached.size() == 1);

  // A well-formed file whose pixels are not this map's (one index far outside the grid) is
  // not trusted: recomputed and replaced.
  std::optional<localizer::MapDescriptors> tampered = localizer::read_map_descriptors(cached[0]);
  REQUIRE(tampered.has_value());
  tampered->pixels[0] = cv::Point(100000, 5);
  REQUIRE(localizer::write_map_descriptors(cached[0], *tampered));
  const localizer::Observations recomputed = observe(config);
  CHECK_FALSE(recomputed.descriptors_from_cache);
  CHECK(same_descriptors(recomputed.map.descriptors, fresh.map.descriptors));
  CHECK(observe(config).descriptors_from_cache);

  // Settings the descriptors do not depend on reuse them.
  localizer::LocalizerConfig scoring = config;
  scoring.score.range_threshold_m = 2.0;
  scoring.particle_filter.num_particles = 500;
  CHECK(observe(scoring).descriptors_from_cache);

  // Settings and inputs they depend on do not.
  localizer::LocalizerConfig range = config;
  range.descriptor.max_range_m = 30.0;
  const localizer::Observations shorter = observe(range);
  CHECK_FALSE(shorter.descriptors_from_cache);
  CHECK_FALSE(same_descriptors(shorter.map.descriptors, fresh.map.descriptors));
  localizer::LocalizerConfig lines = config;
  lines.descriptor.num_lines = 48;
  CHECK_FALSE(observe(lines).descriptors_from_cache);
  // A ground region grown over 10 m steps takes in the buildings.
  localizer::LocalizerConfig grow = config;
  grow.dem_ground.grow_step_m = 10.0;
  const localizer::Observations flat = observe(grow);
  CHECK_FALSE(flat.descriptors_from_cache);
  CHECK(flat.map.descriptors.size() > fresh.map.descriptors.size());

  // A blurred DEM (as photogrammetry makes it): now the edge band moves the ground region's
  // edge, and changing it must not reuse the descriptors of the other band.
  const fs::path dem_file = scratch.dir / "sensor" / "aerial" / "dem.tiff";
  cv::Mat dem = cv::imread(dem_file.string(), cv::IMREAD_UNCHANGED);
  cv::GaussianBlur(dem, dem, cv::Size(9, 9), 2.0);
  REQUIRE(cv::imwrite(dem_file.string(), dem));
  const localizer::Observations blurred = observe(config);
  CHECK_FALSE(blurred.descriptors_from_cache);
  localizer::LocalizerConfig band = config;
  band.dem_ground.edge_band_px = 0.0;
  const localizer::Observations no_band = observe(band);
  REQUIRE(cv::countNonZero(no_band.map.ground != blurred.map.ground) > 0);
  CHECK_FALSE(no_band.descriptors_from_cache);
  localizer::LocalizerConfig band_fresh = band;
  band_fresh.descriptor_cache_dir.clear();
  CHECK(same_descriptors(no_band.map.descriptors, observe(band_fresh).map.descriptors));
}

TEST_CASE("surface gating: on grass the road pixels score 0, on road the grass pixels, unknown gates nothing") {
  const Scratch scratch("gating");
  const localizer::Dataset dataset = localizer::Dataset::open(scratch.dir);
  localizer::LocalizerConfig config;
  config.method = localizer::Method::kRangeSemantic;
  CraftedSemantics semantics;
  const localizer::Observations ungated = localizer::observe(dataset, config, &semantics);  // surface unknown
  semantics.under_robot = localizer::Surface::kGrass;
  const localizer::Observations on_grass = localizer::observe(dataset, config, &semantics);
  semantics.under_robot = localizer::Surface::kRoad;
  const localizer::Observations on_road = localizer::observe(dataset, config, &semantics);
  localizer::LocalizerConfig off = config;
  off.surface_gating = false;
  const localizer::Observations gating_off = localizer::observe(dataset, off, &semantics);

  const auto& map = ungated.map;
  const auto kGrass = static_cast<std::uint8_t>(localizer::MatchClass::kGrass);
  const auto kRoad = static_cast<std::uint8_t>(localizer::MatchClass::kRoad);
  std::size_t grass = 0, road = 0, zeroed = 0;
  for (std::size_t k = 0; k < ungated.frames.size(); ++k) {
    CHECK_FALSE(ungated.frames[k].surface.has_value());
    CHECK(on_grass.frames[k].surface == localizer::Surface::kGrass);
    CHECK(gating_off.frames[k].scores == ungated.frames[k].scores);
    for (std::size_t i = 0; i < map.descriptors.size(); ++i) {
      const std::uint8_t l = map.labels.at<std::uint8_t>(map.descriptors.pixels[i]);
      const float s = ungated.frames[k].scores[i];
      if (l == kGrass) {
        ++grass;
        REQUIRE(on_grass.frames[k].scores[i] == s);
        REQUIRE(on_road.frames[k].scores[i] == 0.0f);
      } else if (l == kRoad) {
        ++road;
        REQUIRE(on_grass.frames[k].scores[i] == 0.0f);
        REQUIRE(on_road.frames[k].scores[i] == s);
      }
      zeroed += s > 0.0f && on_grass.frames[k].scores[i] == 0.0f;
    }
  }
  CHECK(grass > 0);
  CHECK(road > 0);
  CHECK(zeroed > 0);
  // The prediction moves to the lawn when the robot is on grass.
  for (const localizer::FrameObservation& f : on_grass.frames) {
    const Eigen::Vector2d px = on_grass.grid.map_to_pixel(f.prediction_map);
    CHECK(map.labels.at<std::uint8_t>(static_cast<int>(px.y()), static_cast<int>(px.x())) == kGrass);
  }
}
