// The learned segmentation (§IV-B): features, a forest on synthetic two-class images, determinism,
// the model file, DEM refinement with shadows, surface type, and LiDAR point labels through a
// crafted dataset on disk.

#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "localizer/learned_semantics.hpp"
#include "localizer/pipeline.hpp"
#include "localizer/segmentation.hpp"
#include "localizer/semantics.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace localizer;

namespace {

constexpr std::uint8_t kRoad = static_cast<std::uint8_t>(MatchClass::kRoad);
constexpr std::uint8_t kGroundC = static_cast<std::uint8_t>(MatchClass::kGround);
constexpr std::uint8_t kGrass = static_cast<std::uint8_t>(MatchClass::kGrass);
constexpr std::uint8_t kBuilding = static_cast<std::uint8_t>(MatchClass::kBuilding);
constexpr std::uint8_t kVegetation = static_cast<std::uint8_t>(MatchClass::kVegetation);

// Green noisy texture (grass) where `mask` is set, smooth grey (road) elsewhere.
LabelledImage two_class_image(const cv::Mat& mask, std::uint64_t seed) {
  cv::Mat noise(mask.size(), CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar(0, 0, 0), cv::Scalar(70, 70, 70));
  LabelledImage im;
  im.bgr = cv::Mat(mask.size(), CV_8UC3, cv::Scalar(125, 128, 130));
  cv::Mat green = cv::Mat(mask.size(), CV_8UC3, cv::Scalar(20, 90, 30)) + noise;
  green.copyTo(im.bgr, mask);
  im.labels = cv::Mat(mask.size(), CV_8U, cv::Scalar(kRoad));
  im.labels.setTo(kGrass, mask);
  return im;
}

// Random discs of grass on road.
cv::Mat disc_mask(cv::Size size, std::uint64_t seed) {
  cv::Mat mask(size, CV_8U, cv::Scalar(0));
  cv::RNG rng(seed);
  for (int i = 0; i < 5; ++i)
    cv::circle(mask, {rng.uniform(0, size.width), rng.uniform(0, size.height)}, rng.uniform(8, 20),
               cv::Scalar(255), -1);
  return mask;
}

SegmenterConfig small_config() {
  SegmenterConfig c;
  c.samples = 3000;
  c.num_trees = 10;
  c.max_depth = 8;
  c.ground_scale = 1.0;
  c.mode_window_px = 3;
  return c;
}

std::vector<LabelledImage> two_class_training_set() {
  return {two_class_image(disc_mask({96, 96}, 1), 11), two_class_image(disc_mask({96, 96}, 2), 12)};
}

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double agreement(const cv::Mat& a, const cv::Mat& b) {
  return static_cast<double>(cv::countNonZero(a == b)) / static_cast<double>(a.total());
}

}  // namespace

TEST_CASE("training labels map dataset ids to the segmenter's classes") {
  CHECK(training_label(0, SegmentationDomain::kGround) == kSkyLabel);
  CHECK(training_label(0, SegmentationDomain::kAerial) == kIgnoreLabel);
  CHECK(training_label(1, SegmentationDomain::kAerial) == kRoad);
  CHECK(training_label(2, SegmentationDomain::kGround) == kGroundC);
  CHECK(training_label(6, SegmentationDomain::kGround) == kVegetation);
  CHECK(training_label(9, SegmentationDomain::kAerial) ==
        static_cast<std::uint8_t>(MatchClass::kObject));
  CHECK(training_label(10, SegmentationDomain::kAerial) == kShadowLabel);
  CHECK(training_label(10, SegmentationDomain::kGround) == kIgnoreLabel);
  CHECK(training_label(42, SegmentationDomain::kAerial) == kIgnoreLabel);
}

TEST_CASE("features have the documented count and stay finite") {
  cv::Mat bgr(20, 30, CV_8UC3, cv::Scalar(10, 200, 30));
  bgr(cv::Rect(10, 5, 8, 8)).setTo(cv::Scalar(200, 200, 200));
  const cv::Mat fa = pixel_features(bgr, SegmentationDomain::kAerial);
  const cv::Mat fg = pixel_features(bgr, SegmentationDomain::kGround);
  CHECK(fa.rows == 600);
  CHECK(fa.cols == num_features(SegmentationDomain::kAerial));
  CHECK(fg.cols == num_features(SegmentationDomain::kGround));
  CHECK(cv::checkRange(fa));
  CHECK(cv::checkRange(fg));
  // The shared colour features agree; a uniform patch has no texture.
  CHECK(cv::countNonZero(fa != fg.colRange(0, fa.cols)) == 0);
  CHECK(fa.at<float>(18 * 30 + 25, 6) == Approx(0.0f).margin(1e-3));
  // Row position of the ground features.
  CHECK(fg.at<float>(0, 10) == Approx(0.5 / 20));
  CHECK(fg.at<float>(19 * 30, 10) == Approx(19.5 / 20));
}

TEST_CASE("the mode filter removes isolated pixels and keeps regions") {
  cv::Mat labels(9, 9, CV_8U, cv::Scalar(kRoad));
  labels(cv::Rect(0, 0, 9, 4)).setTo(kGrass);
  labels.at<std::uint8_t>(7, 7) = kBuilding;
  const cv::Mat out = mode_filter(labels, 3);
  CHECK(out.at<std::uint8_t>(7, 7) == kRoad);
  CHECK(out.at<std::uint8_t>(1, 4) == kGrass);
  CHECK(out.at<std::uint8_t>(6, 4) == kRoad);
  CHECK(cv::countNonZero(mode_filter(labels, 1) != labels) == 0);
}

TEST_CASE("a forest trained on green texture vs smooth grey classifies a held-out image") {
  const SegmenterModel model =
      SegmenterModel::train(two_class_training_set(), SegmentationDomain::kGround, small_config());
  const LabelledImage held_out = two_class_image(disc_mask({96, 96}, 99), 77);
  const cv::Mat predicted = model.segment(held_out.bgr);
  REQUIRE(predicted.size() == held_out.bgr.size());
  CHECK(agreement(predicted, held_out.labels) >= 0.95);
}

TEST_CASE("training twice with the same seed gives identical model files and predictions") {
  ScopedTempDir dir("test_seg_determinism");
  const std::vector<LabelledImage> data = two_class_training_set();
  const SegmenterModel a = SegmenterModel::train(data, SegmentationDomain::kGround, small_config());
  const SegmenterModel b = SegmenterModel::train(data, SegmentationDomain::kGround, small_config());
  a.save(dir.path / "a.yml");
  b.save(dir.path / "b.yml");
  CHECK(file_text(dir.path / "a.yml") == file_text(dir.path / "b.yml"));
  const LabelledImage test = two_class_image(disc_mask({96, 96}, 5), 6);
  CHECK(cv::countNonZero(a.segment(test.bgr) != b.segment(test.bgr)) == 0);

  SECTION("and the model file loads back to the same predictions") {
    const SegmenterModel loaded = SegmenterModel::load(dir.path / "a.yml");
    CHECK(loaded.domain() == SegmentationDomain::kGround);
    CHECK(cv::countNonZero(loaded.segment(test.bgr) != a.segment(test.bgr)) == 0);
  }
}

TEST_CASE("malformed or missing model files give errors naming the file") {
  ScopedTempDir dir("test_seg_malformed");
  CHECK_THROWS_WITH(SegmenterModel::load(dir.path / "none.yml"), Catch::Contains("none.yml"));
  std::ofstream(dir.path / "bad.yml") << "%YAML:1.0\n---\nformat: something-else\n";
  CHECK_THROWS_WITH(SegmenterModel::load(dir.path / "bad.yml"), Catch::Contains("bad.yml"));
  std::ofstream(dir.path / "garbage.yml") << "\x01\x02 not yaml: [";
  CHECK_THROWS_AS(SegmenterModel::load(dir.path / "garbage.yml"), std::runtime_error);
  CHECK_THROWS_AS(SegmenterModel::train({}, SegmentationDomain::kGround), std::invalid_argument);
}

TEST_CASE("DEM refinement: shadow and traversable classes follow the ground region") {
  // Left half ground region, right half an obstacle (a roof).
  cv::Mat ground(20, 40, CV_8U, cv::Scalar(255));
  ground(cv::Rect(20, 0, 20, 20)).setTo(0);
  cv::Mat seg(20, 40, CV_8U, cv::Scalar(kRoad));
  seg(cv::Rect(20, 0, 20, 20)).setTo(kRoad);      // a grey roof mistaken for road
  seg(cv::Rect(2, 2, 4, 4)).setTo(kShadowLabel);  // shadow on the road
  seg(cv::Rect(10, 0, 8, 8)).setTo(kGrass);       // a lawn, partly in shadow
  seg(cv::Rect(12, 1, 3, 3)).setTo(kShadowLabel);
  seg(cv::Rect(30, 10, 4, 4)).setTo(kShadowLabel);  // shadow on the roof
  seg(cv::Rect(8, 12, 3, 3)).setTo(kBuilding);      // a building label on flat ground
  seg(cv::Rect(12, 12, 3, 3)).setTo(kVegetation);   // vegetation on flat ground
  const cv::Mat out = refine_aerial_labels(seg, ground, 0.0);
  CHECK(out.at<std::uint8_t>(3, 3) == kRoad);  // the class of the surface the shadow falls on
  CHECK(out.at<std::uint8_t>(2, 13) == kGrass);
  CHECK(out.at<std::uint8_t>(11, 31) == kBuilding);
  CHECK(out.at<std::uint8_t>(5, 35) == kBuilding);
  CHECK(out.at<std::uint8_t>(13, 9) == kRoad);
  CHECK(out.at<std::uint8_t>(13, 13) == kGrass);
  CHECK(out.at<std::uint8_t>(18, 1) == kRoad);
  // Without the DEM: shadow reads as ground; with no unshadowed ground to take a class from, too.
  CHECK(segmenter_to_match(seg).at<std::uint8_t>(11, 31) == kGroundC);
  const cv::Mat all_shadow =
      refine_aerial_labels(cv::Mat(20, 40, CV_8U, cv::Scalar(kShadowLabel)), ground, 0.0);
  CHECK(all_shadow.at<std::uint8_t>(5, 5) == kGroundC);
  CHECK(all_shadow.at<std::uint8_t>(5, 35) == kBuilding);
}

TEST_CASE(
    "canopy visibility: tall vegetation is seen from the LiDAR's reach on, shrubs and buildings "
    "always") {
  // Flat ground at 12 m; a tree crown (9 m above ground) with a 1 m rim ramp, a 1 m shrub and a
  // 10 m building, all labelled as the segmentation would.
  cv::Mat dem(80, 120, CV_32F, cv::Scalar(12.0f)), ground(80, 120, CV_8U, cv::Scalar(255));
  cv::Mat labels(80, 120, CV_8U, cv::Scalar(static_cast<int>(MatchClass::kRoad)));
  const auto veg = static_cast<int>(MatchClass::kVegetation),
             building = static_cast<int>(MatchClass::kBuilding);
  dem(cv::Rect(10, 10, 20, 20)).setTo(21.0f);
  dem(cv::Rect(10, 10, 20, 1)).setTo(13.0f);  // the crown's low rim (north edge)
  dem(cv::Rect(50, 10, 10, 10)).setTo(13.0f);
  dem(cv::Rect(80, 10, 20, 20)).setTo(22.0f);
  for (const cv::Rect& r :
       {cv::Rect(10, 10, 20, 20), cv::Rect(50, 10, 10, 10), cv::Rect(80, 10, 20, 20)})
    ground(r).setTo(0);
  labels(cv::Rect(10, 10, 20, 20)).setTo(veg);
  labels(cv::Rect(50, 10, 10, 10)).setTo(veg);
  labels(cv::Rect(80, 10, 20, 20)).setTo(building);
  CanopyConfig config;  // crown base 4 m, highest beam +10.67 deg
  const double lidar_height_m = 0.85;
  const float reach = static_cast<float>((4.0 - 0.85) / std::tan(10.67 * M_PI / 180.0));
  const cv::Mat from = canopy_visible_from_m(dem, ground, labels, lidar_height_m, config);
  REQUIRE(from.type() == CV_32F);
  for (int r = 0; r < from.rows; ++r)
    for (int c = 0; c < from.cols; ++c) {
      const bool crown =
          c >= 10 && c < 30 && r >= 10 && r < 30;  // rim included: it stands next to the crown
      INFO("pixel " << c << ", " << r);
      REQUIRE(from.at<float>(r, c) == Approx(crown ? reach : 0.0f));
    }
  // A crown base at or below the LiDAR turns the model off.
  config.crown_base_m = 0.5;
  CHECK(cv::countNonZero(canopy_visible_from_m(dem, ground, labels, lidar_height_m, config)) == 0);
  config.crown_base_m = -1.0;
  CHECK_THROWS_AS(canopy_visible_from_m(dem, ground, labels, lidar_height_m, config),
                  std::invalid_argument);
}

TEST_CASE(
    "scan cells with nothing under them but air are labelled vegetation, if the camera saw them") {
  // LiDAR 0.85 m above the ground: a façade cell from the ground up, a crown cell 4.5-6 m up that
  // the camera took for building, the same crown outside the camera's view, and a car roof.
  const auto building = static_cast<std::uint8_t>(MatchClass::kBuilding),
             object = static_cast<std::uint8_t>(MatchClass::kObject);
  const std::vector<Eigen::Vector3f> pts{{5.0f, 0.0f, -0.8f}, {5.0f, 0.0f, 3.0f},  // façade
                                         {0.0f, 5.0f, 3.7f},  {0.0f, 5.0f, 5.1f},  // crown, seen
                                         {-5.0f, 0.0f, 3.7f},                      // crown, unseen
                                         {0.0f, -5.0f, 0.6f}};                     // car roof
  const std::vector<int> idx{0, 1, 2, 3, 4, 5};
  const std::vector<std::uint8_t> labels{building, building,      building,
                                         building, kUnknownClass, object};
  localizer::ScanGrid g = localizer::rasterize_scan(pts, idx, labels, 0.5, 20);
  const auto at = [&](float x, float y) {
    return g.labels.at<std::uint8_t>(static_cast<int>(20.5f - y / 0.5f),
                                     static_cast<int>(20.5f + x / 0.5f));
  };
  label_crowns(g, 0.85);
  CHECK(at(5.0f, 0.0f) == building);
  CHECK(at(0.0f, 5.0f) == static_cast<std::uint8_t>(MatchClass::kVegetation));
  CHECK(at(-5.0f, 0.0f) == kUnknownClass);
  CHECK(at(0.0f, -5.0f) == object);
  // A crown base at the LiDAR's height turns the rule off.
  localizer::ScanGrid off = localizer::rasterize_scan(pts, idx, labels, 0.5, 20);
  CanopyConfig config;
  config.crown_base_m = 0.85;
  label_crowns(off, 0.85, config);
  CHECK(cv::countNonZero(off.labels != g.labels) == 1);
}

TEST_CASE("surface type from segmented label images") {
  cv::Mat seg(40, 30, CV_8U, cv::Scalar(kSkyLabel));
  seg(cv::Rect(0, 30, 30, 10)).setTo(kGrass);
  CHECK(surface_from_labels(segmenter_to_match(seg)) == Surface::kGrass);
  seg(cv::Rect(0, 30, 30, 10)).setTo(kRoad);
  seg(cv::Rect(0, 30, 10, 10)).setTo(kGrass);
  CHECK(surface_from_labels(segmenter_to_match(seg)) == Surface::kRoad);
  CHECK_FALSE(surface_from_labels(segmenter_to_match(cv::Mat(40, 30, CV_8U, cv::Scalar(kSkyLabel))))
                  .has_value());
}

TEST_CASE("projected points take the class of their pixel") {
  Calibration calib;  // camera looking along lidar +x, at the lidar's origin
  calib.T_base_camera.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  calib.camera = PinholeIntrinsics{40, 30, 20.0, 20.0, 19.5, 14.5};
  cv::Mat labels(30, 40, CV_8U, cv::Scalar(kRoad));
  labels.at<std::uint8_t>(4, 31) = kBuilding;
  PointCloud cloud;
  // Pixel (u 31, v 4): x_cam = (31 - 19.5)/20 · z, y_cam = (4 - 14.5)/20 · z at z = 10 m.
  const double z = 10.0, xc = (31 - 19.5) / 20.0 * z, yc = (4 - 14.5) / 20.0 * z;
  cloud.points = {Eigen::Vector3f(float(z), float(-xc), float(-yc)),  // lidar = (z, -x_cam, -y_cam)
                  Eigen::Vector3f(10.0f, 0.0f, 0.0f), Eigen::Vector3f(-5.0f, 0.0f, 0.0f),
                  Eigen::Vector3f(1.0f, 50.0f, 0.0f)};
  const std::vector<std::uint8_t> out = project_labels(calib, cloud, labels);
  CHECK(out == std::vector<std::uint8_t>{kBuilding, kRoad, kUnknownClass, kUnknownClass});
  CHECK(project_labels(Calibration{}, cloud, labels) ==
        std::vector<std::uint8_t>(4, kUnknownClass));
}

TEST_CASE("LearnedSemantics labels a crafted dataset's map, points and surface") {
  ScopedTempDir dir("test_seg_dataset");
  const fs::path s = dir.path / "sensor";
  fs::create_directories(s / "aerial");
  fs::create_directories(s / "images");
  // Aerial: grass discs on road, one tall box (a roof, grey) in the middle.
  LabelledImage aerial = two_class_image(disc_mask({96, 96}, 3), 4);
  cv::Mat dem(96, 96, CV_32F, cv::Scalar(0.0f));
  cv::rectangle(aerial.bgr, cv::Rect(40, 40, 16, 16), cv::Scalar(125, 128, 130), -1);
  dem(cv::Rect(40, 40, 16, 16)).setTo(8.0f);
  cv::imwrite((s / "aerial/orthophoto.png").string(), aerial.bgr);
  cv::imwrite((s / "aerial/dem.tiff").string(), dem);
  std::ofstream(s / "aerial/map.yaml")
      << "format: ugvreg-map-1\nresolution_m: 0.34\norigin_x_m: 0\norigin_y_m: 32.64\n"
         "width_px: 96\nheight_px: 96\n";
  std::ofstream(s / "calibration.yaml")
      << "format: ugvreg-calibration-1\nT_base_lidar: {translation_m: [0, 0, 0], rotation_xyzw: "
         "[0, 0, 0, 1]}\n"
         "T_base_camera: {translation_m: [0, 0, 0], rotation_xyzw: [0.5, -0.5, 0.5, -0.5]}\n"
         "camera: {model: pinhole, width_px: 96, height_px: 96, fx_px: 48, fy_px: 48, cx_px: 47.5, "
         "cy_px: 47.5}\n";
  // Camera image: grass on the left 40 columns, road on the rest.
  cv::Mat left(96, 96, CV_8U, cv::Scalar(0));
  left(cv::Rect(0, 0, 40, 96)).setTo(255);
  cv::imwrite((s / "images/000000.png").string(), two_class_image(left, 8).bgr);
  std::ofstream(s / "frames.csv")
      << "index,t_s,scan,image\n0,0.0,scans/000000.pcd,images/000000.png\n";
  std::ofstream(s / "slam.txt") << "0.0 0 0 0 0 0 0 1\n";
  const Dataset dataset = Dataset::open(dir.path);
  REQUIRE(dataset.calibration().T_base_camera.linear().col(2).isApprox(
      Eigen::Vector3d::UnitX()));  // optical axis = +x

  // Aerial model: road/grass/building (a grey roof); ground model: road/grass.
  LabelledImage aerial_train = two_class_image(disc_mask({96, 96}, 21), 22);
  cv::rectangle(aerial_train.bgr, cv::Rect(10, 50, 20, 20), cv::Scalar(125, 128, 130), -1);
  aerial_train.labels(cv::Rect(10, 50, 20, 20)).setTo(kBuilding);
  SegmenterConfig cfg = small_config();
  LearnedSemantics semantics(
      SegmenterModel::train({aerial_train}, SegmentationDomain::kAerial, cfg),
      SegmenterModel::train(two_class_training_set(), SegmentationDomain::kGround, cfg));

  const cv::Mat map_labels = correct_aerial_labels(
      semantics.aerial_labels(dataset.aerial(), dem_ground_region(dataset.aerial().dem_m)),
      dem_ground_region(dataset.aerial().dem_m), LocalizerConfig{}.label_halo_px);
  REQUIRE(map_labels.size() == cv::Size(96, 96));
  CHECK(map_labels.at<std::uint8_t>(48, 48) == kBuilding);
  CHECK(agreement(map_labels(cv::Rect(0, 0, 30, 30)), aerial.labels(cv::Rect(0, 0, 30, 30))) > 0.9);

  PointCloud cloud;  // ahead-left (grass half of the image), ahead-right (road), behind
  cloud.points = {Eigen::Vector3f(10.0f, 5.0f, -1.0f), Eigen::Vector3f(10.0f, -5.0f, -1.0f),
                  Eigen::Vector3f(-10.0f, 0.0f, 0.0f)};
  SensorFrame frame;  // the dataset names a scan it does not hold: the points are the test's
  frame.image = dataset.load_image(0);
  frame.scan = cloud;
  const FrameLabels labels = semantics.frame_labels(frame, dataset.calibration(), {0, 1, 2});
  CHECK(labels.points == std::vector<std::uint8_t>{kGrass, kRoad, kUnknownClass});
  CHECK(semantics.frame_labels(frame, dataset.calibration(), {2, 0}).points ==
        std::vector<std::uint8_t>{kUnknownClass, kGrass});
  // Bottom quarter: 40 grass columns, 56 road columns.
  CHECK(labels.surface == Surface::kRoad);
  // Without the image: no labels, no surface.
  frame.image = cv::Mat();
  const FrameLabels blind = semantics.frame_labels(frame, dataset.calibration(), {0, 1});
  CHECK(blind.points == std::vector<std::uint8_t>{kUnknownClass, kUnknownClass});
  CHECK_FALSE(blind.surface.has_value());
}

// Measurement, not a check (docs/RESULTS.md, "What the numbers say"): run with
//   UGVREG_SEG_DATASET=DIR [UGVREG_SEG_MODELS=DIR] build/tests/test_segmentation "[measure]"
// At the true pose of every third frame, how well the UGV descriptor matches the map's: range
// matches at the best heading, and at that heading the agreement of the valid semantic
// elements, with the confusion of UGV label (rows) vs map label (columns). Oracle labels
// without UGVREG_SEG_MODELS, the learned ones with it.
TEST_CASE("measure: descriptor agreement at the true pose", "[.][measure]") {
  const char* dataset_dir = std::getenv("UGVREG_SEG_DATASET");
  const char* models_dir = std::getenv("UGVREG_SEG_MODELS");
  if (dataset_dir == nullptr)
    FAIL("set UGVREG_SEG_DATASET (and UGVREG_SEG_MODELS for the learned labels)");
  const Dataset dataset = Dataset::open(dataset_dir);
  const std::vector<StampedPose> truth = read_tum(fs::path(dataset_dir) / "truth/poses.txt");
  std::unique_ptr<SemanticSource> source;
  if (models_dir != nullptr)
    source = LearnedSemantics::load(models_dir);
  else
    source = std::make_unique<OracleSemantics>(dataset_dir);
  const AerialMap& map = dataset.aerial();
  const cv::Mat ground = dem_ground_region(map.dem_m);
  const cv::Mat map_labels = correct_aerial_labels(source->aerial_labels(dataset.aerial(), ground),
                                                   ground, LocalizerConfig{}.label_halo_px);
  CanopyConfig canopy;  // UGVREG_CROWN_BASE=0 measures without the canopy model
  if (const char* base = std::getenv("UGVREG_CROWN_BASE")) canopy.crown_base_m = std::atof(base);
  const cv::Mat visible_from = canopy_visible_from_m(
      map.dem_m, ground, map_labels, dataset.calibration().T_base_lidar.translation().z(), canopy);
  DescriptorConfig dcfg;
  const double resolution_m = map.grid.resolution_m;
  const int threshold_q =
      static_cast<int>(std::lround(ScoreConfig{}.range_threshold_m / dcfg.range_quantum_m));
  const int n = dcfg.num_lines;
  long range_matches = 0, label_matches = 0, valid = 0, frames = 0;
  long confusion[7][8] = {};  // UGV MatchClass 1..6 x map MatchClass 1..6, 7 = invalid
  for (std::size_t k = 0; k < dataset.frames().size(); k += 3) {
    const auto t = std::find_if(truth.begin(), truth.end(), [&](const StampedPose& p) {
      return std::abs(p.t_s - dataset.frames()[k].t_s) < 1e-3;
    });
    REQUIRE(t != truth.end());
    const Eigen::Vector2d px = map.grid.map_to_pixel(t->T.translation().head<2>());
    const Descriptor at_truth = compute_descriptor(255 - ground, map_labels, {px.x(), px.y()},
                                                   resolution_m, dcfg, visible_from);
    const SensorFrame frame = dataset.load_frame(k);
    const PointCloud& cloud = *frame.scan;
    const std::vector<int> obstacles = scan_obstacles(cloud.points);
    const FrameLabels labels = source->frame_labels(frame, dataset.calibration(), obstacles);
    std::vector<std::uint8_t> obstacle_labels;
    for (std::uint8_t l : labels.points) obstacle_labels.push_back(correct_label(l, true));
    ScanGrid grid =
        rasterize_scan(cloud.points, obstacles, obstacle_labels, resolution_m,
                       static_cast<int>(std::ceil(dcfg.max_range_m / resolution_m)) + 2);
    label_crowns(grid, dataset.calibration().T_base_lidar.translation().z(), canopy);
    const Descriptor ugv =
        compute_descriptor(grid.obstacles, grid.labels, grid.center_px, resolution_m, dcfg);
    int best_shift = 0, best = -1;
    for (int shift = 0; shift < n;
         ++shift) {  // the scorer's convention: UGV line i vs map line i + shift
      int matches = 0;
      for (int i = 0; i < n; ++i) {
        const int a = ugv.range[static_cast<std::size_t>(i)],
                  b = at_truth.range[static_cast<std::size_t>((i + shift) % n)];
        matches += (a == kInvalidRange) == (b == kInvalidRange) &&
                   (a == kInvalidRange || std::abs(a - b) < threshold_q);
      }
      if (matches > best) best = matches, best_shift = shift;
    }
    range_matches += best;
    for (int i = 0; i < n; ++i) {
      const int a = ugv.label[static_cast<std::size_t>(i)],
                b = at_truth.label[static_cast<std::size_t>((i + best_shift) % n)];
      if (a == kInvalidLabel || a < 1 || a > 6) continue;
      ++valid;
      label_matches += a == b;
      ++confusion[a][b >= 1 && b <= 6 ? b : 7];
    }
    ++frames;
  }
  std::printf(
      "%ld frames (%s labels): range matches at the best heading %.1f of %d; valid semantic "
      "elements %.1f, "
      "agreeing %.0f %%\n",
      frames, models_dir ? "learned" : "oracle", static_cast<double>(range_matches) / frames, n,
      static_cast<double>(valid) / frames,
      100.0 * static_cast<double>(label_matches) / static_cast<double>(valid));
  std::printf(
      "UGV label (rows) vs map label (road ground grass building vegetation object invalid):\n");
  for (int a = 1; a <= 6; ++a) {
    for (int b = 1; b <= 7; ++b) std::printf(" %6ld", confusion[a][b]);
    std::printf("\n");
  }
}
