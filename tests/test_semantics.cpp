// The label rules of §IV-B and the camera's view, on crafted inputs with answers written out by
// hand: the dataset -> match class table, the traversable / non-traversable corrections, the
// aerial halo rule, and which LiDAR points project into the camera image.
#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

#include "localizer/semantics.hpp"

using namespace localizer;

namespace {

constexpr std::uint8_t kRoad = static_cast<std::uint8_t>(MatchClass::kRoad);
constexpr std::uint8_t kGround = static_cast<std::uint8_t>(MatchClass::kGround);
constexpr std::uint8_t kGrass = static_cast<std::uint8_t>(MatchClass::kGrass);
constexpr std::uint8_t kBuilding = static_cast<std::uint8_t>(MatchClass::kBuilding);
constexpr std::uint8_t kVegetation = static_cast<std::uint8_t>(MatchClass::kVegetation);
constexpr std::uint8_t kObject = static_cast<std::uint8_t>(MatchClass::kObject);

}  // namespace

TEST_CASE("dataset class ids map to match classes as docs/DATASET.md lists them", "[semantics]") {
  // 0 unlabeled, 1 road, 2 sidewalk, 3 grass, 4 building, 5 canopy, 6 trunk, 7 shrub, 8 vehicle,
  // 9 obstacle; anything else is unknown.
  const std::uint8_t expected[] = {kUnknownClass, kRoad,       kGround,     kGrass,  kBuilding,
                                   kVegetation,   kVegetation, kVegetation, kObject, kObject};
  for (std::uint8_t id = 0; id < 10; ++id) {
    INFO("dataset class " << int{id});
    CHECK(match_class(id) == expected[id]);
  }
  for (int id : {10, 11, 40, 254, 255})
    CHECK(match_class(static_cast<std::uint8_t>(id)) == kUnknownClass);
}

TEST_CASE("label corrections: traversable classes on obstacles and obstacle classes off them",
          "[semantics]") {
  struct Row {
    std::uint8_t label, on_obstacle, off_obstacle;
  };
  const Row rows[] = {
      {kRoad, kBuilding, kRoad},
      {kGround, kBuilding, kGround},
      {kGrass, kVegetation, kGrass},
      {kBuilding, kBuilding, kRoad},
      {kVegetation, kVegetation, kGrass},
      {kObject, kObject, kObject},
      {kUnknownClass, kUnknownClass, kUnknownClass},
  };
  for (const Row& r : rows) {
    INFO("label " << int{r.label});
    CHECK(correct_label(r.label, true) == r.on_obstacle);
    CHECK(correct_label(r.label, false) == r.off_obstacle);
  }
}

TEST_CASE(
    "aerial corrections: a halo of ground labels takes its obstacle's class, farther the fixed "
    "rule",
    "[semantics]") {
  // 40 x 30 grid, ground everywhere except an obstacle block, columns 10..29, rows 10..19.
  cv::Mat ground(30, 40, CV_8U, cv::Scalar(255));
  ground(cv::Rect(10, 10, 20, 10)).setTo(0);
  cv::Mat labels(30, 40, CV_8U, cv::Scalar(kRoad));
  // The obstacle: a tree crown (vegetation) in columns 10..13, the rest mislabelled road and grass,
  // as a DEM's blurred footprint next to the ground looks from the air.
  labels(cv::Rect(10, 10, 4, 10)).setTo(kVegetation);
  labels(cv::Rect(14, 10, 16, 10)).setTo(kRoad);
  labels(cv::Rect(26, 10, 4, 10)).setTo(kGrass);
  // Off the obstacle: a building label on the road, vegetation on the road, an object, unknown.
  labels.at<std::uint8_t>(3, 3) = kBuilding;
  labels.at<std::uint8_t>(3, 6) = kVegetation;
  labels.at<std::uint8_t>(25, 5) = kObject;
  labels.at<std::uint8_t>(25, 8) = kUnknownClass;

  const cv::Mat out = correct_aerial_labels(labels, ground, 4.0);
  REQUIRE(out.size() == labels.size());
  // The crown keeps its class; road pixels within 4 px of it take vegetation (the halo rule,
  // where the fixed rule would say building).
  CHECK(out.at<std::uint8_t>(15, 11) == kVegetation);
  CHECK(out.at<std::uint8_t>(15, 14) == kVegetation);
  CHECK(out.at<std::uint8_t>(15, 17) == kVegetation);
  // Beyond the halo, the fixed rule: road on an obstacle is building, grass is vegetation.
  CHECK(out.at<std::uint8_t>(15, 20) == kBuilding);
  CHECK(out.at<std::uint8_t>(15, 28) == kVegetation);
  // Off the obstacle: obstacle classes become the traversable class they are confused with.
  CHECK(out.at<std::uint8_t>(3, 3) == kRoad);
  CHECK(out.at<std::uint8_t>(3, 6) == kGrass);
  CHECK(out.at<std::uint8_t>(25, 5) == kObject);
  CHECK(out.at<std::uint8_t>(25, 8) == kUnknownClass);
  CHECK(out.at<std::uint8_t>(0, 0) == kRoad);
  // A vegetation label off the obstacle is no seed: with nothing but road on the block, the
  // fixed rule applies everywhere on it, even right next to that label.
  cv::Mat plain(30, 40, CV_8U, cv::Scalar(kRoad));
  plain.at<std::uint8_t>(9, 12) = kVegetation;
  const cv::Mat fixed = correct_aerial_labels(plain, ground, 4.0);
  CHECK(fixed.at<std::uint8_t>(10, 12) == kBuilding);
  CHECK(fixed.at<std::uint8_t>(9, 12) == kGrass);
  CHECK(cv::countNonZero(fixed(cv::Rect(10, 10, 20, 10)) != kBuilding) == 0);
  // Halo 0: the fixed rule only.
  CHECK(correct_aerial_labels(labels, ground, 0.0).at<std::uint8_t>(15, 14) == kBuilding);
}

TEST_CASE("in_camera_view: points in front of the camera inside the image, edges included",
          "[semantics]") {
  // A forward camera 0.5 m ahead of and 1 m above the base; optical axes z forward, x right,
  // y down. The LiDAR 1.5 m above the base. 100 x 80 image, f = 50 px, principal point at the
  // centre (49.5, 39.5), so a pixel's centre is at integer (u, v) and the image spans
  // u in [-0.5, 99.5), v in [-0.5, 79.5).
  Calibration cal;
  cal.T_base_lidar.translation() = Eigen::Vector3d(0.0, 0.0, 1.5);
  Eigen::Matrix3d R_base_camera;
  R_base_camera.col(0) = Eigen::Vector3d(0, -1, 0);  // image right = base -y
  R_base_camera.col(1) = Eigen::Vector3d(0, 0, -1);  // image down = base -z
  R_base_camera.col(2) = Eigen::Vector3d(1, 0, 0);   // forward = base x
  cal.T_base_camera.linear() = R_base_camera;
  cal.T_base_camera.translation() = Eigen::Vector3d(0.5, 0.0, 1.0);
  cal.camera = PinholeIntrinsics{100, 80, 50.0, 50.0, 49.5, 39.5};

  // LiDAR-frame points; the camera sees a point at depth d = x_lidar - 0.5 and height
  // z_cam_up = z_lidar + 0.5 (the LiDAR is 0.5 m above the camera).
  PointCloud cloud;
  auto add = [&cloud](double x, double y, double z) { cloud.points.emplace_back(x, y, z); };
  add(10.5, 0.0, -0.5);   // 0: straight ahead on the optical axis: visible
  add(-10.0, 0.0, -0.5);  // 1: behind: not
  add(10.5, 12.0, -0.5);  // 2: far to the left (u = 49.5 - 50 * 12 / 10): not
  add(10.5, 0.0, 9.5);    // 3: high above the image (v = 39.5 - 50 * 10 / 10): not
  add(2.5, 2.0, -0.5);   // 4: d = 2, 2 m left: u = 49.5 - 50 * 2 / 2 = -0.5, the left edge: visible
  add(2.5, -2.0, -0.5);  // 5: 2 m right: u = 99.5, past the right edge: not
  add(2.5, -1.98, -0.5);  // 6: just inside the right edge: visible
  add(3.0, 0.0, 1.5);   // 7: d = 2.5, 2 m up: v = 39.5 - 50 * 2 / 2.5 = -0.5, the top edge: visible
  add(3.0, 0.0, -2.5);  // 8: 2 m down: v = 79.5, past the bottom edge: not
  add(0.55, 0.0, -0.5);  // 9: 5 cm in front of the lens (<= 0.1 m): not
  const std::vector<bool> visible = in_camera_view(cal, cloud);
  const std::vector<bool> expected{true,  false, false, false, true,
                                   false, true,  true,  false, false};
  REQUIRE(visible.size() == expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    INFO("point " << i);
    CHECK(visible[i] == expected[i]);
  }
  cal.camera.reset();
  const std::vector<bool> none = in_camera_view(cal, cloud);
  CHECK(std::none_of(none.begin(), none.end(), [](bool b) { return b; }));
}
