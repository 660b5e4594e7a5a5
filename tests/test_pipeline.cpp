// track() (§III-B, §III-C) on hand-built observations with a known answer: a score map S that
// peaks at a chosen place each frame, and a SLAM trajectory that is the true one seen from a
// rotated, offset frame. No dataset and no descriptors: what is checked is the online part of
// the method, the RANSAC + Procrustes prior, the particle filter that follows it, the
// re-localization when the two disagree, and the FULL fit.
#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "localizer/pipeline.hpp"

using namespace localizer;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRes_m = 0.5;
constexpr int kSize_px = 120;  // 60 m square: map x east [0, 60], y north [0, 60]

struct TruePose {
  Eigen::Vector2d p;
  double yaw_rad;
};

// An L: east along y = 20 from x = 10, then north along x = 31, one frame per 3 m.
std::vector<TruePose> route() {
  std::vector<TruePose> poses;
  for (int k = 0; k < 8; ++k) poses.push_back({{10.0 + 3.0 * k, 20.0}, 0.0});
  for (int k = 0; k < 7; ++k) poses.push_back({{31.0, 23.0 + 3.0 * k}, kPi / 2});
  return poses;
}

// The SLAM frame: rotated by 30 deg and offset from the map; SLAM starts where it likes.
Eigen::Isometry2d T_slam_map() {
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  T.rotate(30.0 * kPi / 180.0);
  T.pretranslate(Eigen::Vector2d(5.0, -3.0));
  return T;
}

std::vector<StampedPose> slam_of(const std::vector<TruePose>& poses) {
  std::vector<StampedPose> slam;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    StampedPose s;
    s.t_s = static_cast<double>(k);
    s.T.linear() =
        Eigen::AngleAxisd(poses[k].yaw_rad + 30.0 * kPi / 180.0, Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
    s.T.translation().head<2>() = T_slam_map() * poses[k].p;
    slam.push_back(s);
  }
  return slam;
}

// Every pixel of the grid is traversable; frame k's S is a Gaussian bump (sigma 1 m) at peaks[k].
Observations observations(const std::vector<Eigen::Vector2d>& peaks,
                          const std::vector<TruePose>& poses) {
  Observations obs;
  obs.method = Method::kRange;
  obs.grid = MapGrid{kRes_m, 0.0, kSize_px * kRes_m, kSize_px, kSize_px};
  obs.map.grid = obs.grid;
  obs.map.ground = cv::Mat(kSize_px, kSize_px, CV_8U, cv::Scalar(255));
  obs.map.index_of_pixel = cv::Mat(kSize_px, kSize_px, CV_32S);
  for (int r = 0; r < kSize_px; ++r)
    for (int c = 0; c < kSize_px; ++c) {
      obs.map.index_of_pixel.at<int>(r, c) = static_cast<int>(obs.map.descriptors.pixels.size());
      obs.map.descriptors.pixels.emplace_back(c, r);
    }
  for (std::size_t k = 0; k < peaks.size(); ++k) {
    FrameObservation f;
    f.index = static_cast<int>(k);
    f.t_s = static_cast<double>(k);
    for (const cv::Point& px : obs.map.descriptors.pixels) {
      const Eigen::Vector2d m = obs.grid.pixel_to_map({px.x + 0.5, px.y + 0.5});
      f.scores.push_back(static_cast<float>(std::exp(-0.5 * (m - peaks[k]).squaredNorm())));
    }
    for (std::size_t i = 1; i < f.scores.size(); ++i)
      if (f.scores[i] > f.scores[f.best]) f.best = i;
    const cv::Point best = obs.map.descriptors.pixels[f.best];
    f.prediction_map = obs.grid.pixel_to_map({best.x + 0.5, best.y + 0.5});
    f.best_score = f.scores[f.best];
    f.heading_rad = poses[k].yaw_rad;
    obs.frames.push_back(std::move(f));
  }
  return obs;
}

LocalizerConfig config() {
  LocalizerConfig c;
  c.method = Method::kRange;
  c.tracker = TrackerKind::kPaper;
  c.particle_filter.lambda_px = 6.0;  // 3 m, the distance between frames
  return c;
}

double yaw_error_deg(const Eigen::Isometry3d& T, double truth_rad) {
  return std::abs(std::remainder(yaw_of(T) - truth_rad, 2 * kPi)) * 180.0 / kPi;
}
double error_m(const Eigen::Vector2d& estimate, const TruePose& truth) {
  return (estimate - truth.p).norm();
}

}  // namespace

TEST_CASE("track: the prior and the particle filter follow a known trajectory, FULL recovers it",
          "[pipeline]") {
  const std::vector<TruePose> poses = route();
  std::vector<Eigen::Vector2d> peaks;
  for (const TruePose& p : poses) peaks.push_back(p.p);
  const Observations obs = observations(peaks, poses);
  const LocalizationResult r = track(obs, slam_of(poses), config(), 1);
  REQUIRE(r.frames.size() == poses.size());
  REQUIRE(r.online.size() == poses.size());

  for (std::size_t k = 0; k < poses.size(); ++k) {
    INFO("frame " << k);
    const FrameResult& f = r.frames[k];
    // RANSAC needs 3 predictions; x^_0 and x^_2 are 6 m apart (>= the 5 m sample separation).
    CHECK(f.has_prior == (k >= 3));
    CHECK_FALSE(f.relocalized);
    if (f.has_prior) {
      // The predictions are pixel centres (within 0.36 m of the truth); the fit averages them.
      CHECK(error_m(f.prior_map, poses[k]) < 0.4);
      CHECK(f.prior_inliers == static_cast<int>(k));
      CHECK(yaw_error_deg(r.online[k].T, poses[k].yaw_rad) < 1.0);
    } else {
      CHECK(yaw_of(r.online[k].T) ==
            Approx(poses[k].yaw_rad).margin(1e-12));  // the best shift's heading
    }
    CHECK(error_m(f.estimate_map, poses[k]) < (f.has_prior ? 0.5 : 1.5));
    CHECK((r.online[k].T.translation().head<2>() - f.estimate_map).norm() ==
          Approx(0.0).margin(1e-12));
    CHECK(r.online[k].t_s == obs.frames[k].t_s);
  }
  REQUIRE(r.full.size() == poses.size());
  CHECK(r.full_inliers == static_cast<int>(poses.size()));
  for (std::size_t k = 0; k < poses.size(); ++k) {
    INFO("frame " << k);
    CHECK(error_m(r.full[k].T.translation().head<2>(), poses[k]) < 0.4);
    CHECK(yaw_error_deg(r.full[k].T, poses[k].yaw_rad) < 1.0);
  }

  // Seeded: the same seed gives the same result, another seed other (equally good) particles.
  const LocalizationResult again = track(obs, slam_of(poses), config(), 1);
  const LocalizationResult other = track(obs, slam_of(poses), config(), 2);
  bool any_difference = false;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    CHECK(again.frames[k].estimate_map == r.frames[k].estimate_map);
    any_difference = any_difference || other.frames[k].estimate_map != r.frames[k].estimate_map;
  }
  CHECK(any_difference);
}

TEST_CASE("track: particles that followed an early wrong fit are redrawn from the right prior",
          "[pipeline]") {
  // The first four frames' S peaks 25 m north of the truth, on a parallel street, consistently:
  // the first prior is wrong and the particles follow it. From frame 9 on the right
  // predictions outnumber the wrong ones, RANSAC's prior moves to the truth, the particles lie
  // far outside its covariance and are redrawn from it.
  const std::vector<TruePose> poses = route();
  std::vector<Eigen::Vector2d> peaks;
  for (std::size_t k = 0; k < poses.size(); ++k)
    peaks.push_back(poses[k].p + Eigen::Vector2d(0.0, k < 4 ? 25.0 : 0.0));
  const LocalizationResult r = track(observations(peaks, poses), slam_of(poses), config(), 1);
  std::size_t relocalized_at = 0;
  int relocalizations = 0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    if (r.frames[k].relocalized) {
      relocalized_at = k;
      ++relocalizations;
    }
  }
  REQUIRE(relocalizations == 1);
  CHECK((relocalized_at == 8 || relocalized_at == 9));
  for (std::size_t k = 0; k < poses.size(); ++k) {
    INFO("frame " << k);
    const FrameResult& f = r.frames[k];
    if (k >= 3 && k < relocalized_at)
      CHECK(error_m(f.prior_map, poses[k]) == Approx(25.0).margin(1.0));
    if (k < relocalized_at) CHECK(error_m(f.estimate_map, poses[k]) > 20.0);
    if (k >= relocalized_at) {
      CHECK(error_m(f.prior_map, poses[k]) < 0.4);
      CHECK(error_m(f.estimate_map, poses[k]) < 0.5);
    }
  }
  // The finished mission's one fit rejects the four wrong predictions.
  CHECK(r.full_inliers == static_cast<int>(poses.size()) - 4);
}

TEST_CASE("track: one SLAM pose per frame", "[pipeline]") {
  const std::vector<TruePose> poses = route();
  std::vector<Eigen::Vector2d> peaks;
  for (const TruePose& p : poses) peaks.push_back(p.p);
  std::vector<StampedPose> slam = slam_of(poses);
  slam.pop_back();
  CHECK_THROWS_AS(track(observations(peaks, poses), slam, config(), 1), std::invalid_argument);
}
