// Odometry prior (§III-B): Umeyama and RANSAC recover known transforms.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "localizer/alignment.hpp"
#include "localizer/rng.hpp"

using namespace localizer;

namespace {

Similarity2 make_transform(double yaw, Eigen::Vector2d t, double scale) {
  Similarity2 T;
  T.R << std::cos(yaw), -std::sin(yaw), std::sin(yaw), std::cos(yaw);
  T.t = t;
  T.scale = scale;
  return T;
}

// A wiggly trajectory of n points, ~100 m across.
std::vector<Eigen::Vector2d> trajectory(int n, std::uint64_t seed) {
  std::vector<Eigen::Vector2d> pts;
  Rng rng(seed);
  for (int i = 0; i < n; ++i) {
    const double s = 2.0 * i;
    pts.emplace_back(s + rng.uniform(-1.0, 1.0),
                     20.0 * std::sin(s / 30.0) + rng.uniform(-1.0, 1.0));
  }
  return pts;
}

void check_same(const Similarity2& a, const Similarity2& b, double tol) {
  CHECK((a.R - b.R).norm() < tol);
  CHECK((a.t - b.t).norm() < tol);
  CHECK(std::abs(a.scale - b.scale) < tol);
}

}  // namespace

TEST_CASE("umeyama_2d recovers a rigid transform exactly", "[alignment]") {
  const auto src = trajectory(30, 1);
  const Similarity2 T = make_transform(2.1, {350.0, -42.0}, 1.0);
  std::vector<Eigen::Vector2d> dst;
  for (const auto& p : src) dst.push_back(T(p));
  const auto fit = umeyama_2d(src, dst, false);
  REQUIRE(fit);
  check_same(*fit, T, 1e-9);
  CHECK(std::abs(fit->yaw_rad() - 2.1) < 1e-12);
}

TEST_CASE("umeyama_2d recovers a similarity transform exactly", "[alignment]") {
  const auto src = trajectory(30, 2);
  const Similarity2 T = make_transform(-0.7, {12.0, 8.0}, 2.94);
  std::vector<Eigen::Vector2d> dst;
  for (const auto& p : src) dst.push_back(T(p));
  const auto fit = umeyama_2d(src, dst, true);
  REQUIRE(fit);
  check_same(*fit, T, 1e-9);
  // Rigid fit to scaled data keeps scale 1 and the right rotation.
  const auto rigid = umeyama_2d(src, dst, false);
  REQUIRE(rigid);
  CHECK(rigid->scale == 1.0);
  CHECK((rigid->R - T.R).norm() < 1e-9);
}

TEST_CASE("umeyama_2d: degenerate inputs give nullopt", "[alignment]") {
  const std::vector<Eigen::Vector2d> one{{1.0, 2.0}};
  CHECK_FALSE(umeyama_2d(one, one, false));
  const std::vector<Eigen::Vector2d> same{{1.0, 2.0}, {1.0, 2.0}, {1.0, 2.0}};
  const std::vector<Eigen::Vector2d> spread{{0.0, 0.0}, {1.0, 0.0}, {0.0, 1.0}};
  CHECK_FALSE(umeyama_2d(same, spread, false));  // coincident sources
  CHECK_FALSE(umeyama_2d(spread, same, true));   // coincident destinations
  CHECK_FALSE(umeyama_2d(spread, one, false));   // sizes differ
  std::vector<Eigen::Vector2d> nan = spread;
  nan[1].x() = NAN;
  CHECK_FALSE(umeyama_2d(nan, spread, false));
}

TEST_CASE("ransac_align recovers the transform with 40 % outliers, deterministically",
          "[alignment]") {
  const auto src = trajectory(100, 3);
  for (bool with_scale : {false, true}) {
    const Similarity2 T = make_transform(0.9, {-220.0, 515.0}, with_scale ? 0.6 : 1.0);
    std::vector<Eigen::Vector2d> dst;
    Rng rng(17);
    std::vector<bool> outlier(src.size());
    for (std::size_t i = 0; i < src.size(); ++i) {
      outlier[i] = rng.uniform() < 0.4;
      const Eigen::Vector2d noise(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5));
      const Eigen::Vector2d scatter(rng.uniform(-150.0, 150.0), rng.uniform(-150.0, 150.0));
      dst.push_back(outlier[i] ? T(src[i]) + scatter : T(src[i]) + noise);
    }
    RansacConfig config;
    config.with_scale = with_scale;
    const RansacResult r = ransac_align(src, dst, config, 42);
    INFO("with_scale " << with_scale);
    REQUIRE(r.converged);
    CHECK(std::abs(r.T_dst_src.yaw_rad() - 0.9) < 0.01);
    CHECK((r.T_dst_src.t - T.t).norm() < 2.0);
    CHECK(std::abs(r.T_dst_src.scale - T.scale) < 0.01);
    int true_inliers_found = 0, outliers_accepted = 0;
    for (int i : r.inliers) {
      if (outlier[static_cast<std::size_t>(i)]) {
        // An outlier may land within the threshold by chance; it must then be close.
        CHECK((r.T_dst_src(src[static_cast<std::size_t>(i)]) - dst[static_cast<std::size_t>(i)])
                  .norm() < 6.0);
        ++outliers_accepted;
      } else {
        ++true_inliers_found;
      }
    }
    CHECK(true_inliers_found ==
          static_cast<int>(std::count(outlier.begin(), outlier.end(), false)));
    CHECK(outliers_accepted <= 2);
    // Residual covariance: noise variance (1/12 per axis) + the 1 m floor.
    CHECK(r.residual_covariance(0, 0) > 1.0);
    CHECK(r.residual_covariance(0, 0) < 1.3);
    const RansacResult again = ransac_align(src, dst, config, 42);
    CHECK(again.inliers == r.inliers);
    CHECK(again.T_dst_src.R == r.T_dst_src.R);
    CHECK(again.T_dst_src.t == r.T_dst_src.t);
  }
}

TEST_CASE("ransac_align: degenerate inputs do not converge", "[alignment]") {
  const RansacConfig config;
  CHECK_FALSE(ransac_align({}, {}, config, 1).converged);
  const std::vector<Eigen::Vector2d> one{{1.0, 2.0}};
  CHECK_FALSE(ransac_align(one, one, config, 1).converged);
  // All sources within the minimum sample separation.
  const std::vector<Eigen::Vector2d> clustered{{0, 0}, {1, 0},     {0, 1},
                                               {1, 1}, {0.5, 0.5}, {0.2, 0.7}};
  CHECK_FALSE(ransac_align(clustered, clustered, config, 1).converged);
  // Too few inliers: 4 points, 5 required.
  RansacConfig five = config;
  five.min_inliers = 5;
  const std::vector<Eigen::Vector2d> four{{0, 0}, {10, 0}, {0, 10}, {10, 10}};
  CHECK_FALSE(ransac_align(four, four, five, 1).converged);
  five.min_inliers = 4;
  CHECK(ransac_align(four, four, five, 1).converged);
  CHECK_THROWS_AS(ransac_align(four, one, config, 1), std::runtime_error);
}
