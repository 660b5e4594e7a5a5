// Scan-line descriptors (§III-A) on analytic grids with exact answers.
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "localizer/descriptor.hpp"
#include "localizer/rng.hpp"
#include "localizer/scorer.hpp"
#include "ugvreg/check.hpp"

using namespace localizer;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = kTwoPi / 2.0;

// Distance (px) from `c` along angle theta to the boundary of the free box [lo, hi)^2.
double distance_to_box(cv::Point2d c, double theta, double lo, double hi) {
  const double dx = std::cos(theta), dy = -std::sin(theta);
  double t = 1e300;
  if (dx > 1e-12) t = std::min(t, (hi - c.x) / dx);
  if (dx < -1e-12) t = std::min(t, (lo - c.x) / dx);
  if (dy > 1e-12) t = std::min(t, (hi - c.y) / dy);
  if (dy < -1e-12) t = std::min(t, (lo - c.y) / dy);
  return t;
}

// A square room: free cells [2, 199) in both axes, walls of 2 cells outside, label 3.
struct Room {
  cv::Mat obstacles = cv::Mat(201, 201, CV_8U, cv::Scalar(1));
  cv::Mat labels = cv::Mat(201, 201, CV_8U, cv::Scalar(3));
  Room() { obstacles(cv::Rect(2, 2, 197, 197)).setTo(0); }
};

constexpr double kRoomResolution_m = 0.2;  // 197 free cells = 39.4 m across
constexpr double kMapResolution_m = 0.34;  // the default map's

DescriptorConfig room_config() {
  DescriptorConfig c;
  c.max_range_m = 40.0;
  c.range_quantum_m = 0.2;
  return c;
}

void check_room(cv::Point2d center) {
  const Room room;
  const DescriptorConfig config = room_config();
  const Descriptor d =
      compute_descriptor(room.obstacles, room.labels, center, kRoomResolution_m, config);
  REQUIRE(d.num_lines == 60);
  for (int i = 0; i < 60; ++i) {
    const double theta = kTwoPi * i / 60.0;
    const double expected_m = distance_to_box(center, theta, 2.0, 199.0) * kRoomResolution_m;
    INFO("line " << i << " expected " << expected_m << " m");
    if (expected_m > config.max_range_m) {
      CHECK(d.range[i] == kInvalidRange);
      continue;
    }
    REQUIRE(d.range[i] != kInvalidRange);
    // Entry into the wall cell is the analytic distance: only the quantum's rounding remains.
    CHECK(std::abs(d.range[i] * config.range_quantum_m - expected_m) <=
          0.5 * config.range_quantum_m + 1e-9);
    CHECK(d.label[i] == 3);
  }
  for (int i = 60; i < kDescriptorStride; ++i) CHECK(d.label[i] == kInvalidLabel);
}

}  // namespace

TEST_CASE("descriptor of a square room, centred", "[descriptor]") { check_room({100.5, 100.5}); }

TEST_CASE("descriptor of a square room, off centre", "[descriptor]") { check_room({60.3, 130.7}); }

TEST_CASE("descriptor facing a single wall", "[descriptor]") {
  cv::Mat obstacles(501, 501, CV_8U, cv::Scalar(0)),
      labels(501, 501, CV_8U, cv::Scalar(kInvalidLabel));
  obstacles.colRange(300, 302).setTo(1);
  labels.colRange(300, 302).setTo(7);
  DescriptorConfig config = room_config();  // 40 m = 200 px
  const cv::Point2d center(250.5, 250.5);   // wall face at 49.5 px east
  const Descriptor d = compute_descriptor(obstacles, labels, center, kRoomResolution_m, config);
  for (int i = 0; i < 60; ++i) {
    const double c = std::cos(kTwoPi * i / 60.0);
    const bool hits = c > 0.0 && 49.5 / c <= 200.0;
    INFO("line " << i);
    if (hits) {
      CHECK(std::abs(d.range[i] * 0.2 - 49.5 / c * 0.2) <= 0.1 + 1e-9);
      CHECK(d.label[i] == 7);
    } else {
      CHECK(d.range[i] == kInvalidRange);
      CHECK(d.label[i] == kInvalidLabel);
    }
  }
  // Without a label grid the ranges are the same and every label is invalid.
  const Descriptor unlabeled =
      compute_descriptor(obstacles, cv::Mat(), center, kRoomResolution_m, config);
  CHECK(unlabeled.range == d.range);
  for (int i = 0; i < 60; ++i) CHECK(unlabeled.label[i] == kInvalidLabel);
}

namespace {

// A 'crown' (label 5) at columns 60-61, visible from 3 m on, and a wall (label 4) at columns
// 80-81, on a 101 x 101 grid.
struct CrownAndWall {
  cv::Mat obstacles = cv::Mat(101, 101, CV_8U, cv::Scalar(0));
  cv::Mat labels = cv::Mat(101, 101, CV_8U, cv::Scalar(kInvalidLabel));
  cv::Mat visible_from = cv::Mat(101, 101, CV_32F, cv::Scalar(0.0f));
  CrownAndWall() {
    obstacles.colRange(60, 62).setTo(1);
    labels.colRange(60, 62).setTo(5);
    visible_from.colRange(60, 62).setTo(3.0f);
    obstacles.colRange(80, 82).setTo(1);
    labels.colRange(80, 82).setTo(4);
  }
};

}  // namespace

TEST_CASE("an obstacle not visible from near lets lines pass until they are far enough",
          "[descriptor]") {
  // From the centre (50.5, 50.5) at 0.2 m/px the crown is entered at 9.5 px = 1.9 m, the wall
  // at 5.9 m.
  const CrownAndWall scene;
  const cv::Mat &obstacles = scene.obstacles, &labels = scene.labels,
                &visible_from = scene.visible_from;
  DescriptorConfig config = room_config();
  config.range_quantum_m = 0.1;
  const Descriptor through =
      compute_descriptor(obstacles, labels, {50.5, 50.5}, kRoomResolution_m, config, visible_from);
  CHECK(through.range[0] == 59);  // passed under the crown, stopped at the wall
  CHECK(through.label[0] == 4);
  CHECK(through.passed[0] == 19);              // where it passed into the crown
  CHECK(through.passed[30] == kInvalidRange);  // line 30 (west) passes nothing
  // Without the visibility grid the crown stops the line.
  const Descriptor plain =
      compute_descriptor(obstacles, labels, {50.5, 50.5}, kRoomResolution_m, config);
  CHECK(plain.range[0] == 19);
  CHECK(plain.label[0] == 5);
  CHECK(plain.passed[0] == kInvalidRange);
  // From 3.9 m west of the crown it is far enough to be seen.
  const Descriptor far =
      compute_descriptor(obstacles, labels, {40.5, 50.5}, kRoomResolution_m, config, visible_from);
  CHECK(far.range[0] == 39);
  CHECK(far.label[0] == 5);
  CHECK(far.passed[0] == kInvalidRange);
  // The map path agrees with compute_descriptor at every pixel centre.
  const MapDescriptors map = compute_map_descriptors(obstacles, labels, obstacles == 0,
                                                     kRoomResolution_m, config, visible_from);
  for (std::size_t p = 0; p < map.size(); p += 13) {
    const cv::Point px = map.pixels[p];
    const Descriptor d = compute_descriptor(obstacles, labels, {px.x + 0.5, px.y + 0.5},
                                            kRoomResolution_m, config, visible_from);
    for (int i = 0; i < config.num_lines; ++i) {
      REQUIRE(d.range[i] == map.range_of(p)[i]);
      REQUIRE(d.label[i] == map.label_of(p)[i]);
      REQUIRE(d.passed[i] == map.passed_of(p)[i]);
    }
  }
  CHECK(compute_map_descriptors(obstacles, labels, obstacles == 0, kRoomResolution_m, config)
            .passed.empty());
  // Bad visibility grids are rejected.
  cv::Mat bad = visible_from.clone();
  bad.at<float>(3, 3) = std::nanf("");
  CHECK_THROWS_AS(
      compute_descriptor(obstacles, labels, {50.5, 50.5}, kRoomResolution_m, config, bad),
      std::runtime_error);
  bad.at<float>(3, 3) = -1.0f;
  CHECK_THROWS_AS(
      compute_descriptor(obstacles, labels, {50.5, 50.5}, kRoomResolution_m, config, bad),
      std::runtime_error);
  CHECK_THROWS_AS(compute_descriptor(obstacles, labels, {50.5, 50.5}, kRoomResolution_m, config,
                                     cv::Mat(10, 10, CV_32F, 0.0f)),
                  std::runtime_error);
}

TEST_CASE("line 15 points north (row decreases), line 0 east", "[descriptor]") {
  cv::Mat obstacles(101, 101, CV_8U, cv::Scalar(0));
  obstacles.at<std::uint8_t>(20, 50) = 1;  // north of the centre cell (50, 50): entered at y = 21
  obstacles.at<std::uint8_t>(50, 60) = 1;  // east: entered at x = 60
  DescriptorConfig config = room_config();
  config.range_quantum_m = 0.1;
  const Descriptor d =
      compute_descriptor(obstacles, cv::Mat(), {50.5, 50.5}, kRoomResolution_m, config);
  CHECK(d.range[15] == 59);  // 29.5 px * 0.2 m = 5.9 m
  CHECK(d.range[0] == 19);   // 9.5 px * 0.2 m = 1.9 m
  CHECK(d.range[30] == kInvalidRange);
  CHECK(d.range[45] == kInvalidRange);
}

TEST_CASE("lines leaving the grid are invalid, and config and inputs are validated",
          "[descriptor]") {
  const cv::Mat empty_grid(50, 50, CV_8U, cv::Scalar(0));
  const Descriptor d =
      compute_descriptor(empty_grid, cv::Mat(), {25.0, 25.0}, kRoomResolution_m, room_config());
  for (int i = 0; i < 60; ++i) CHECK(d.range[i] == kInvalidRange);
  DescriptorConfig bad = room_config();
  bad.num_lines = 65;
  std::string why;
  CHECK_FALSE(bad.IsValid(&why));
  CHECK_THROWS_AS(compute_descriptor(empty_grid, cv::Mat(), {25.0, 25.0}, kRoomResolution_m, bad),
                  ugvreg::ConfigError);
  // The resolution is the grid's, checked with it: > 0 and at most 10000 cells of max range.
  CHECK_THROWS_AS(compute_descriptor(empty_grid, cv::Mat(), {25.0, 25.0}, 0.0, room_config()),
                  ugvreg::ConfigError);
  CHECK_THROWS_AS(compute_descriptor(empty_grid, cv::Mat(), {25.0, 25.0}, 0.001, room_config()),
                  ugvreg::ConfigError);
  CHECK_THROWS_AS(
      compute_descriptor(empty_grid, cv::Mat(), {50.0, 25.0}, kRoomResolution_m, room_config()),
      std::runtime_error);
  CHECK_THROWS_AS(
      compute_descriptor(empty_grid, cv::Mat(), {NAN, 25.0}, kRoomResolution_m, room_config()),
      std::runtime_error);
  CHECK_THROWS_AS(compute_descriptor(cv::Mat(50, 50, CV_32F), cv::Mat(), {25.0, 25.0},
                                     kRoomResolution_m, room_config()),
                  std::runtime_error);
  CHECK_THROWS_AS(compute_descriptor(empty_grid, cv::Mat(40, 50, CV_8U), {25.0, 25.0},
                                     kRoomResolution_m, room_config()),
                  std::runtime_error);
}

namespace {

// Random rectangles with random labels; traversable = free.
struct RandomMap {
  cv::Mat obstacles, labels;
  RandomMap(int rows, int cols, int rects, std::uint64_t seed) {
    obstacles = cv::Mat(rows, cols, CV_8U, cv::Scalar(0));
    labels = cv::Mat(rows, cols, CV_8U, cv::Scalar(kInvalidLabel));
    Rng rng(seed);
    for (int k = 0; k < rects; ++k) {
      const int w = 2 + static_cast<int>(rng.below(12)), h = 2 + static_cast<int>(rng.below(12));
      const cv::Rect r(static_cast<int>(rng.below(static_cast<std::uint64_t>(cols - w))),
                       static_cast<int>(rng.below(static_cast<std::uint64_t>(rows - h))), w, h);
      obstacles(r).setTo(1);
      labels(r).setTo(static_cast<int>(rng.below(5)));
    }
  }
};

}  // namespace

TEST_CASE("map descriptors equal compute_descriptor at pixel centres, for any thread count",
          "[descriptor]") {
  const RandomMap m(90, 110, 40, 7);
  DescriptorConfig config;  // 0.34 m/px, 40 m: lines leave this small grid, too
  const cv::Mat traversable = m.obstacles == 0;
  MapDescriptors one;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = compute_map_descriptors(m.obstacles, m.labels, traversable, kMapResolution_m, config);
  }
  const MapDescriptors all =
      compute_map_descriptors(m.obstacles, m.labels, traversable, kMapResolution_m, config);
  REQUIRE(one.size() == static_cast<std::size_t>(cv::countNonZero(traversable)));
  CHECK(one.pixels == all.pixels);
  CHECK(one.range == all.range);
  CHECK(one.label == all.label);
  int hits = 0;
  for (std::size_t p = 0; p < one.size(); p += 7) {
    const cv::Point px = one.pixels[p];
    const Descriptor d = compute_descriptor(m.obstacles, m.labels, {px.x + 0.5, px.y + 0.5},
                                            kMapResolution_m, config);
    for (int i = 0; i < config.num_lines; ++i) {
      REQUIRE(d.range[i] == one.range_of(p)[i]);
      REQUIRE(d.label[i] == one.label_of(p)[i]);
      hits += d.range[i] != kInvalidRange ? 1 : 0;
    }
    for (int i = config.num_lines; i < kDescriptorStride; ++i)
      CHECK(one.range_of(p)[i] == kInvalidRange);
  }
  CHECK(hits > 1000);  // the scene is not trivially empty
}

namespace {

struct LabeledPoint {
  Eigen::Vector2d p;  // continuous pixel coordinates
  int label;
};

// Outlines of random rotated rectangles, sampled every 0.1 px.
std::vector<LabeledPoint> random_outlines(std::uint64_t seed, double size_px) {
  std::vector<LabeledPoint> pts;
  Rng rng(seed);
  for (int k = 0; k < 14; ++k) {
    const Eigen::Vector2d c(rng.uniform(0.1, 0.9) * size_px, rng.uniform(0.1, 0.9) * size_px);
    const double a = rng.uniform(3.0, 15.0), b = rng.uniform(3.0, 25.0),
                 phi = rng.uniform(0.0, kPi);
    const Eigen::Vector2d u(std::cos(phi), std::sin(phi)), v(-std::sin(phi), std::cos(phi));
    const int label = static_cast<int>(rng.below(4));
    const Eigen::Vector2d corners[4] = {c - a * u - b * v, c + a * u - b * v, c + a * u + b * v,
                                        c - a * u + b * v};
    for (int e = 0; e < 4; ++e) {
      const Eigen::Vector2d p0 = corners[e], p1 = corners[(e + 1) % 4];
      const int steps = static_cast<int>((p1 - p0).norm() / 0.1) + 1;
      for (int s = 0; s <= steps; ++s)
        pts.push_back({p0 + (p1 - p0) * (s / static_cast<double>(steps)), label});
    }
  }
  return pts;
}

void rasterise(const std::vector<LabeledPoint>& pts, cv::Mat* obstacles, cv::Mat* labels) {
  for (const auto& lp : pts) {
    const int c = static_cast<int>(std::floor(lp.p.x())),
              r = static_cast<int>(std::floor(lp.p.y()));
    if (c < 0 || r < 0 || c >= obstacles->cols || r >= obstacles->rows) continue;
    obstacles->at<std::uint8_t>(r, c) = 1;
    labels->at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(lp.label);
  }
}

}  // namespace

TEST_CASE("UGV grid of the scene rotated by k*6 deg: the best shift is k", "[descriptor][scorer]") {
  const double size_px = 180.0;
  const auto scene = random_outlines(11, size_px);
  cv::Mat obstacles(180, 180, CV_8U, cv::Scalar(0)),
      labels(180, 180, CV_8U, cv::Scalar(kInvalidLabel));
  rasterise(scene, &obstacles, &labels);
  const DescriptorConfig config;
  const MapDescriptors map =
      compute_map_descriptors(obstacles, labels, obstacles == 0, kMapResolution_m, config);
  // A free pixel near the middle of the map.
  std::size_t index = 0;
  double best_d = 1e9;
  for (std::size_t p = 0; p < map.size(); ++p) {
    const double d = std::hypot(map.pixels[p].x - 90.0, map.pixels[p].y - 90.0);
    if (d < best_d) best_d = d, index = p;
  }
  const Eigen::Vector2d center(map.pixels[index].x + 0.5, map.pixels[index].y + 0.5);
  for (int k : {0, 7, 15, 23, 41, 59}) {
    // The UGV's frame is the map's turned by psi = k * 6 deg: a point at map angle theta lies
    // at UGV angle theta - psi. Rotate the points, then rasterise a UGV-centred grid.
    const double psi = kTwoPi * k / 60.0;
    std::vector<LabeledPoint> local;
    const Eigen::Vector2d ugv_center(120.5, 120.5);
    for (const auto& lp : scene) {
      const Eigen::Vector2d d = lp.p - center;
      const double r = d.norm(), theta = std::atan2(-d.y(), d.x()) - psi;
      local.push_back(
          {ugv_center + r * Eigen::Vector2d(std::cos(theta), -std::sin(theta)), lp.label});
    }
    cv::Mat ugv_obstacles(241, 241, CV_8U, cv::Scalar(0)),
        ugv_labels(241, 241, CV_8U, cv::Scalar(kInvalidLabel));
    rasterise(local, &ugv_obstacles, &ugv_labels);
    const Descriptor ugv =
        compute_descriptor(ugv_obstacles, ugv_labels, {120.5, 120.5}, kMapResolution_m, config);
    for (bool sem : {false, true}) {
      ScoreConfig sc;
      sc.use_semantics = sem;
      const auto scores = score_map(map, ugv, sc);
      INFO("k = " << k << " semantics " << sem << " score " << scores[index].score);
      CHECK(scores[index].shift == k);
      CHECK(scores[index].score >= (sem ? 100.0f : 50.0f));
      const BestScore best = best_score(map, ugv, sc);
      const cv::Point bp = map.pixels[best.index];
      CHECK(std::hypot(bp.x + 0.5 - center.x(), bp.y + 0.5 - center.y()) <= 3.0);
    }
  }
}

TEST_CASE("map descriptors survive their file with passed ranges, and bad files read as absent",
          "[descriptor]") {
  const CrownAndWall scene;
  const cv::Mat &obstacles = scene.obstacles, &labels = scene.labels,
                &visible_from = scene.visible_from;
  const DescriptorConfig config = room_config();
  const fs::path dir =
      fs::temp_directory_path() / ("ugvreg_test_descriptor_file_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  for (bool crowns : {false, true}) {
    const MapDescriptors map =
        compute_map_descriptors(obstacles, labels, obstacles == 0, kRoomResolution_m, config,
                                crowns ? visible_from : cv::Mat());
    REQUIRE(map.passed.empty() == !crowns);
    if (crowns)
      REQUIRE(std::count_if(map.passed.begin(), map.passed.end(),
                            [](std::uint8_t v) { return v != kInvalidRange; }) > 0);
    const fs::path file = dir / "sub" / (crowns ? "crowns.bin" : "plain.bin");
    REQUIRE(write_map_descriptors(file, map));
    const auto back = read_map_descriptors(file);
    REQUIRE(back.has_value());
    CHECK(back->num_lines == map.num_lines);
    CHECK(back->pixels == map.pixels);
    CHECK(back->range == map.range);
    CHECK(back->label == map.label);
    CHECK(back->passed == map.passed);
    // Truncated, or with bytes appended: absent, so the caller recomputes.
    const auto size = fs::file_size(file);
    fs::resize_file(file, size - 1);
    CHECK_FALSE(read_map_descriptors(file).has_value());
    fs::resize_file(file, size + 1);
    CHECK_FALSE(read_map_descriptors(file).has_value());
    // One flipped bit anywhere (header, a pixel, a range, the checksum): absent.
    REQUIRE(write_map_descriptors(file, map));
    for (std::uintmax_t at : {std::uintmax_t{9}, std::uintmax_t{25}, size / 2, size - 3}) {
      std::string bytes;
      {
        std::ifstream in(file, std::ios::binary);
        bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      }
      bytes[at] = static_cast<char>(bytes[at] ^ 0x10);
      const fs::path flipped = dir / "flipped.bin";
      std::ofstream(flipped, std::ios::binary) << bytes;
      INFO("bit flipped at byte " << at << " of " << size);
      CHECK_FALSE(read_map_descriptors(flipped).has_value());
    }
    // A size field claiming 2^40 pixels: rejected against the file's size, nothing allocated.
    {
      std::fstream io(file, std::ios::in | std::ios::out | std::ios::binary);
      const std::uint64_t huge = std::uint64_t{1} << 40;
      io.seekp(8);
      io.write(reinterpret_cast<const char*>(&huge), 8);
    }
    CHECK_FALSE(read_map_descriptors(file).has_value());
  }
  CHECK_FALSE(read_map_descriptors(dir / "missing.bin").has_value());
  fs::remove_all(dir);
}
