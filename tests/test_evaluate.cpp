// evaluate.cpp: error statistics and trajectory matching, against hand-computed answers.
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "evaluate.hpp"

namespace {

using localizer::StampedPose;

StampedPose pose(double t_s, double x, double y, double yaw_deg = 0.0, double z = 0.0) {
  StampedPose p;
  p.t_s = t_s;
  p.T.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p.T.translation() << x, y, z;
  return p;
}

// Truth and GPS at the origin at t0, t0 + 1, ...; the estimate errors[k] m east of it.
double time_to_first_fix(const std::vector<double>& errors, double t0 = 10.0) {
  std::vector<StampedPose> estimate, truth;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    estimate.push_back(pose(t0 + static_cast<double>(k), errors[k], 0.0));
    truth.push_back(pose(t0 + static_cast<double>(k), 0.0, 0.0));
  }
  return ugvreg::evaluate_trajectory(estimate, truth, truth, "online.txt").time_to_first_fix_s;
}

}  // namespace

TEST_CASE("error statistics: mean, linear-interpolated median and p95, max", "[evaluate]") {
  // Sorted: 1 2 3 4 10. Median at position 2 -> 3; p95 at position 3.8 -> 4 + 0.8 * 6 = 8.8.
  const ugvreg::ErrorStats s = ugvreg::error_stats({10.0, 2.0, 4.0, 1.0, 3.0});
  CHECK(s.count == 5u);
  CHECK(s.mean_m == Approx(4.0));
  CHECK(s.median_m == Approx(3.0));
  CHECK(s.p95_m == Approx(8.8));
  CHECK(s.max_m == Approx(10.0));
  // An even count interpolates the median between the middle two.
  CHECK(ugvreg::error_stats({4.0, 1.0}).median_m == Approx(2.5));
  CHECK(ugvreg::error_stats({}).count == 0u);
}

TEST_CASE("evaluate_trajectory: planar errors vs truth and vs GPS, each with its own statistics",
          "[evaluate]") {
  const std::vector<StampedPose> estimate{pose(0, 0, 0), pose(1, 10, 0), pose(2, 0, 0)};
  // Truth 5 m (a 3-4-5 triangle; its 50 m height is ignored), 0 m and 1 m away.
  const std::vector<StampedPose> truth{pose(0, 3, 4, 0, 50), pose(1, 10, 0), pose(2, 0, -1)};
  // GPS 2 m, 10 m (6-8-10) and 0 m away (its -7 m height ignored).
  const std::vector<StampedPose> gps{pose(0, 0, 2), pose(1, 16, 8), pose(2, 0, 0, 0, -7)};
  const ugvreg::TrajectoryErrors e =
      ugvreg::evaluate_trajectory(estimate, truth, gps, "online.txt");
  REQUIRE(e.t_s.size() == 3u);
  CHECK(e.t_s[2] == 2.0);
  REQUIRE(e.error_truth_m.size() == 3u);
  CHECK(e.error_truth_m[0] == Approx(5.0));
  CHECK(e.error_truth_m[1] == Approx(0.0).margin(1e-12));
  CHECK(e.error_truth_m[2] == Approx(1.0));
  REQUIRE(e.error_gps_m.size() == 3u);
  CHECK(e.error_gps_m[0] == Approx(2.0));
  CHECK(e.error_gps_m[1] == Approx(10.0));
  CHECK(e.error_gps_m[2] == Approx(0.0).margin(1e-12));
  // vs truth, sorted 0 1 5: mean 2, median 1, p95 at position 1.9 -> 1 + 0.9 * 4 = 4.6, max 5.
  CHECK(e.vs_truth.count == 3u);
  CHECK(e.vs_truth.mean_m == Approx(2.0));
  CHECK(e.vs_truth.median_m == Approx(1.0));
  CHECK(e.vs_truth.p95_m == Approx(4.6));
  CHECK(e.vs_truth.max_m == Approx(5.0));
  // vs GPS, sorted 0 2 10: mean 4, median 2, p95 2 + 0.9 * 8 = 9.2, max 10.
  CHECK(e.vs_gps.count == 3u);
  CHECK(e.vs_gps.mean_m == Approx(4.0));
  CHECK(e.vs_gps.median_m == Approx(2.0));
  CHECK(e.vs_gps.p95_m == Approx(9.2));
  CHECK(e.vs_gps.max_m == Approx(10.0));
  CHECK(e.mean_heading_error_deg == Approx(0.0).margin(1e-9));
}

TEST_CASE("evaluate_trajectory: the heading error wraps at plus or minus 180 degrees",
          "[evaluate]") {
  // (estimate, truth) yaw: (179, -179) -> 2, not 358; (10, -20) -> 30; (-170, 170) -> 20; (90, 90)
  // -> 0.
  const std::vector<StampedPose> estimate{pose(0, 0, 0, 179), pose(1, 0, 0, 10),
                                          pose(2, 0, 0, -170), pose(3, 0, 0, 90)};
  const std::vector<StampedPose> truth{pose(0, 0, 0, -179), pose(1, 0, 0, -20), pose(2, 0, 0, 170),
                                       pose(3, 0, 0, 90)};
  const ugvreg::TrajectoryErrors e =
      ugvreg::evaluate_trajectory(estimate, truth, truth, "online.txt");
  REQUIRE(e.heading_error_deg.size() == 4u);
  CHECK(e.heading_error_deg[0] == Approx(2.0));
  CHECK(e.heading_error_deg[1] == Approx(30.0));
  CHECK(e.heading_error_deg[2] == Approx(20.0));
  CHECK(e.heading_error_deg[3] == Approx(0.0).margin(1e-9));
  CHECK(e.mean_heading_error_deg == Approx(13.0));  // (2 + 30 + 20 + 0) / 4
}

TEST_CASE(
    "evaluate_trajectory: time to first fix, from the first estimate, after which the error stays "
    "under 5 m",
    "[evaluate]") {
  // Estimates at t = 10, 11, ...: under 5 m from the 4th on (t = 13) -> 3 s, not 1 s (the first
  // frame under 5 m) nor 13 s (the absolute time).
  CHECK(time_to_first_fix({8, 3, 6, 4, 2, 1}) == Approx(3.0));
  // A later excursion above 5 m moves it.
  CHECK(time_to_first_fix({8, 3, 3, 2, 7, 1}) == Approx(5.0));
  // Exactly 5 m is not under 5 m.
  CHECK(time_to_first_fix({8, 5, 4}) == Approx(2.0));
  // Under 5 m from the start: 0 s.
  CHECK(time_to_first_fix({1, 2, 3}) == Approx(0.0).margin(1e-12));
  // Never: the last estimate is above 5 m, or there is none.
  CHECK(time_to_first_fix({1, 2, 7}) == -1.0);
  CHECK(time_to_first_fix({}) == -1.0);
}

TEST_CASE(
    "evaluate_trajectory: an estimate matches truth and GPS within 1 ms, else a DatasetError names "
    "the estimate file",
    "[evaluate]") {
  const std::vector<StampedPose> truth{pose(0, 0, 0), pose(1, 10, 0), pose(2, 20, 0)};
  const std::vector<StampedPose> gps{pose(0, 0, 3), pose(1, 10, 3), pose(2, 20, 3)};
  // 0.5 ms before and after t = 1 s: both match the second pose.
  const ugvreg::TrajectoryErrors e = ugvreg::evaluate_trajectory(
      {pose(0.9995, 10, 0), pose(1.0005, 10, 0)}, truth, gps, "run7/online.txt");
  REQUIRE(e.error_truth_m.size() == 2u);
  CHECK(e.error_truth_m[0] == Approx(0.0).margin(1e-12));
  CHECK(e.error_truth_m[1] == Approx(0.0).margin(1e-12));
  CHECK(e.error_gps_m[0] == Approx(3.0));
  CHECK(e.error_gps_m[1] == Approx(3.0));
  CHECK(e.t_s[1] == 1.0005);  // the estimate's own time
  // 2 ms after or before: no pose to compare with.
  for (const double t_s : {1.002, 0.998}) {
    INFO("estimate at t = " << t_s);
    const std::vector<StampedPose> off{pose(t_s, 10, 0)};
    CHECK_THROWS_AS(ugvreg::evaluate_trajectory(off, truth, gps, "run7/online.txt"),
                    localizer::DatasetError);
    CHECK_THROWS_WITH(ugvreg::evaluate_trajectory(off, truth, gps, "run7/online.txt"),
                      Catch::Contains("run7/online.txt") && Catch::Contains("no truth/GPS pose"));
  }
  // A GPS fix missing at a time that truth has is as bad.
  const std::vector<StampedPose> gps_gap{pose(0, 0, 3), pose(2, 20, 3)};
  CHECK_THROWS_WITH(
      ugvreg::evaluate_trajectory({pose(1, 10, 0)}, truth, gps_gap, "run7/online.txt"),
      Catch::Contains("run7/online.txt"));
}

TEST_CASE(
    "sharpest_turn: the middle of the largest heading change, wrapped at 180 degrees, lowest index "
    "on ties",
    "[evaluate]") {
  const auto route = [](const std::vector<double>& yaw_deg) {
    std::vector<StampedPose> truth;
    for (std::size_t k = 0; k < yaw_deg.size(); ++k)
      truth.push_back(pose(static_cast<double>(k), 0, 0, yaw_deg[k]));
    return truth;
  };
  // half = 3: the turn at k is |yaw[k+3] - yaw[k-3]|: 30 at k = 3, then 90 at k = 4 .. 8 -> 4.
  CHECK(ugvreg::sharpest_turn(route({0, 0, 0, 0, 0, 0, 30, 90, 90, 90, 90, 90})) == 4u);
  // half = 1 across the wrap: 170 -> -170 is a 20 degree turn (k = 1), not 340; then 40 (k = 2) and
  // 70 (k = 3).
  CHECK(ugvreg::sharpest_turn(route({170, -170, -170, -130, -100}), 1) == 3u);
  // Too short for a frame with `half` frames either side: 0.
  CHECK(ugvreg::sharpest_turn(route({0, 10, 20, 30, 40, 50})) == 0u);
  CHECK(ugvreg::sharpest_turn({}) == 0u);
  CHECK(ugvreg::sharpest_turn(route({0, 10, 20, 30, 40, 50, 60})) ==
        3u);  // the one frame that has 3 either side
}
