// track() (§III-B, §III-C) on hand-built observations with a known answer: a score map S that
// peaks at a chosen place each frame, and a SLAM trajectory that is the true one seen from a
// rotated, offset frame. No dataset and no descriptors: what is checked is the online part of
// the method, the RANSAC + Procrustes prior, the particle filter that follows it, the
// re-localization when the two disagree, and the FULL fit.
//
// Then the whole localizer (Dataset, Localizer: descriptors, scoring, both trackers, FULL) on the
// small simulated dataset committed in tests/data/pipeline/ (its README says how it was made):
// the estimates lie near the truth once a fix forms, and they equal the committed golden file,
// a guard that refactors change no result.
#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "localizer/dataset.hpp"
#include "localizer/localizer.hpp"
#include "localizer/pipeline.hpp"
#include "ugvreg/constants.hpp"

using namespace localizer;

namespace {

using ugvreg::kPi;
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

namespace {

namespace fs = std::filesystem;

const fs::path kFixture = fs::path(UGVREG_TEST_DATA_DIR) / "pipeline";

// One tracker's run over the fixture: the streaming Localizer as `ugvreg localize` drives it
// (RANGE, the library's defaults, no descriptor cache, seed 1).
struct FixtureRun {
  std::vector<FrameResult> online;
  std::vector<StampedPose> full;
  int full_inliers = 0;
};

FixtureRun run_fixture(TrackerKind tracker) {
  const Dataset dataset = Dataset::open(kFixture / "dataset");
  LocalizerConfig config;
  config.method = Method::kRange;
  config.tracker = tracker;
  Localizer localizer(dataset.aerial(), dataset.calibration(), config, nullptr, 1);
  FixtureRun run;
  for (std::size_t k = 0; k < dataset.frames().size(); ++k)
    run.online.push_back(localizer.process(dataset.load_frame(k, false)));
  run.full = localizer.full(&run.full_inliers);
  return run;
}

std::vector<TruePose> fixture_truth() {
  std::vector<TruePose> poses;
  for (const StampedPose& p : read_tum(kFixture / "dataset" / "truth" / "poses.txt"))
    poses.push_back({p.T.translation().head<2>(), yaw_of(p.T)});
  return poses;
}

double yaw_error_deg(double yaw_rad, double truth_rad) {
  return std::abs(std::remainder(yaw_rad - truth_rad, 2 * kPi)) * 180.0 / kPi;
}

// golden.csv: one line per tracker, track (online or full) and frame.
struct GoldenRow {
  std::string tracker, track;
  int index = 0;
  std::string status;  // online only ("-" for full)
  double x_m = 0, y_m = 0, yaw_rad = 0;
};

std::vector<GoldenRow> rows_of(const std::string& tracker, const FixtureRun& run) {
  std::vector<GoldenRow> rows;
  for (std::size_t k = 0; k < run.online.size(); ++k) {
    const Estimate& e = run.online[k].estimate;
    rows.push_back({tracker, "online", static_cast<int>(k), status_name(e.status),
                    e.position_map.x(), e.position_map.y(), e.yaw_rad});
  }
  for (std::size_t k = 0; k < run.full.size(); ++k) {
    const Eigen::Isometry3d& T = run.full[k].T;
    rows.push_back({tracker, "full", static_cast<int>(k), "-", T.translation().x(),
                    T.translation().y(), yaw_of(T)});
  }
  return rows;
}

std::string line_of(const GoldenRow& r) {
  char buffer[256];
  std::snprintf(buffer, sizeof buffer, "%s,%s,%d,%s,%.17g,%.17g,%.17g", r.tracker.c_str(),
                r.track.c_str(), r.index, r.status.c_str(), r.x_m, r.y_m, r.yaw_rad);
  return buffer;
}

std::vector<GoldenRow> read_golden(const fs::path& file) {
  std::ifstream in(file);
  REQUIRE(in);
  std::vector<GoldenRow> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream s(line);
    GoldenRow r;
    std::string index, x, y, yaw;
    std::getline(s, r.tracker, ',');
    std::getline(s, r.track, ',');
    std::getline(s, index, ',');
    std::getline(s, r.status, ',');
    std::getline(s, x, ',');
    std::getline(s, y, ',');
    std::getline(s, yaw, ',');
    r.index = std::stoi(index);
    r.x_m = std::stod(x);
    r.y_m = std::stod(y);
    r.yaw_rad = std::stod(yaw);
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST_CASE("the committed fixture: the grid tracker's estimates lie within 1.5 m of the truth",
          "[pipeline][fixture]") {
  const std::vector<TruePose> truth = fixture_truth();
  const FixtureRun run = run_fixture(TrackerKind::kGrid);
  REQUIRE(run.online.size() == truth.size());
  int tracking = 0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    INFO("frame " << k);
    const Estimate& e = run.online[k].estimate;
    if (e.status != TrackStatus::kTracking) continue;
    ++tracking;
    CHECK(error_m(e.position_map, truth[k]) < 1.5);
    CHECK(yaw_error_deg(e.yaw_rad, truth[k].yaw_rad) < 3.0);
  }
  CHECK(tracking >= 6);  // a fix within the first four frames, kept to the end
  CHECK(run.online.back().estimate.status == TrackStatus::kTracking);
  REQUIRE(run.full.size() == truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) {
    INFO("frame " << k);
    CHECK(error_m(run.full[k].T.translation().head<2>(), truth[k]) < 1.5);
  }
}

TEST_CASE(
    "the committed fixture: the paper tracker is within 1.5 m of the truth once its prior forms",
    "[pipeline][fixture]") {
  const std::vector<TruePose> truth = fixture_truth();
  const FixtureRun run = run_fixture(TrackerKind::kPaper);
  REQUIRE(run.online.size() == truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) {
    INFO("frame " << k);
    const FrameResult& f = run.online[k];
    CHECK(f.has_prior == (k >= 3));  // min_frames_for_prior 3, 3 m between frames
    if (!f.has_prior) continue;
    CHECK(error_m(f.prior_map, truth[k]) < 1.5);
    CHECK(error_m(f.estimate.position_map, truth[k]) < 1.5);
    // A straight drive pins the heading less well than the position.
    CHECK(yaw_error_deg(f.estimate.yaw_rad, truth[k].yaw_rad) < 15.0);
  }
  REQUIRE(run.full.size() == truth.size());
  for (std::size_t k = 0; k < truth.size(); ++k) {
    INFO("frame " << k);
    CHECK(error_m(run.full[k].T.translation().head<2>(), truth[k]) < 1.5);
  }
}

// The golden file holds both trackers' online estimates and FULL fits as this code computed
// them when it was committed. Any change to a result fails here, however small. Refresh it
// (tests/data/pipeline/README.md) only for a change that is meant to change results, and say
// so in the commit: UGVREG_REFRESH_GOLDEN=1 build/tests/test_pipeline "[golden]" rewrites it
// and fails, so that a refresh never passes unnoticed.
TEST_CASE("the committed fixture: both trackers give the committed golden estimates",
          "[pipeline][fixture][golden]") {
  std::vector<GoldenRow> rows = rows_of("grid", run_fixture(TrackerKind::kGrid));
  for (const GoldenRow& r : rows_of("paper", run_fixture(TrackerKind::kPaper))) rows.push_back(r);
  const fs::path golden = kFixture / "golden.csv";
  if (std::getenv("UGVREG_REFRESH_GOLDEN") != nullptr) {
    std::ofstream out(golden);
    out << "tracker,track,index,status,x_m,y_m,yaw_rad\n";
    for (const GoldenRow& r : rows) out << line_of(r) << '\n';
    FAIL("UGVREG_REFRESH_GOLDEN: rewrote " << golden << "; review `git diff` and commit it");
  }
  const std::vector<GoldenRow> expected = read_golden(golden);
  REQUIRE(rows.size() == expected.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    INFO("computed " << line_of(rows[i]) << "\ngolden   " << line_of(expected[i]));
    CHECK(rows[i].tracker == expected[i].tracker);
    CHECK(rows[i].track == expected[i].track);
    CHECK(rows[i].index == expected[i].index);
    CHECK(rows[i].status == expected[i].status);
    CHECK(rows[i].x_m == Approx(expected[i].x_m).margin(1e-9).epsilon(0));
    CHECK(rows[i].y_m == Approx(expected[i].y_m).margin(1e-9).epsilon(0));
    CHECK(rows[i].yaw_rad == Approx(expected[i].yaw_rad).margin(1e-9).epsilon(0));
  }
}
