// The real-log path: a dataset assembled by hand, the way a converted robot log looks
// (docs/DATASET.md "Converting real logs"), without the simulator: a DEM and orthophoto written
// with OpenCV, YAML and CSV written as text, ASCII PCD scans computed analytically, and a SLAM
// trajectory in its own frame. The localizer (RANGE) must recover the whole trajectory.
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "hand_log.hpp"
#include "localizer/dataset.hpp"
#include "localizer/pipeline.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {
using namespace hand_log;
}  // namespace

TEST_CASE("a hand-assembled log (no simulator) is localized to within half a metre") {
  const fs::path dir = temp_path("test_real_log");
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
  const localizer::LocalizationResult result =
      localizer::track(observations, dataset.slam(), config, 1);

  const std::vector<TruePose> poses = truth();
  REQUIRE(result.full.size() == poses.size());
  double worst_m = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const Eigen::Vector2d est = result.full[k].T.translation().head<2>();
    UNSCOPED_INFO(
        k << " full err " << (est - Eigen::Vector2d(poses[k].x, poses[k].y)).norm() << " pred err "
          << (observations.frames[k].prediction_map - Eigen::Vector2d(poses[k].x, poses[k].y))
                 .norm());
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
  cv::Mat aerial_labels(const localizer::AerialMap& map, const cv::Mat& /*ground*/) const override {
    const cv::Mat& dem = map.dem_m;
    cv::Mat labels(dem.size(), CV_8U);
    for (int r = 0; r < dem.rows; ++r)
      for (int c = 0; c < dem.cols; ++c)
        labels.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(
            dem.at<float>(r, c) > 1.0f ? localizer::MatchClass::kBuilding
                                       : (c < dem.cols / 2 ? localizer::MatchClass::kGrass
                                                           : localizer::MatchClass::kRoad));
    return labels;
  }
  localizer::FrameLabels frame_labels(const localizer::SensorFrame&, const localizer::Calibration&,
                                      const std::vector<int>& wanted) const override {
    return {std::vector<std::uint8_t>(wanted.size(),
                                      static_cast<std::uint8_t>(localizer::MatchClass::kBuilding)),
            under_robot};
  }
};

}  // namespace

TEST_CASE("the descriptor cache is reused for the same inputs and recomputed when they change") {
  const hand_log::Scratch scratch("test_real_log", "cache");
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

TEST_CASE(
    "surface gating: on grass the road pixels score 0, on road the grass pixels, unknown gates "
    "nothing") {
  const hand_log::Scratch scratch("test_real_log", "gating");
  const localizer::Dataset dataset = localizer::Dataset::open(scratch.dir);
  localizer::LocalizerConfig config;
  config.method = localizer::Method::kRangeSemantic;
  CraftedSemantics semantics;
  const localizer::Observations ungated =
      localizer::observe(dataset, config, &semantics);  // surface unknown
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
    CHECK(map.labels.at<std::uint8_t>(static_cast<int>(px.y()), static_cast<int>(px.x())) ==
          kGrass);
  }
}
