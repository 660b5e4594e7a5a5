// The streaming Localizer and the grid tracker (localizer.hpp, grid_tracker.hpp).
//  - On a hand-assembled log: the streaming Localizer gives exactly what observe() + track()
//    give, for both trackers, and the estimate at frame k does not change when the frames
//    after k are removed from the dataset (causality).
//  - On hand-built observations with a known answer (a score bump that follows the true
//    trajectory, SLAM in a rotated, offset frame): the grid tracker fixes within a few frames,
//    with the right heading and a covariance whose 95 % ellipse holds the truth; it reports
//    `lost` after a kidnapping and a SLAM reset and finds the robot again; it dead-reckons
//    through frames without a scan with growing uncertainty.
#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "hand_log.hpp"
#include "localizer/localizer.hpp"
#include "localizer/pipeline.hpp"

using namespace localizer;
namespace fs = std::filesystem;

namespace {

struct Scratch : hand_log::Scratch {
  explicit Scratch(const std::string& name) : hand_log::Scratch("test_localizer", name) {}
};

LocalizerConfig log_config(TrackerKind tracker) {
  LocalizerConfig c;
  c.method = Method::kRange;
  c.tracker = tracker;
  c.score.range_threshold_m = 1.0;  // exact geometry (test_real_log.cpp)
  return c;
}

bool same(const Estimate& a, const Estimate& b) {
  return a.status == b.status && a.position_map == b.position_map && a.yaw_rad == b.yaw_rad &&
         a.covariance_m2 == b.covariance_m2 && a.yaw_sigma_rad == b.yaw_sigma_rad &&
         a.mode_mass == b.mode_mass;
}

// Keeps the first `n` lines after the header of a CSV / the first n poses of a TUM file.
void truncate_lines(const fs::path& file, std::size_t keep_after_header, bool has_header) {
  std::ifstream in(file);
  std::string line, out;
  std::size_t kept = 0;
  bool header = has_header;
  while (std::getline(in, line)) {
    if (header || (!line.empty() && line[0] == '#')) {
      out += line + "\n";
      header = false;
      continue;
    }
    if (kept++ < keep_after_header) out += line + "\n";
  }
  in.close();
  std::ofstream(file) << out;
}

}  // namespace

TEST_CASE("the streaming Localizer gives what observe() + track() give, for both trackers",
          "[localizer]") {
  const Scratch scratch("stream");
  const Dataset dataset = Dataset::open(scratch.dir);
  for (const TrackerKind tracker : {TrackerKind::kGrid, TrackerKind::kPaper}) {
    const LocalizerConfig config = log_config(tracker);
    const Observations obs = observe(dataset, config, nullptr);
    const LocalizationResult batch = track(obs, dataset.slam(), config, 7);
    Localizer loc(dataset.aerial(), dataset.calibration(), config, nullptr, 7);
    Localizer everywhere(dataset.aerial(), dataset.calibration(), config, nullptr,
                         7);  // S on every pixel
    int partial_frames = 0;
    for (std::size_t k = 0; k < dataset.frames().size(); ++k) {
      const FrameResult r = loc.process(dataset.load_frame(k));
      INFO("tracker " << (tracker == TrackerKind::kGrid ? "grid" : "paper") << ", frame " << k);
      CHECK(same(r.estimate, batch.frames[k].estimate));
      CHECK(
          same(everywhere.process(dataset.load_frame(k), true).estimate, batch.frames[k].estimate));
      CHECK(everywhere.last_observation().scores == obs.frames[k].scores);
      // The Localizer scores only the pixels its tracker asks for (the grid tracker: its window
      // and a coarse lattice once it tracks surely); those equal the batch's scores.
      const std::vector<float>& scores = loc.last_observation().scores;
      REQUIRE(scores.size() == obs.frames[k].scores.size());
      std::size_t unscored = 0, differing = 0;
      for (std::size_t i = 0; i < scores.size(); ++i) {
        if (scores[i] == kNotScored)
          ++unscored;
        else
          differing += scores[i] != obs.frames[k].scores[i];
      }
      CHECK(differing == 0);
      CHECK(unscored < scores.size());
      if (unscored == 0) CHECK(loc.last_observation().best == obs.frames[k].best);
      partial_frames += unscored > 0;
    }
    // The grid tracker's window engages on this log, the paper tracker always scores everything.
    if (tracker == TrackerKind::kGrid)
      CHECK(partial_frames >= 3);
    else
      CHECK(partial_frames == 0);
    int inliers = -1;
    const std::vector<StampedPose> full = loc.full(&inliers);
    REQUIRE(full.size() == batch.full.size());
    CHECK(inliers == batch.full_inliers);
    for (std::size_t k = 0; k < full.size(); ++k) CHECK(full[k].T.isApprox(batch.full[k].T, 0.0));
    // The grid tracker finds the hand-made log's robot: the last frames are tracked within 1 m.
    if (tracker == TrackerKind::kGrid) {
      const std::vector<hand_log::TruePose> truth = hand_log::truth();
      const Estimate& last = batch.frames.back().estimate;
      CHECK(last.status == TrackStatus::kTracking);
      CHECK((last.position_map - Eigen::Vector2d(truth.back().x, truth.back().y)).norm() < 1.0);
    }
  }
  // Frames must come in time order.
  Localizer loc(dataset.aerial(), dataset.calibration(), log_config(TrackerKind::kGrid), nullptr);
  loc.process(dataset.load_frame(3));
  CHECK_THROWS_AS(loc.process(dataset.load_frame(2)), std::invalid_argument);
}

TEST_CASE("the estimate at frame k is the same when the frames after k are removed",
          "[localizer]") {
  const Scratch whole("causal_whole");
  const Dataset full_dataset = Dataset::open(whole.dir);
  const LocalizerConfig config = log_config(TrackerKind::kGrid);
  const LocalizationResult all =
      track(observe(full_dataset, config, nullptr), full_dataset.slam(), config, 1);
  for (const std::size_t k : {std::size_t{2}, std::size_t{8}}) {
    const Scratch cut("causal_cut");
    truncate_lines(cut.dir / "sensor/frames.csv", k + 1, true);
    truncate_lines(cut.dir / "sensor/slam.txt", k + 1, false);
    const Dataset shorter = Dataset::open(cut.dir);
    REQUIRE(shorter.frames().size() == k + 1);
    const LocalizationResult part =
        track(observe(shorter, config, nullptr), shorter.slam(), config, 1);
    INFO("frame " << k);
    CHECK(same(part.frames[k].estimate, all.frames[k].estimate));
  }
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRes_m = 0.5;
constexpr int kSize_px = 240;  // 120 m square: map x east [0, 120], y north [0, 120]

struct TruePose {
  Eigen::Vector2d p;
  double yaw_rad;
};

// A closed loop of streets around a block, 1.5 m per frame: east along y = 30, north along
// x = 90, west along y = 90, south along x = 30, repeated.
std::vector<TruePose> loop_route(int frames) {
  std::vector<TruePose> poses;
  double s = 0.0;
  for (int k = 0; k < frames; ++k, s += 1.5) {
    const double side = 60.0, u = std::fmod(s, 4 * side);
    if (u < side)
      poses.push_back({{30.0 + u, 30.0}, 0.0});
    else if (u < 2 * side)
      poses.push_back({{90.0, 30.0 + (u - side)}, kPi / 2});
    else if (u < 3 * side)
      poses.push_back({{90.0 - (u - 2 * side), 90.0}, kPi});
    else
      poses.push_back({{30.0, 90.0 - (u - 3 * side)}, -kPi / 2});
  }
  return poses;
}

// SLAM sees the true motion from a frame rotated by `rotation_deg` and offset.
StampedPose slam_pose(double t, const TruePose& p, double rotation_deg,
                      const Eigen::Vector2d& offset) {
  const double a = rotation_deg * kPi / 180.0;
  StampedPose s;
  s.t_s = t;
  s.T.linear() = Eigen::AngleAxisd(p.yaw_rad + a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  s.T.translation().head<2>() = Eigen::Rotation2Dd(a) * p.p + offset;
  return s;
}

// The whole map is ground; S is 20 everywhere plus a bump of 15 (sigma 1 m) at `peak`, and
// the heading shift of every pixel is the one of `yaw_rad` (60 lines).
struct Bench {
  MapModel map;
  Bench() {
    map.grid = MapGrid{kRes_m, 0.0, kSize_px * kRes_m, kSize_px, kSize_px};
    map.ground = cv::Mat(kSize_px, kSize_px, CV_8U, cv::Scalar(255));
    map.index_of_pixel = cv::Mat(kSize_px, kSize_px, CV_32S);
    for (int r = 0; r < kSize_px; ++r)
      for (int c = 0; c < kSize_px; ++c) {
        map.index_of_pixel.at<int>(r, c) = static_cast<int>(map.descriptors.pixels.size());
        map.descriptors.pixels.emplace_back(c, r);
      }
  }
  FrameObservation observe(int index, double t, const Eigen::Vector2d& peak, double yaw_rad) const {
    FrameObservation f;
    f.index = index;
    f.t_s = t;
    const int shift =
        static_cast<int>(std::lround(std::remainder(yaw_rad, 2 * kPi) / (2 * kPi) * 60 + 60)) % 60;
    for (const cv::Point& px : map.descriptors.pixels) {
      const Eigen::Vector2d m = map.grid.pixel_to_map({px.x + 0.5, px.y + 0.5});
      f.scores.push_back(
          static_cast<float>(20.0 + 15.0 * std::exp(-0.5 * (m - peak).squaredNorm())));
      f.shifts.push_back(static_cast<std::uint8_t>(shift));
    }
    for (std::size_t i = 1; i < f.scores.size(); ++i)
      if (f.scores[i] > f.scores[f.best]) f.best = i;
    const cv::Point b = map.descriptors.pixels[f.best];
    f.prediction_map = map.grid.pixel_to_map({b.x + 0.5, b.y + 0.5});
    f.best_score = f.scores[f.best];
    f.heading_rad = shift * 2 * kPi / 60;
    return f;
  }
};

// RANGE-SEMANTIC's likelihood sharpness (GridTrackerConfig::score_beta_semantic); the bench's
// scores stand for any descriptor.
LocalizerConfig grid_config() {
  LocalizerConfig c;
  c.method = Method::kRangeSemantic;
  c.tracker = TrackerKind::kGrid;
  return c;
}

double nees(const Estimate& e, const Eigen::Vector2d& truth) {
  const Eigen::Vector2d d = truth - e.position_map;
  return d.dot(e.covariance_m2.inverse() * d);
}

}  // namespace

TEST_CASE("grid tracker: a fix within three frames, the right heading, an honest covariance",
          "[localizer][grid]") {
  const Bench bench;
  const std::unique_ptr<Tracker> tracker = make_tracker(bench.map, grid_config(), 1);
  const std::vector<TruePose> route = loop_route(80);
  int first_fix = -1, inside = 0, tracking = 0;
  for (std::size_t k = 0; k < route.size(); ++k) {
    const FrameResult r = tracker->step(
        bench.observe(static_cast<int>(k), static_cast<double>(k), route[k].p, route[k].yaw_rad),
        slam_pose(static_cast<double>(k), route[k], 30.0, {5.0, -3.0}));
    const Estimate& e = r.estimate;
    const double err = (e.position_map - route[k].p).norm();
    INFO("frame " << k << " status " << status_name(e.status) << " error " << err << " m, mass "
                  << e.mode_mass);
    if (e.status != TrackStatus::kTracking) {
      CHECK(first_fix < 0);  // once fixed on a clean run, it stays fixed
      continue;
    }
    if (first_fix < 0) first_fix = static_cast<int>(k);
    ++tracking;
    CHECK(err < 1.0);
    const double yaw_err = std::abs(std::remainder(e.yaw_rad - route[k].yaw_rad, 2 * kPi));
    CHECK(yaw_err <= 3.0 * e.yaw_sigma_rad);  // the heading's uncertainty is honest
    if (static_cast<int>(k) >= first_fix + 5) {
      CHECK(yaw_err < 3.0 * kPi / 180.0);
      CHECK(e.yaw_sigma_rad < 5.0 * kPi / 180.0);
    }
    inside += nees(e, route[k].p) <= 5.991;
  }
  CHECK(first_fix >= 0);
  CHECK(first_fix <= 2);
  // The truth lies inside the 95 % ellipse on most tracking frames (an over-confident filter
  // fails this; the bump's exact centre makes some under-confidence expected).
  CHECK(static_cast<double>(inside) / tracking > 0.85);
}

TEST_CASE("grid tracker: a kidnapped robot is reported lost and found again", "[localizer][grid]") {
  const Bench bench;
  const std::unique_ptr<Tracker> tracker = make_tracker(bench.map, grid_config(), 1);
  const std::vector<TruePose> before = loop_route(30);  // along y = 30 to x = 73.5
  // Carried to the west street (x = 30) going south, SLAM unaware: its motion continues.
  std::vector<TruePose> after;
  for (int k = 0; k < 40; ++k) after.push_back({{30.0, 80.0 - 1.5 * k}, -kPi / 2});
  const int fault = static_cast<int>(before.size());
  int lost_at = -1, found_at = -1;
  // SLAM integrates the robot's own motion, frame to frame in the robot's frame; the carry
  // (from the last pose before the fault to the first after it) is invisible to it.
  auto iso = [](const TruePose& p) {
    return Eigen::Translation2d(p.p) * Eigen::Rotation2Dd(p.yaw_rad);
  };
  Eigen::Isometry2d slam_T = Eigen::Translation2d(5.0, -3.0) *
                             Eigen::Rotation2Dd(30.0 * kPi / 180.0) * iso(before.front());
  for (int k = 0; k < fault + static_cast<int>(after.size()); ++k) {
    const TruePose& truth = k < fault ? before[static_cast<std::size_t>(k)]
                                      : after[static_cast<std::size_t>(k - fault)];
    if (k > 0 && k != fault) {
      const TruePose& prev = k - 1 < fault ? before[static_cast<std::size_t>(k - 1)]
                                           : after[static_cast<std::size_t>(k - 1 - fault)];
      slam_T = slam_T * (iso(prev).inverse() * iso(truth));
    }
    StampedPose slam;
    slam.t_s = k;
    slam.T.linear().topLeftCorner<2, 2>() = slam_T.linear();
    slam.T.translation().head<2>() = slam_T.translation();
    const FrameResult r = tracker->step(bench.observe(k, k, truth.p, truth.yaw_rad), slam);
    const Estimate& e = r.estimate;
    const double err = (e.position_map - truth.p).norm();
    INFO("frame " << k << " status " << status_name(e.status) << " error " << err << " m");
    if (k >= 10 && k < fault) CHECK(e.status == TrackStatus::kTracking);
    if (e.status == TrackStatus::kTracking) CHECK(err < 10.0);  // never confidently wrong
    if (k >= fault && lost_at < 0 && e.status != TrackStatus::kTracking) lost_at = k;
    if (lost_at >= 0 && found_at < 0 && e.status == TrackStatus::kTracking && err <= 2.0)
      found_at = k;
  }
  REQUIRE(lost_at >= 0);
  CHECK(lost_at == fault);  // the first frame after the carry disagrees with the estimate
  REQUIRE(found_at >= 0);
  CHECK(found_at - fault <= 20);
}

TEST_CASE("grid tracker: a SLAM reset is a fault, the robot is found again", "[localizer][grid]") {
  const Bench bench;
  const std::unique_ptr<Tracker> tracker = make_tracker(bench.map, grid_config(), 1);
  const std::vector<TruePose> route = loop_route(90);
  const int reset = 45;
  bool lost = false;
  int found_at = -1;
  for (int k = 0; k < static_cast<int>(route.size()); ++k) {
    StampedPose slam = slam_pose(k, route[static_cast<std::size_t>(k)], 30.0, {5.0, -3.0});
    if (k >= reset) {  // SLAM restarts at identity: poses relative to the pose at the reset
      const StampedPose at_reset = slam_pose(reset, route[reset], 30.0, {5.0, -3.0});
      slam.T = at_reset.T.inverse() * slam.T;
    }
    const FrameResult r = tracker->step(bench.observe(k, k, route[static_cast<std::size_t>(k)].p,
                                                      route[static_cast<std::size_t>(k)].yaw_rad),
                                        slam);
    const double err = (r.estimate.position_map - route[static_cast<std::size_t>(k)].p).norm();
    INFO("frame " << k << " status " << status_name(r.estimate.status) << " error " << err << " m");
    if (k == reset) {
      CHECK(r.estimate.status == TrackStatus::kLost);
      CHECK(r.estimate.yaw_sigma_rad >
            30.0 * kPi / 180.0);  // the SLAM-map rotation is unknown again
      CHECK(err < 5.0);           // the impossible step was not applied
    }
    lost = lost || (k >= reset && r.estimate.status == TrackStatus::kLost);
    if (r.estimate.status == TrackStatus::kTracking) CHECK(err < 10.0);
    if (k > reset && found_at < 0 && r.estimate.status == TrackStatus::kTracking && err <= 2.0)
      found_at = k;
  }
  CHECK(lost);
  REQUIRE(found_at > 0);
  CHECK(found_at - reset <= 20);
}

TEST_CASE("grid tracker: frames without a scan are dead-reckoned with growing uncertainty",
          "[localizer][grid]") {
  const Bench bench;
  const std::unique_ptr<Tracker> tracker = make_tracker(bench.map, grid_config(), 1);
  const std::vector<TruePose> route = loop_route(40);
  double previous_trace = 0.0;
  for (int k = 0; k < static_cast<int>(route.size()); ++k) {
    const TruePose& p = route[static_cast<std::size_t>(k)];
    FrameObservation f = bench.observe(k, k, p.p, p.yaw_rad);
    const bool blackout = k >= 20 && k < 30;
    if (blackout) {
      f = FrameObservation{};
      f.index = k;
      f.t_s = k;
      f.has_scan = false;
    }
    const FrameResult r = tracker->step(f, slam_pose(k, p, 30.0, {5.0, -3.0}));
    const double err = (r.estimate.position_map - p.p).norm();
    INFO("frame " << k << " error " << err << " m, status " << status_name(r.estimate.status));
    if (blackout) {
      CHECK(r.estimate.covariance_m2.trace() > previous_trace);  // it grows while nothing is seen
      CHECK(err < 2.0);                                          // SLAM carries the estimate
    }
    if (k == 32) CHECK(r.estimate.status == TrackStatus::kTracking);
    previous_trace = r.estimate.covariance_m2.trace();
  }
}
