// The segmentation training export: the documented files, consistent sizes, label ranges, and
// the shadow labelling rule on crafted renders.

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "sim/semantic_class.hpp"
#include "sim/training_export.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

std::vector<std::string> lines_of(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

double max_value(const cv::Mat& m) {
  double lo = 0, hi = 0;
  cv::minMaxLoc(m, &lo, &hi);
  return hi;
}

}  // namespace

TEST_CASE("a tiny export writes the documented files with consistent sizes and labels") {
  const fs::path out = temp_path("test_export");
  sim::TrainingExportConfig config;
  config.scene_seeds = {101};
  config.size_m = 80.0f;
  config.resolution_m = 0.5;
  config.aerial_tiles_per_scene = 2;
  config.tile_px = 64;
  config.ground_images_per_scene = 2;
  config.lawn_images_per_scene = 1;
  config.camera = sim::PinholeCamera::from_hfov(96, 72, 90.0);
  config.appearances.resize(2);  // two clear-sky appearances
  config.shadow_class = true;
  const sim::TrainingExportSummary summary = sim::export_training(config, out);
  CHECK(summary.aerial_tiles == 2);
  CHECK(summary.ground_images == 3);

  const std::vector<std::string> manifest = lines_of(out / "manifest.csv");
  REQUIRE(manifest.size() == 6);
  CHECK(manifest[0] == "domain,index,scene_seed,appearance,season,rgb,dem,label");
  CHECK(manifest[1].rfind("aerial,0,101,", 0) == 0);
  CHECK(manifest[3].rfind("ground,0,101,", 0) == 0);
  const std::vector<std::string> classes = lines_of(out / "classes.yaml");
  CHECK(classes.front() == "format: ugvreg-classes-1");
  CHECK(classes.size() == 2 + 11);
  CHECK(classes.back().find("name: shadow") != std::string::npos);

  for (const char* name : {"000000", "000001"}) {
    const std::string a = out.string() + "/aerial/" + name, g = out.string() + "/ground/" + name;
    const cv::Mat rgb = cv::imread(a + "_rgb.png", cv::IMREAD_UNCHANGED);
    const cv::Mat dem = cv::imread(a + "_dem.tiff", cv::IMREAD_UNCHANGED);
    const cv::Mat label = cv::imread(a + "_label.png", cv::IMREAD_UNCHANGED);
    REQUIRE(rgb.type() == CV_8UC3);
    REQUIRE(dem.type() == CV_32F);
    REQUIRE(label.type() == CV_8U);
    CHECK(rgb.size() == cv::Size(64, 64));
    CHECK(dem.size() == rgb.size());
    CHECK(label.size() == rgb.size());
    CHECK(max_value(label) <= sim::kShadowTrainingClass);
    const cv::Mat grgb = cv::imread(g + "_rgb.png", cv::IMREAD_UNCHANGED);
    const cv::Mat glabel = cv::imread(g + "_label.png", cv::IMREAD_UNCHANGED);
    REQUIRE(grgb.type() == CV_8UC3);
    REQUIRE(glabel.type() == CV_8U);
    CHECK(grgb.size() == cv::Size(96, 72));
    CHECK(glabel.size() == grgb.size());
    CHECK(max_value(glabel) < sim::kNumSemanticClasses);
    CHECK(cv::countNonZero(glabel == static_cast<int>(sim::SemanticClass::kRoad)) >
          0);  // the robot is on a street
  }
  // The lawn image stands on grass: it fills most of the bottom quarter, where street views see
  // road.
  const cv::Mat lawn = cv::imread(out.string() + "/ground/000002_label.png", cv::IMREAD_UNCHANGED);
  REQUIRE(lawn.type() == CV_8U);
  const cv::Mat bottom = lawn.rowRange(lawn.rows * 3 / 4, lawn.rows);
  CHECK(cv::countNonZero(bottom == static_cast<int>(sim::SemanticClass::kGrass)) >
        bottom.total() * 3 / 4);
  // Sunlit buildings and trees cast shadows somewhere in the site, but shadows are not everything.
  CHECK(summary.shadow_pixels > 0);
  CHECK(summary.shadow_pixels < 2 * 64 * 64 / 2);
  // Nothing of the partial folder is left beside the output.
  for (const auto& e : fs::directory_iterator(out.parent_path()))
    CHECK(e.path().filename().string().find(out.filename().string() + ".partial") ==
          std::string::npos);
  fs::remove_all(out);
}

TEST_CASE("shadow labels: ground classes darker than their overcast render") {
  cv::Mat labels(1, 4, CV_8U);
  labels.at<std::uint8_t>(0) = static_cast<std::uint8_t>(sim::SemanticClass::kRoad);   // shadowed
  labels.at<std::uint8_t>(1) = static_cast<std::uint8_t>(sim::SemanticClass::kGrass);  // sunlit
  labels.at<std::uint8_t>(2) =
      static_cast<std::uint8_t>(sim::SemanticClass::kBuilding);  // dark, but not ground
  labels.at<std::uint8_t>(3) =
      static_cast<std::uint8_t>(sim::SemanticClass::kSidewalk);  // shadowed
  const cv::Mat lit(1, 4, CV_8UC3, cv::Scalar(60, 60, 60));
  cv::Mat overcast(1, 4, CV_8UC3, cv::Scalar(100, 100, 100));
  overcast.at<cv::Vec3b>(1) = cv::Vec3b(50, 50, 50);
  const cv::Mat out = sim::label_shadows(labels, lit, overcast, 0.8);
  CHECK(out.at<std::uint8_t>(0) == sim::kShadowTrainingClass);
  CHECK(out.at<std::uint8_t>(1) == static_cast<std::uint8_t>(sim::SemanticClass::kGrass));
  CHECK(out.at<std::uint8_t>(2) == static_cast<std::uint8_t>(sim::SemanticClass::kBuilding));
  CHECK(out.at<std::uint8_t>(3) == sim::kShadowTrainingClass);
}

TEST_CASE("invalid export configs are rejected before anything is written") {
  sim::TrainingExportConfig config;
  config.scene_seeds.clear();
  const fs::path out = temp_path("test_export_bad");
  CHECK_THROWS_AS(sim::export_training(config, out), std::invalid_argument);
  config.scene_seeds = {1};
  config.shadow_ratio = 1.5;
  CHECK_THROWS_AS(sim::export_training(config, out), std::invalid_argument);
  CHECK_FALSE(fs::exists(out));
}
