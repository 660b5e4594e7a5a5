#include "localizer/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ugvreg/check.hpp"

namespace localizer {
namespace fs = std::filesystem;

const char* method_name(Method m) { return m == Method::kRange ? "range" : "range-semantic"; }

bool LocalizerConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  std::string sub;
  if (method != Method::kRange && method != Method::kRangeSemantic)
    return fail("method must be range or range-semantic");
  if (tracker != TrackerKind::kGrid && tracker != TrackerKind::kPaper)
    return fail("tracker must be grid or paper");
  if (!descriptor.IsValid(&sub)) return fail("descriptor: " + sub);
  if (!score.IsValid(&sub)) return fail("score: " + sub);
  if (!score.fits_quantum(descriptor.range_quantum_m))
    return fail(
        "range_threshold_m and passed_threshold_m must round to 1..255 units of "
        "range_quantum_m");
  if (!canopy.IsValid(&sub)) return fail("canopy: " + sub);
  if (!dem_ground.IsValid(&sub)) return fail("dem_ground: " + sub);
  if (!scan_obstacles.IsValid(&sub)) return fail("scan_obstacles: " + sub);
  if (!(label_halo_px >= 0.0 && label_halo_px <= 1000.0))
    return fail("label_halo_px must be in [0, 1000]");
  if (!ransac.IsValid(&sub)) return fail("ransac: " + sub);
  if (min_frames_for_prior < 2) return fail("min_frames_for_prior must be >= 2");
  if (min_frames_for_prior > 100000) return fail("min_frames_for_prior must be <= 100000");
  if (!particle_filter.IsValid(&sub)) return fail("particle_filter: " + sub);
  if (!grid.IsValid(&sub)) return fail(sub);
  if (!(relocalize_sigmas > 0.0) || !std::isfinite(relocalize_sigmas))
    return fail("relocalize_sigmas must be > 0");
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

MapModel build_map_model(const AerialMap& aerial, const Calibration& calibration,
                         const LocalizerConfig& config, const SemanticSource* semantics) {
  ugvreg::validate(config, "localizer config");
  UGVREG_EXPECTS(config.method != Method::kRangeSemantic || semantics != nullptr,
                 "the range-semantic method needs a semantic source");
  const auto t0 = Clock::now();
  const DescriptorConfig& dcfg = config.descriptor;
  const double resolution_m = aerial.grid.resolution_m;
  MapModel m;
  m.grid = aerial.grid;
  m.ground = dem_ground_region(aerial.dem_m, config.dem_ground);
  cv::Mat visible_from;
  if (config.method == Method::kRangeSemantic) {
    m.labels = correct_aerial_labels(semantics->aerial_labels(aerial, m.ground), m.ground,
                                     config.label_halo_px);
    visible_from = canopy_visible_from_m(aerial.dem_m, m.ground, m.labels,
                                         calibration.T_base_lidar.translation().z(), config.canopy);
  }
  const cv::Mat obstacles = 255 - m.ground;

  // The key hashes what compute_map_descriptors reads (its very arguments), not the settings
  // that made them: whatever DEM, dem_ground, semantic source, halo and canopy settings gave
  // the ground region, labels and visibility grid, equal inputs give equal descriptors.
  m.descriptor_key =
      map_descriptors_key(obstacles, m.labels, m.ground, resolution_m, dcfg, visible_from);
  char name[64];
  std::snprintf(name, sizeof name, "descriptors-%016llx.bin",
                static_cast<unsigned long long>(m.descriptor_key));
  const bool use_cache = !config.descriptor_cache_dir.empty();
  const fs::path cache = config.descriptor_cache_dir / name;

  std::vector<cv::Point> pixels;  // the traversable pixels in row-major order, as computed
  cv::findNonZero(m.ground, pixels);
  std::sort(pixels.begin(), pixels.end(), [](const cv::Point& a, const cv::Point& b) {
    return a.y != b.y ? a.y < b.y : a.x < b.x;
  });
  // Decision: a ground region under 1 % of the map is a DEM that is not terrain (noise, a
  // wrong NoData value, the wrong file), not a place to localize in.
  if (pixels.size() * 100 < m.ground.total())
    throw DatasetError(aerial.dem_file, "the DEM has too little traversable ground (" +
                                            std::to_string(pixels.size()) + " of " +
                                            std::to_string(m.ground.total()) +
                                            " pixels; at least 1 % needed)");
  std::optional<MapDescriptors> cached = use_cache ? read_map_descriptors(cache) : std::nullopt;
  // The file is trusted only for this map: the same pixels (so every index stays inside the
  // grid), lines and passed ranges.
  if (cached && (cached->pixels != pixels || cached->num_lines != dcfg.num_lines ||
                 cached->passed.empty() != visible_from.empty()))
    cached.reset();
  if (cached) cached->range_quantum_m = dcfg.range_quantum_m;  // in the key, not in the file
  m.descriptors_from_cache = cached.has_value();
  m.descriptors = cached ? std::move(*cached)
                         : compute_map_descriptors(obstacles, m.labels, m.ground, resolution_m,
                                                   dcfg, visible_from);
  // Best effort: a read-only cache folder simply caches nothing.
  if (!cached && use_cache) write_map_descriptors(cache, m.descriptors);

  m.index_of_pixel = cv::Mat(m.ground.size(), CV_32S, cv::Scalar(-1));
  for (std::size_t i = 0; i < m.descriptors.size(); ++i)
    m.index_of_pixel.at<int>(m.descriptors.pixels[i]) = static_cast<int>(i);
  if (!m.labels.empty()) {
    m.kept_on_road.resize(m.descriptors.size());
    m.kept_on_grass.resize(m.descriptors.size());
    for (std::size_t i = 0; i < m.descriptors.size(); ++i) {
      const std::uint8_t l = m.labels.at<std::uint8_t>(m.descriptors.pixels[i]);
      m.kept_on_road[i] = l != static_cast<std::uint8_t>(MatchClass::kGrass);
      m.kept_on_grass[i] = l != static_cast<std::uint8_t>(MatchClass::kRoad) &&
                           l != static_cast<std::uint8_t>(MatchClass::kGround);
    }
  }
  m.seconds = seconds_since(t0);
  return m;
}

namespace {

// §IV-B: on road, the scores of grass pixels are set to 0; on grass, those of road pixels.
void gate_by_surface(const MapModel& map, Surface surface, std::vector<float>& scores) {
  const std::vector<std::uint8_t>& kept =
      surface == Surface::kRoad ? map.kept_on_road : map.kept_on_grass;
  for (std::size_t i = 0; i < scores.size(); ++i)
    if (!kept[i] && scores[i] != kNotScored) scores[i] = 0.0f;
}

// --- One frame's UGV descriptor -----------------------------------------------------------
struct UgvObservation {
  Descriptor descriptor;
  int obstacle_points = 0;
  int valid_labels = 0;
};

UgvObservation describe_scan(const SensorFrame& frame, const Calibration& calibration,
                             const LocalizerConfig& config, double resolution_m,
                             const SemanticSource* semantics, std::optional<Surface>* surface) {
  const DescriptorConfig& dcfg = config.descriptor;
  const PointCloud& cloud = *frame.scan;
  const std::vector<int> obstacles = scan_obstacles(cloud.points, config.scan_obstacles);
  std::vector<std::uint8_t> obstacle_labels;
  if (config.method == Method::kRangeSemantic) {
    FrameLabels labels = semantics->frame_labels(frame, calibration, obstacles);
    if (labels.points.size() != obstacles.size())
      throw std::runtime_error("semantic source: wrong number of point labels");
    obstacle_labels.reserve(obstacles.size());
    for (std::uint8_t l : labels.points) obstacle_labels.push_back(correct_label(l, true));
    *surface = labels.surface;
  }
  const int half = static_cast<int>(std::ceil(dcfg.max_range_m / resolution_m)) + 2;
  ScanGrid grid = rasterize_scan(cloud.points, obstacles, obstacle_labels, resolution_m, half);
  if (config.method == Method::kRangeSemantic)
    label_crowns(grid, calibration.T_base_lidar.translation().z(), config.canopy);
  UgvObservation obs;
  obs.descriptor =
      compute_descriptor(grid.obstacles, grid.labels, grid.center_px, resolution_m, dcfg);
  obs.obstacle_points = static_cast<int>(obstacles.size());
  for (int i = 0; i < obs.descriptor.num_lines; ++i)
    obs.valid_labels += obs.descriptor.label[static_cast<std::size_t>(i)] != kInvalidLabel;
  return obs;
}

Eigen::Vector2d xy(const StampedPose& p) { return p.T.translation().head<2>(); }

Eigen::Isometry3d map_pose(const Similarity2& T_map_slam, const StampedPose& slam) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double yaw = T_map_slam.yaw_rad() + yaw_of(slam.T);
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().head<2>() = T_map_slam(xy(slam));
  return T;
}

}  // namespace

FrameObservation observe_frame(const MapModel& map, const Calibration& calibration,
                               const SensorFrame& frame, const LocalizerConfig& config,
                               const SemanticSource* semantics,
                               const std::vector<std::uint32_t>* wanted) {
  const auto t_frame = Clock::now();
  FrameObservation f;
  f.index = frame.index;
  f.t_s = frame.t_s;
  f.has_scan = frame.scan.has_value();
  if (!f.has_scan) return f;
  ScoreConfig scfg = config.score;
  scfg.use_semantics = config.method == Method::kRangeSemantic;
  std::optional<Surface> surface;
  const UgvObservation ugv =
      describe_scan(frame, calibration, config, map.grid.resolution_m, semantics, &surface);
  f.obstacle_points = ugv.obstacle_points;
  f.valid_labels = ugv.valid_labels;
  const auto t_score = Clock::now();
  const bool gate = scfg.use_semantics && config.surface_gating && surface.has_value();
  if (scfg.use_semantics && config.surface_gating) f.surface = surface;
  const std::vector<PixelScore> scores =
      wanted != nullptr ? score_map_at(map.descriptors, ugv.descriptor, scfg, *wanted)
                        : score_map(map.descriptors, ugv.descriptor, scfg);
  f.scores.resize(scores.size());
  f.shifts.resize(scores.size());
  for (std::size_t i = 0; i < scores.size(); ++i)
    f.scores[i] = scores[i].score, f.shifts[i] = scores[i].shift;
  if (gate) gate_by_surface(map, *surface, f.scores);
  f.seconds_scoring = seconds_since(t_score);
  f.best = static_cast<std::size_t>(std::max_element(f.scores.begin(), f.scores.end()) -
                                    f.scores.begin());
  const cv::Point best_px = map.descriptors.pixels[f.best];
  f.prediction_map = map.grid.pixel_to_map({best_px.x + 0.5, best_px.y + 0.5});
  f.best_score = f.scores[f.best];
  f.heading_rad = scores[f.best].shift * 2.0 * M_PI / config.descriptor.num_lines;
  f.seconds_frame = seconds_since(t_frame);
  return f;
}

Observations observe(const Dataset& dataset, const LocalizerConfig& config,
                     const SemanticSource* semantics,
                     const std::function<void(std::size_t, std::size_t)>& progress) {
  Observations obs;
  obs.method = config.method;
  obs.grid = dataset.aerial().grid;
  obs.map = build_map_model(dataset.aerial(), dataset.calibration(), config, semantics);
  obs.seconds_descriptors = obs.map.seconds;
  obs.descriptors_from_cache = obs.map.descriptors_from_cache;
  const std::size_t n = dataset.frames().size();
  for (std::size_t k = 0; k < n; ++k) {
    obs.frames.push_back(observe_frame(
        obs.map, dataset.calibration(),
        dataset.load_frame(k, config.method == Method::kRangeSemantic), config, semantics));
    if (progress) progress(k + 1, n);
  }
  return obs;
}

namespace {

// The paper's tracker (§III-B, §III-C): RANSAC + Procrustes prior over the previous
// predictions, the particle filter around it, its weighted mean as the estimate. Its
// uncertainty is the particles' weighted covariance; its status is `localizing` until the
// first prior, `lost` at a frame whose particles were redrawn from the prior, else `tracking`.
class PaperTracker final : public Tracker {
 public:
  PaperTracker(const MapModel& map, const LocalizerConfig& config, std::uint64_t seed)
      : map_(map), config_(config), seed_(seed), filter_(config.particle_filter, seed) {
    filter_.init_uniform(map.descriptors.pixels);
  }

  FrameResult step(const FrameObservation& f, const StampedPose& slam) override {
    const MapGrid& grid = map_.grid;
    const double res = grid.resolution_m;
    const Eigen::Matrix2d J =
        Eigen::Vector2d(1.0 / res, -1.0 / res).asDiagonal();  // map -> pixel axes
    auto to_px = [&grid](const Eigen::Vector2d& p_map) { return grid.map_to_pixel(p_map); };
    const std::uint64_t k = frame_++;
    FrameResult fr;
    // §III-B: the prior from RANSAC + Procrustes over the previous predictions x̂_0..x̂_{t-1}.
    std::optional<Gaussian2> prior;
    double yaw =
        f.has_scan ? f.heading_rad : last_yaw_;  // before a prior: the best shift's heading
    Eigen::Vector2d displacement_px = Eigen::Vector2d::Zero();
    const Eigen::Vector2d slam_now = xy(slam);
    if (static_cast<int>(predictions_.size()) >= config_.min_frames_for_prior) {
      const RansacResult fit =
          ransac_align(slam_xy_, predictions_, config_.ransac, seed_ ^ (0x9E37ull * (k + 1)));
      if (fit.converged) {
        fr.has_prior = true;
        fr.prior_inliers = static_cast<int>(fit.inliers.size());
        fr.prior_map = fit.T_dst_src(slam_now);
        prior = Gaussian2{to_px(fr.prior_map), J * fit.residual_covariance * J.transpose()};
        yaw = fit.T_dst_src.yaw_rad() + yaw_of(slam.T);
        // Decision: the displacement x̃_t − x̃_{t−1} is taken under the current fit, so a refit
        // between frames does not jump the particles.
        if (previous_slam_)
          displacement_px = to_px(fr.prior_map) - to_px(fit.T_dst_src(*previous_slam_));
      }
    }
    previous_slam_ = slam_now;
    if (f.has_scan) {  // a frame without a scan adds no correspondence
      slam_xy_.push_back(slam_now);
      predictions_.push_back(f.prediction_map);
    }

    // §III-C: motion, weights ∝ S(y)·N(y; x̃, σ²Σ), resampling, weighted mean.
    filter_.predict(displacement_px);
    if (prior) {
      const ParticleFilterConfig& pf = config_.particle_filter;
      const Eigen::Matrix2d cov = pf.prior_sigma_scale * pf.prior_sigma_scale * prior->covariance +
                                  Eigen::Matrix2d::Identity() * pf.lambda_px * pf.lambda_px;
      const Eigen::Vector2d d = filter_.estimate() - prior->mean;
      if (d.dot(cov.inverse() * d) > config_.relocalize_sigmas * config_.relocalize_sigmas) {
        filter_.init_gaussian(*prior);
        fr.relocalized = true;
      }
    }
    const cv::Mat& index = map_.index_of_pixel;
    if (f.has_scan) {
      filter_.update(
          [&](const Eigen::Vector2d& y) {
            const int c = static_cast<int>(std::floor(y.x())),
                      r = static_cast<int>(std::floor(y.y()));
            if (c < 0 || r < 0 || c >= index.cols || r >= index.rows) return 0.0;
            const int i = index.at<int>(r, c);
            return i < 0 ? 0.0 : static_cast<double>(f.scores[static_cast<std::size_t>(i)]);
          },
          prior);
    } else if (prior) {
      filter_.update([](const Eigen::Vector2d&) { return 0.0; }, prior);  // the prior alone
    }
    fr.estimate_map = grid.pixel_to_map(filter_.estimate());
    fr.spread_m = filter_.spread_px() * res;
    last_yaw_ = yaw;

    Estimate& e = fr.estimate;
    e.position_map = fr.estimate_map;
    e.yaw_rad = yaw;
    const Eigen::Vector2d mean = filter_.estimate();
    Eigen::Matrix2d cov_px = Eigen::Matrix2d::Zero();
    for (std::size_t i = 0; i < filter_.particles().size(); ++i) {
      const Eigen::Vector2d d = filter_.particles()[i] - mean;
      cov_px += filter_.weights()[i] * d * d.transpose();
    }
    e.covariance_m2 = J.inverse() * cov_px * J.inverse().transpose();
    e.yaw_sigma_rad = prior ? 2.0 * M_PI / config_.descriptor.num_lines : M_PI;
    e.mode_mass = 1.0;
    e.status = !fr.has_prior    ? TrackStatus::kLocalizing
               : fr.relocalized ? TrackStatus::kLost
                                : TrackStatus::kTracking;
    return fr;
  }

  // FULL: one fit on all correspondences of the mission so far, applied to the whole SLAM
  // trajectory.
  std::vector<StampedPose> full(const std::vector<StampedPose>& slam, int* inliers) const override {
    const RansacResult fit =
        ransac_align(slam_xy_, predictions_, config_.ransac, seed_ ^ 0xF0110ull);
    if (inliers) *inliers = fit.converged ? static_cast<int>(fit.inliers.size()) : 0;
    std::vector<StampedPose> out;
    if (fit.converged)
      for (const StampedPose& p : slam) out.push_back({p.t_s, map_pose(fit.T_dst_src, p)});
    return out;
  }

 private:
  const MapModel& map_;
  LocalizerConfig config_;
  std::uint64_t seed_;
  ParticleFilter filter_;
  std::uint64_t frame_ = 0;
  std::vector<Eigen::Vector2d> slam_xy_, predictions_;
  std::optional<Eigen::Vector2d> previous_slam_;
  double last_yaw_ = 0.0;
};

}  // namespace

double yaw_of(const Eigen::Isometry3d& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

Eigen::Isometry3d pose_at(const Eigen::Vector2d& p_map, double yaw_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().head<2>() = p_map;
  return T;
}

const char* status_name(TrackStatus s) {
  switch (s) {
    case TrackStatus::kLocalizing:
      return "localizing";
    case TrackStatus::kTracking:
      return "tracking";
    case TrackStatus::kLost:
      return "lost";
  }
  return "?";
}

std::unique_ptr<Tracker> make_tracker(const MapModel& map, const LocalizerConfig& config,
                                      std::uint64_t seed) {
  ugvreg::validate(config, "localizer config");
  if (config.tracker == TrackerKind::kPaper)
    return std::make_unique<PaperTracker>(map, config, seed);
  return make_grid_tracker(map, config);
}

LocalizationResult track(const Observations& obs, const std::vector<StampedPose>& slam,
                         const LocalizerConfig& config, std::uint64_t seed) {
  const auto t_start = Clock::now();
  UGVREG_EXPECTS(slam.size() == obs.frames.size(), "one SLAM pose per frame");
  LocalizationResult result;
  const std::unique_ptr<Tracker> tracker = make_tracker(obs.map, config, seed);
  for (std::size_t k = 0; k < obs.frames.size(); ++k) {
    result.frames.push_back(tracker->step(obs.frames[k], slam[k]));
    const Estimate& e = result.frames.back().estimate;
    result.online.push_back({obs.frames[k].t_s, pose_at(e.position_map, e.yaw_rad)});
  }
  result.full = tracker->full(slam, &result.full_inliers);
  result.seconds = seconds_since(t_start);
  return result;
}

}  // namespace localizer
