#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "localizer/obstacles.hpp"

TEST_CASE("DEM region growing finds exactly a box building as obstacle") {
  cv::Mat dem(120, 150, CV_32F);
  // A gentle slope (2 cm per pixel) is still ground.
  for (int r = 0; r < dem.rows; ++r)
    for (int c = 0; c < dem.cols; ++c) dem.at<float>(r, c) = 0.02f * static_cast<float>(c);
  const cv::Rect box(30, 40, 25, 12);
  dem(box) += 6.0;
  const cv::Mat ground = localizer::dem_ground_region(dem);
  for (int r = 0; r < dem.rows; ++r)
    for (int c = 0; c < dem.cols; ++c) {
      INFO("pixel " << c << "," << r);
      REQUIRE((ground.at<std::uint8_t>(r, c) == 0) == box.contains({c, r}));
    }
}

TEST_CASE("DEM region growing puts the wall of a blurred building at its true footprint") {
  // A photogrammetric DEM smooths height steps (sigma 1.5 px): growing over < 0.25 m steps alone
  // stops a few pixels short of the wall; the zero crossing of the Laplacian puts it back.
  for (const float height : {10.0f, 2.6f}) {  // a building, a container
    cv::Mat dem(100, 120, CV_32F, cv::Scalar(0.0));
    const cv::Rect box = height > 5.0f ? cv::Rect(40, 30, 30, 25) : cv::Rect(50, 40, 18, 7);
    dem(box).setTo(height);
    cv::GaussianBlur(dem, dem, cv::Size(0, 0), 1.5, 1.5, cv::BORDER_REPLICATE);
    localizer::DemGroundConfig no_band;
    no_band.edge_band_px = 0.0;
    const cv::Mat grown = localizer::dem_ground_region(dem, no_band);
    cv::Mat rim = grown == 0;
    rim(box).setTo(0);
    INFO("height " << height);
    REQUIRE(cv::countNonZero(rim) > 0);  // what the band must return to the ground
    const cv::Mat ground = localizer::dem_ground_region(dem);
    // Exact but next to the four corners, which the blur rounds off.
    const std::array<cv::Point, 4> corners{{box.tl(),
                                            {box.x + box.width - 1, box.y},
                                            {box.x, box.y + box.height - 1},
                                            box.br() - cv::Point(1, 1)}};
    const auto near_corner = [&corners](int c, int r) {
      return std::any_of(corners.begin(), corners.end(), [&](const cv::Point& k) {
        return std::abs(k.x - c) <= 1 && std::abs(k.y - r) <= 1;
      });
    };
    for (int r = 0; r < dem.rows; ++r)
      for (int c = 0; c < dem.cols; ++c) {
        if (near_corner(c, r)) continue;
        // A ridge narrower than the blur is concave across: its outline comes out a pixel wider.
        if (height < 5.0f && !box.contains({c, r}) &&
            (box + cv::Size(2, 2) - cv::Point(1, 1)).contains({c, r}))
          continue;
        INFO("pixel " << c << "," << r);
        REQUIRE((ground.at<std::uint8_t>(r, c) == 0) == box.contains({c, r}));
      }
  }
}

TEST_CASE("DEM region growing: a low kerb is ground, a wall ring encloses an obstacle courtyard") {
  cv::Mat dem(100, 100, CV_32F, cv::Scalar(0.0));
  dem(cv::Rect(0, 0, 100, 20)) += 0.12f;  // sidewalk behind a 12 cm kerb
  const cv::Rect outer(50, 40, 30, 30), inner(55, 45, 20, 20);
  dem(outer) += 10.0f;
  dem(inner) -= 10.0f;  // a closed courtyard at ground level, unreachable from the seed
  const cv::Mat ground = localizer::dem_ground_region(dem);
  CHECK(ground.at<std::uint8_t>(5, 5) == 255);    // sidewalk
  CHECK(ground.at<std::uint8_t>(90, 10) == 255);  // street
  CHECK(ground.at<std::uint8_t>(41, 51) == 0);    // wall
  CHECK(ground.at<std::uint8_t>(55, 65) == 0);    // enclosed courtyard: not connected
}

TEST_CASE("DEM region growing rejects bad input") {
  CHECK_THROWS_AS(localizer::dem_ground_region(cv::Mat()), std::invalid_argument);
  CHECK_THROWS_AS(localizer::dem_ground_region(cv::Mat(10, 10, CV_8U)), std::invalid_argument);
}

namespace {

// A flat 0.1 m grid of ground points over [-10, 10]^2 m at height z0, plus extra points.
std::vector<Eigen::Vector3f> ground_grid(float z0 = -1.0f) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = -100; i <= 100; ++i)
    for (int j = -100; j <= 100; ++j) pts.emplace_back(0.1f * i, 0.1f * j, z0);
  return pts;
}

}  // namespace

TEST_CASE("the Delaunay rule flags exactly the points of a wall") {
  std::vector<Eigen::Vector3f> pts;
  // Ground everywhere except the wall's own cells (a wall stands where there is no ground).
  for (const Eigen::Vector3f& p : ground_grid())
    if (!(std::abs(p.x() - 5.0f) < 0.05f && std::abs(p.y()) < 3.05f)) pts.push_back(p);
  const int first_wall = static_cast<int>(pts.size());
  for (int j = -30; j <= 30; ++j)
    for (int k = 0; k < 10; ++k) pts.emplace_back(5.0f, 0.1f * j, -1.0f + 0.2f * k);
  const std::vector<int> obstacles = localizer::scan_obstacles(pts);
  REQUIRE(obstacles.size() == pts.size() - static_cast<std::size_t>(first_wall));
  for (std::size_t k = 0; k < obstacles.size(); ++k)
    CHECK(obstacles[k] == first_wall + static_cast<int>(k));
}

TEST_CASE(
    "the Delaunay rule: a 15 cm kerb is not an obstacle, a 30 cm step is, on its upper edge") {
  for (const float step : {0.15f, 0.30f}) {
    std::vector<Eigen::Vector3f> pts = ground_grid();
    for (Eigen::Vector3f& p : pts)
      if (p.x() > 2.05f) p.z() += step;
    const std::vector<int> obstacles = localizer::scan_obstacles(pts);
    if (step < 0.2f) {
      CHECK(obstacles.empty());
    } else {
      // Exactly the first raised column (x = 2.1 m) touches the low side.
      REQUIRE(obstacles.size() == 201);
      for (int i : obstacles) CHECK(pts[static_cast<std::size_t>(i)].x() == Approx(2.1f));
    }
  }
}

TEST_CASE("the Delaunay rule ignores the robot's body and points beyond range") {
  std::vector<Eigen::Vector3f> pts = ground_grid();
  pts.emplace_back(0.3f, 0.0f, 0.5f);   // on the robot
  pts.emplace_back(60.0f, 0.0f, 5.0f);  // too far
  localizer::ScanObstacleConfig cfg;
  cfg.max_range_m = 40.0;
  CHECK(localizer::scan_obstacles(pts, cfg).empty());
}

TEST_CASE("scan rasterisation puts points in north-up cells with majority labels") {
  const std::vector<Eigen::Vector3f> pts{
      {1.0f, 0.0f, 0.0f}, {1.05f, 0.05f, 1.0f}, {1.02f, 0.02f, 2.0f}, {0.0f, -2.0f, 0.0f}};
  const std::vector<int> idx{0, 1, 2, 3};
  const std::vector<std::uint8_t> labels{4, 5, 5, 255};
  const localizer::ScanGrid g = localizer::rasterize_scan(pts, idx, labels, 0.5, 10);
  REQUIRE(g.obstacles.size() == cv::Size(21, 21));
  CHECK(g.center_px == cv::Point2d(10.5, 10.5));
  // x = +1 m -> two cells east of the centre cell; y = -2 m -> four cells south.
  CHECK(g.obstacles.at<std::uint8_t>(10, 12) == 255);
  CHECK(g.labels.at<std::uint8_t>(10, 12) == 5);
  CHECK(g.obstacles.at<std::uint8_t>(14, 10) == 255);
  CHECK(g.labels.at<std::uint8_t>(14, 10) == 255);
  CHECK(cv::countNonZero(g.obstacles) == 2);
  // The lowest point per cell; +inf where there is none.
  CHECK(g.lowest_z_m.at<float>(10, 12) == 0.0f);
  CHECK(g.lowest_z_m.at<float>(14, 10) == 0.0f);
  CHECK(std::isinf(g.lowest_z_m.at<float>(0, 0)));
}

TEST_CASE(
    "DEM region growing: NoData (NaN) is never ground, neither a large block nor a small hole") {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Flat ground with a large NoData block (larger than the ground) and two small NoData holes.
  cv::Mat dem(60, 80, CV_32F, cv::Scalar(0.0f));
  dem(cv::Rect(30, 0, 50, 60)).setTo(nan);
  dem.at<float>(20, 10) = nan;
  dem(cv::Rect(15, 40, 2, 2)).setTo(nan);
  const cv::Mat ground = localizer::dem_ground_region(dem);
  CHECK(cv::countNonZero(ground & (dem != dem)) == 0);
  CHECK(cv::countNonZero(ground) >=
        30 * 60 - 5 - 60 * 2);  // the rest (less the edge pixels) is ground
  // A DEM that is all NoData has no ground at all.
  CHECK(cv::countNonZero(localizer::dem_ground_region(cv::Mat(20, 20, CV_32F, cv::Scalar(nan)))) ==
        0);
}
