// The descriptor cache's key (descriptor.hpp map_descriptors_key, pipeline.cpp build_map_model):
// a hash of what compute_map_descriptors actually reads. On a small analytic site where each
// setting that reaches the descriptors does change them (a blurred building for the DEM ground
// settings, a corner plateau for the seed, a tree for the halo and the canopy model), changing
// it must change the key and so miss the cache; a setting that does not reach them must keep
// the key and hit the cache. A file found under the key must be the descriptors a fresh
// computation gives.
#include <catch2/catch.hpp>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "localizer/pipeline.hpp"
#include "temp_dir.hpp"

using namespace localizer;

namespace {

constexpr int kSide = 90;

// Flat ground at 0 m with: a building (8 m, its edges blurred as photogrammetry does), a tree
// (a blurred 10 m crown), in the north-west corner a 6 m plateau with sharp edges, and a 9 px
// speck of 1 m.
AerialMap site() {
  AerialMap map;
  map.grid.resolution_m = 0.34;
  map.grid.width_px = map.grid.height_px = kSide;
  cv::Mat dem(kSide, kSide, CV_32F, cv::Scalar(0.0f));
  dem(cv::Rect(50, 15, 22, 18)).setTo(8.0f);
  cv::circle(dem, {30, 62}, 7, cv::Scalar(10.0f), -1);
  cv::GaussianBlur(dem, dem, cv::Size(0, 0), 1.5);
  dem(cv::Rect(0, 0, 14, 14)).setTo(6.0f);
  dem(cv::Rect(20, 40, 3, 3)).setTo(1.0f);  // a speck smaller than min_region_px: ground
  map.dem_m = dem;
  map.orthophoto = cv::Mat(kSide, kSide, CV_8UC3, cv::Scalar(90, 90, 90));
  return map;
}

// Vegetation where the DEM is above 4 m outside the plateau, road elsewhere: the blurred rim of
// the tree is an obstacle labelled road, which the halo rule turns into vegetation.
class HeightSemantics final : public SemanticSource {
 public:
  bool grass_west = false;  // the west half's ground grass rather than road
  cv::Mat aerial_labels(const AerialMap& map, const cv::Mat&) const override {
    cv::Mat labels(map.dem_m.size(), CV_8U, cv::Scalar(static_cast<int>(MatchClass::kRoad)));
    if (grass_west) labels.colRange(0, kSide / 2).setTo(static_cast<int>(MatchClass::kGrass));
    labels.setTo(static_cast<int>(MatchClass::kVegetation), map.dem_m > 4.0f);
    labels(cv::Rect(0, 0, 14, 14)).setTo(static_cast<int>(MatchClass::kBuilding));
    return labels;
  }
  FrameLabels frame_labels(const SensorFrame&, const Calibration&,
                           const std::vector<int>& wanted) const override {
    return {std::vector<std::uint8_t>(wanted.size(), kUnknownClass), std::nullopt};
  }
};

Calibration calibration() {
  Calibration c;
  c.T_base_lidar.translation().z() = 1.5;
  return c;
}

LocalizerConfig base_config(const std::filesystem::path& cache) {
  LocalizerConfig c;
  c.descriptor.max_range_m = 12.0;  // short lines: a small, quick site
  c.descriptor_cache_dir = cache;
  return c;
}

struct Change {
  std::string name;
  std::function<void(LocalizerConfig&, AerialMap&, HeightSemantics&)> apply;
};

struct Built {
  MapModel model;
  bool same_inputs = false;  // ground, labels and descriptor inputs equal to the base's
};

bool equal_mats(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

}  // namespace

TEST_CASE("every setting that reaches the map descriptors changes the cache key, no other does",
          "[cache]") {
  const std::filesystem::path cache = temp_path("test_cache_key");
  const AerialMap base_map = site();
  const HeightSemantics base_source;
  const LocalizerConfig base = base_config(cache);
  const MapModel reference = build_map_model(base_map, calibration(), base, &base_source);
  REQUIRE_FALSE(reference.descriptors_from_cache);
  REQUIRE(build_map_model(base_map, calibration(), base, &base_source).descriptors_from_cache);

  // Each of these reaches compute_map_descriptors on this site: the key must change.
  const std::vector<Change> reaching = {
      {"dem_ground.edge_band_px", [](auto& c, auto&, auto&) { c.dem_ground.edge_band_px = 0.0; }},
      // Above the blurred wall's steepest pixel step (about 2.1 m): the region climbs the roof.
      {"dem_ground.grow_step_m", [](auto& c, auto&, auto&) { c.dem_ground.grow_step_m = 3.0; }},
      {"dem_ground.edge_step_m",  // no edges at all: the seed lands on the plateau's corner
       [](auto& c, auto&, auto&) { c.dem_ground.edge_step_m = 50.0; }},
      {"dem_ground.min_region_px", [](auto& c, auto&, auto&) { c.dem_ground.min_region_px = 0; }},
      {"label_halo_px", [](auto& c, auto&, auto&) { c.label_halo_px = 0.0; }},
      {"canopy.crown_base_m", [](auto& c, auto&, auto&) { c.canopy.crown_base_m = 5.0; }},
      {"canopy.lidar_max_elevation_deg",
       [](auto& c, auto&, auto&) { c.canopy.lidar_max_elevation_deg = 14.0; }},
      {"descriptor.num_lines", [](auto& c, auto&, auto&) { c.descriptor.num_lines = 48; }},
      {"descriptor.max_range_m", [](auto& c, auto&, auto&) { c.descriptor.max_range_m = 11.0; }},
      {"descriptor.range_quantum_m",
       [](auto& c, auto&, auto&) { c.descriptor.range_quantum_m = 0.25; }},
      {"method", [](auto& c, auto&, auto&) { c.method = Method::kRange; }},
      {"the map's resolution", [](auto&, auto& m, auto&) { m.grid.resolution_m = 0.3; }},
      {"the map's DEM", [](auto&, auto& m, auto&) { m.dem_m(cv::Rect(40, 40, 5, 5)).setTo(3.0f); }},
      {"the semantic source's labels", [](auto&, auto&, auto& s) { s.grass_west = true; }},
  };
  // None of these is read by compute_map_descriptors: the key must stay, the cache serve.
  const std::vector<Change> not_reaching = {
      {"score.range_threshold_m", [](auto& c, auto&, auto&) { c.score.range_threshold_m = 3.0; }},
      {"score.semantic_weighting",
       [](auto& c, auto&, auto&) { c.score.semantic_weighting = SemanticWeighting::kPaper; }},
      {"score.semantic_weight", [](auto& c, auto&, auto&) { c.score.semantic_weight = 2.0; }},
      {"score.passed_threshold_m", [](auto& c, auto&, auto&) { c.score.passed_threshold_m = 2.0; }},
      {"surface_gating", [](auto& c, auto&, auto&) { c.surface_gating = false; }},
      {"scan_obstacles", [](auto& c, auto&, auto&) { c.scan_obstacles.step_m = 0.3; }},
      {"tracker", [](auto& c, auto&, auto&) { c.tracker = TrackerKind::kPaper; }},
      {"particle_filter", [](auto& c, auto&, auto&) { c.particle_filter.num_particles = 10; }},
      {"ransac", [](auto& c, auto&, auto&) { c.ransac.iterations = 10; }},
      {"min_frames_for_prior", [](auto& c, auto&, auto&) { c.min_frames_for_prior = 5; }},
      {"relocalize_sigmas", [](auto& c, auto&, auto&) { c.relocalize_sigmas = 2.0; }},
      {"grid", [](auto& c, auto&, auto&) { c.grid.score_beta_semantic = 0.5; }},
      {"the map's origin", [](auto&, auto& m, auto&) { m.grid.origin_x_m = 100.0; }},
      {"the orthophoto", [](auto&, auto& m, auto&) { m.orthophoto.setTo(cv::Scalar(0, 0, 0)); }},
  };

  auto build = [&](const Change& change) {
    LocalizerConfig config = base;
    AerialMap map = base_map;
    map.dem_m = base_map.dem_m.clone();
    map.orthophoto = base_map.orthophoto.clone();
    HeightSemantics source = base_source;
    change.apply(config, map, source);
    REQUIRE(config.IsValid(nullptr));
    return build_map_model(map, calibration(), config, &source);
  };

  for (const Change& change : reaching) {
    INFO(change.name);
    const MapModel m = build(change);
    CHECK(m.descriptor_key != reference.descriptor_key);
    CHECK_FALSE(m.descriptors_from_cache);
    // The change really did change what the descriptors are computed from.
    const bool inputs_changed = !equal_mats(m.ground, reference.ground) ||
                                !equal_mats(m.labels, reference.labels) ||
                                m.descriptors.num_lines != reference.descriptors.num_lines ||
                                m.descriptors.range != reference.descriptors.range ||
                                m.descriptors.passed != reference.descriptors.passed;
    CHECK(inputs_changed);
    // Built again, the same settings find their own file, which holds the same descriptors.
    LocalizerConfig config = base;
    AerialMap map = base_map;
    map.dem_m = base_map.dem_m.clone();
    HeightSemantics source = base_source;
    change.apply(config, map, source);
    const MapModel again = build_map_model(map, calibration(), config, &source);
    CHECK(again.descriptors_from_cache);
    CHECK(again.descriptor_key == m.descriptor_key);
    CHECK(again.descriptors.range == m.descriptors.range);
    CHECK(again.descriptors.label == m.descriptors.label);
    CHECK(again.descriptors.passed == m.descriptors.passed);
    CHECK(again.descriptors.range_quantum_m == config.descriptor.range_quantum_m);
  }
  for (const Change& change : not_reaching) {
    INFO(change.name);
    const MapModel m = build(change);
    CHECK(m.descriptor_key == reference.descriptor_key);
    CHECK(m.descriptors_from_cache);
    CHECK(m.descriptors.range == reference.descriptors.range);
  }
}

TEST_CASE("the cache key hashes every argument of compute_map_descriptors", "[cache]") {
  cv::Mat obstacles(40, 40, CV_8U, cv::Scalar(0)), labels(40, 40, CV_8U, cv::Scalar(1));
  obstacles(cv::Rect(10, 10, 5, 5)).setTo(255);
  const cv::Mat traversable = obstacles == 0;
  cv::Mat visible_from(40, 40, CV_32F, cv::Scalar(0.0f));
  const DescriptorConfig config;
  const std::uint64_t key =
      map_descriptors_key(obstacles, labels, traversable, 0.34, config, visible_from);
  CHECK(key == map_descriptors_key(obstacles.clone(), labels.clone(), traversable.clone(), 0.34,
                                   config, visible_from.clone()));
  cv::Mat other = obstacles.clone();
  other.at<std::uint8_t>(0, 0) = 255;
  CHECK(key != map_descriptors_key(other, labels, traversable, 0.34, config, visible_from));
  other = labels.clone();
  other.at<std::uint8_t>(0, 0) = 2;
  CHECK(key != map_descriptors_key(obstacles, other, traversable, 0.34, config, visible_from));
  CHECK(key != map_descriptors_key(obstacles, cv::Mat(), traversable, 0.34, config, visible_from));
  other = traversable.clone();
  other.at<std::uint8_t>(0, 0) = 0;
  CHECK(key != map_descriptors_key(obstacles, labels, other, 0.34, config, visible_from));
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.35, config, visible_from));
  cv::Mat far = visible_from.clone();
  far.at<float>(12, 12) = 1.0f;
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.34, config, far));
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.34, config, cv::Mat()));
  DescriptorConfig c = config;
  c.num_lines = 59;
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.34, c, visible_from));
  c = config;
  c.max_range_m = 39.0;
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.34, c, visible_from));
  c = config;
  c.range_quantum_m = 0.1;
  CHECK(key != map_descriptors_key(obstacles, labels, traversable, 0.34, c, visible_from));
  // A grid of another shape with the same bytes is another input.
  CHECK(map_descriptors_key(obstacles.reshape(1, 20), labels.reshape(1, 20),
                            traversable.reshape(1, 20), 0.34, config,
                            visible_from.reshape(1, 20)) != key);
}
