// The grid tracker (grid_tracker.hpp). One file of ~570 lines on purpose: it is one class, the
// belief over pixels x headings and the operations that move, window and renormalise it, and
// each of those keeps the same invariant (the window's cells hold the mass, the rest the lattice);
// split across files they would read as if they were independent.
#include "localizer/grid_tracker.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iterator>
#include <opencv2/imgproc.hpp>

#include "localizer/alignment.hpp"
#include "localizer/pipeline.hpp"

namespace localizer {

bool GridTrackerConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  auto non_negative = [](double v) { return v >= 0.0 && std::isfinite(v); };
  if (cell_px < 1 || cell_px > 64) return fail("grid.cell_px must be in [1, 64]");
  if (num_headings < 4 || num_headings > 720) return fail("grid.num_headings must be in [4, 720]");
  if (!positive(score_beta_range) || !positive(score_beta_semantic) || !positive(score_cap) ||
      !positive(heading_sigma_deg) || !positive(cluster_radius_m) || !positive(jump_m) ||
      !positive(max_speed_mps) || !positive(max_yaw_rate_dps) || !positive(max_tracking_sigma_m))
    return fail(
        "grid: score_beta_range, score_beta_semantic, score_cap, heading_sigma_deg, "
        "cluster_radius_m, jump_m, max_speed_mps, max_yaw_rate_dps and "
        "max_tracking_sigma_m must be > 0");
  if (!non_negative(motion_sigma_m) || !non_negative(motion_sigma_per_m) ||
      !non_negative(heading_drift_deg_per_sqrt_m))
    return fail("grid: motion noise must be >= 0");
  if (!(heading_floor >= 0.0 && heading_floor <= 1.0))
    return fail("grid.heading_floor must be in [0, 1]");
  if (!(uniform_mix >= 0.0 && uniform_mix < 1.0) || !(widen_mix >= 0.0 && widen_mix <= 1.0))
    return fail("grid.uniform_mix must be in [0, 1), grid.widen_mix in [0, 1]");
  if (!(tracking_mass > 0.0 && tracking_mass <= 1.0) ||
      !(reacquire_mass > 0.0 && reacquire_mass <= 1.0))
    return fail("grid.tracking_mass and grid.reacquire_mass must be in (0, 1]");
  if (!(lost_score_gap > 0.0 && lost_score_gap <= 1.0))
    return fail("grid.lost_score_gap must be in (0, 1]");
  if (confirm_frames < 1 || confirm_frames > 1000)
    return fail("grid.confirm_frames must be in [1, 1000]");
  if (!(window_m > cluster_radius_m) || !std::isfinite(window_m) ||
      !(window_mass > 0.0 && window_mass <= 1.0))
    return fail("grid.window_m must exceed grid.cluster_radius_m, grid.window_mass be in (0, 1]");
  return true;
}

namespace {

double wrap(double a) { return std::remainder(a, 2.0 * M_PI); }

class GridTracker final : public Tracker {
 public:
  GridTracker(const MapModel& map, const LocalizerConfig& config)
      : map_(map),
        c_(config.grid),
        num_lines_(config.descriptor.num_lines),
        beta_(config.method == Method::kRangeSemantic ? config.grid.score_beta_semantic
                                                      : config.grid.score_beta_range) {
    const int cell = c_.cell_px;
    cols_ = (map.ground.cols + cell - 1) / cell;
    rows_ = (map.ground.rows + cell - 1) / cell;
    cell_m_ = cell * map.grid.resolution_m;
    mask_ = cv::Mat(rows_, cols_, CV_32F, cv::Scalar(0));
    cell_of_pixel_.resize(map.descriptors.size());
    for (std::size_t i = 0; i < map.descriptors.size(); ++i) {
      const cv::Point& p = map.descriptors.pixels[i];
      const int q = (p.y / cell) * cols_ + p.x / cell;
      cell_of_pixel_[i] = q;
      mask_.at<float>(q / cols_, q % cols_) = 1.0f;
    }
    cells_ = cv::countNonZero(mask_);
    // The pixels scored outside the window: every other pixel in x and y, and the first pixel
    // of any cell without one of those, so that each cell keeps a score.
    row_begin_.assign(static_cast<std::size_t>(map.ground.rows) + 1, 0);
    std::vector<char> covered(static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_), 0);
    for (std::size_t i = 0; i < map.descriptors.size(); ++i) {
      const cv::Point& p = map.descriptors.pixels[i];
      row_begin_[static_cast<std::size_t>(p.y) + 1] = static_cast<std::uint32_t>(i + 1);
      if (p.x % 2 == 0 && p.y % 2 == 0) covered[static_cast<std::size_t>(cell_of_pixel_[i])] = 1;
    }
    for (std::size_t r = 1; r < row_begin_.size(); ++r)
      row_begin_[r] = std::max(row_begin_[r], row_begin_[r - 1]);
    for (std::size_t i = 0; i < map.descriptors.size(); ++i) {
      const cv::Point& p = map.descriptors.pixels[i];
      char& c = covered[static_cast<std::size_t>(cell_of_pixel_[i])];
      if ((p.x % 2 == 0 && p.y % 2 == 0) || !c)
        coarse_.push_back(static_cast<std::uint32_t>(i)), c = 1;
    }
    // h(θ_j − o°) for the observed rotation o rounded to whole degrees.
    const double kappa = 1.0 / std::pow(c_.heading_sigma_deg * M_PI / 180.0, 2);
    agreement_.resize(static_cast<std::size_t>(c_.num_headings) * 360);
    for (int j = 0; j < c_.num_headings; ++j)
      for (int o = 0; o < 360; ++o) {
        const double d = heading_of(j) - o * M_PI / 180.0;
        agreement_[static_cast<std::size_t>(j) * 360 + o] = static_cast<float>(
            c_.heading_floor + (1.0 - c_.heading_floor) * std::exp(kappa * (std::cos(d) - 1.0)));
      }
    belief_.assign(plane() * static_cast<std::size_t>(c_.num_headings), 0.0f);
    roi_ = cv::Rect(0, 0, cols_, rows_);
    finish(1.0);
  }

  // While the window is kept: its pixels, and the coarse lattice elsewhere (whose best score
  // stands in for the best anywhere, and which a fault that drops the window falls back on).
  const std::vector<std::uint32_t>* wanted_pixels() override {
    if (!windowed_) return nullptr;
    if (wanted_step_ == steps_) return &wanted_;
    const auto& pixels = map_.descriptors.pixels;
    const int cell = c_.cell_px;
    const int x0 = roi_.x * cell, x1 = (roi_.x + roi_.width) * cell;
    const int y0 = roi_.y * cell, y1 = std::min(map_.ground.rows, (roi_.y + roi_.height) * cell);
    std::vector<std::uint32_t> window;
    for (int r = y0; r < y1; ++r) {
      const auto begin = pixels.begin() + row_begin_[static_cast<std::size_t>(r)];
      const auto end = pixels.begin() + row_begin_[static_cast<std::size_t>(r) + 1];
      auto by_x = [](const cv::Point& p, int x) { return p.x < x; };
      const auto lo = std::lower_bound(begin, end, x0, by_x),
                 hi = std::lower_bound(lo, end, x1, by_x);
      for (auto it = lo; it != hi; ++it)
        window.push_back(static_cast<std::uint32_t>(it - pixels.begin()));
    }
    wanted_.clear();
    std::set_union(window.begin(), window.end(), coarse_.begin(), coarse_.end(),
                   std::back_inserter(wanted_));
    wanted_step_ = steps_;
    return &wanted_;
  }

  FrameResult step(const FrameObservation& f, const StampedPose& slam) override {
    const std::vector<std::uint32_t>* read = wanted_pixels();  // decided before anything moves
    ++steps_;
    const Eigen::Vector2d slam_xy = slam.T.translation().head<2>();
    const double slam_yaw = yaw_of(slam.T);
    bool fault = false;
    double travelled = 0.0;
    if (previous_) {
      const Eigen::Vector2d delta = slam_xy - previous_->T.translation().head<2>();
      const double dt = std::max(f.t_s - previous_->t_s, 1e-3);
      const double dyaw = wrap(slam_yaw - yaw_of(previous_->T));
      travelled = delta.norm();
      // A SLAM reset or a wrong loop closure: a step no robot makes. The step is not trusted,
      // and the map–SLAM rotation is unknown again.
      fault = travelled > c_.max_speed_mps * dt + 0.5 ||
              std::abs(dyaw) > c_.max_yaw_rate_dps * M_PI / 180.0 * dt + 0.1;
      if (fault) {
        forget_rotation();
        move(Eigen::Vector2d::Zero(), c_.max_speed_mps * dt);
        mix_uniform(c_.widen_mix);
      } else {
        move(delta, c_.motion_sigma_m + c_.motion_sigma_per_m * travelled);
        drift_rotation(c_.heading_drift_deg_per_sqrt_m * std::sqrt(travelled) * M_PI / 180.0);
      }
    }
    previous_ = slam;

    double score_gap = 0.0, top = 0.0;  // filled below
    std::vector<float> cell_score;
    if (f.has_scan && !f.scores.empty()) {
      cell_score = update(f, slam_yaw, read, top);
    }
    finish(c_.uniform_mix);

    FrameResult fr;
    Estimate& e = fr.estimate;
    Eigen::Vector2d mean_px;
    cv::Point mode_cell;
    estimate(slam_yaw, e, mean_px, mode_cell);
    if (!cell_score.empty()) score_gap = gap_at(cell_score, mean_px, top);

    // Status.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(e.covariance_m2);
    const double sigma_major = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
    const bool confident =
        e.mode_mass >= c_.tracking_mass && sigma_major <= c_.max_tracking_sigma_m;
    if (!cell_score.empty()) disagreeing_ = score_gap > c_.lost_score_gap ? disagreeing_ + 1 : 0;
    bool jumped = false;
    if (last_fix_) {
      const Eigen::Vector2d predicted =
          *last_fix_ + rotation(last_rotation_) * (slam_xy - last_fix_slam_);
      jumped = (e.position_map - predicted).norm() > c_.jump_m;
    }
    // The frame's scores disagree with the estimate: look everywhere again, once per episode.
    if (had_fix_ && disagreeing_ > 0 && !widened_) {
      mix_uniform(c_.widen_mix);
      widened_ = true;
    }
    const bool good = !fault && confident && !jumped && disagreeing_ == 0;
    good_frames_ = good ? good_frames_ + 1 : 0;
    // Tracking at once on the first fix (nothing to unlearn); after losing it, only once
    // confirm_frames good frames in a row agree.
    if (good && (!had_fix_ || !lost_ ||
                 (good_frames_ >= c_.confirm_frames && e.mode_mass >= c_.reacquire_mass))) {
      e.status = TrackStatus::kTracking;
      had_fix_ = true;
      lost_ = false;
      widened_ = false;
      last_fix_ = e.position_map;
      last_fix_slam_ = slam_xy;
      last_rotation_ = wrap(e.yaw_rad - slam_yaw);
    } else {
      e.status = had_fix_ ? TrackStatus::kLost : TrackStatus::kLocalizing;
      lost_ = had_fix_;
      if (fault || jumped) last_fix_.reset();
    }
    // A sure fix: from the next frame on, only the window around it is kept.
    if (e.status == TrackStatus::kTracking && e.mode_mass >= c_.window_mass)
      window_at(mode_cell);
    else
      unwindow();
    fr.estimate_map = e.position_map;
    fr.spread_m = std::sqrt(e.covariance_m2.trace());
    if (e.status == TrackStatus::kTracking && f.has_scan) {
      fit_slam_.push_back(slam_xy);
      fit_map_.push_back(e.position_map);
    }
    return fr;
  }

  // FULL: one similarity fit of the SLAM positions to the estimates of the tracking frames.
  std::vector<StampedPose> full(const std::vector<StampedPose>& slam, int* inliers) const override {
    RansacConfig rc;
    rc.inlier_threshold_m = 2.0;
    const RansacResult fit = ransac_align(fit_slam_, fit_map_, rc, 0xF0110ull);
    if (inliers) *inliers = fit.converged ? static_cast<int>(fit.inliers.size()) : 0;
    std::vector<StampedPose> out;
    if (!fit.converged) return out;
    for (const StampedPose& p : slam)
      out.push_back({p.t_s, pose_at(fit.T_dst_src(p.T.translation().head<2>()),
                                    fit.T_dst_src.yaw_rad() + yaw_of(p.T))});
    return out;
  }

 private:
  double heading_of(int j) const { return 2.0 * M_PI * j / c_.num_headings; }
  static Eigen::Matrix2d rotation(double a) {
    Eigen::Matrix2d R;
    R << std::cos(a), -std::sin(a), std::sin(a), std::cos(a);
    return R;
  }

  float* layer(int j) { return belief_.data() + static_cast<std::size_t>(j) * plane(); }
  const float* layer(int j) const { return belief_.data() + static_cast<std::size_t>(j) * plane(); }
  std::size_t plane() const {
    return static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_);
  }
  cv::Mat layer_mat(int j) { return cv::Mat(rows_, cols_, CV_32F, layer(j)); }

  // Each rotation layer moves by R(θ)·delta (map metres; cells: x east = +column, y north = −row).
  void move(const Eigen::Vector2d& delta, double sigma_m) {
    const double sigma_cells = sigma_m / cell_m_;
    const float* mask = mask_.ptr<float>();
    for (int j = 0; j < c_.num_headings; ++j) {
      cv::Mat l = layer_mat(j)(roi_);
      const Eigen::Vector2d d = rotation(heading_of(j)) * delta / cell_m_;
      if (d.squaredNorm() > 1e-12) {
        const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, d.x(), 0, 1, -d.y());
        cv::warpAffine(l, scratch_, shift, l.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                       cv::Scalar(0));
        if (sigma_cells > 0.05)
          cv::GaussianBlur(scratch_, l, cv::Size(0, 0), sigma_cells, sigma_cells,
                           cv::BORDER_CONSTANT);
        else
          scratch_.copyTo(l);
      } else if (sigma_cells > 0.05) {
        cv::GaussianBlur(l, scratch_, cv::Size(0, 0), sigma_cells, sigma_cells,
                         cv::BORDER_CONSTANT);
        scratch_.copyTo(l);
      }
      float* p = layer(j);
      for_roi([&](std::size_t q) { p[q] *= mask[q]; });
    }
  }

  template <class F>
  void for_roi(F&& f) const {
    for (int r = roi_.y; r < roi_.y + roi_.height; ++r)
      for (int c = roi_.x; c < roi_.x + roi_.width; ++c)
        f(static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
          static_cast<std::size_t>(c));
  }
  bool in_roi(int r, int c) const { return roi_.contains(cv::Point(c, r)); }
  // The belief of hypothesis j at cell (r, c), the floor outside the window.
  float value(int j, int r, int c) const {
    const std::size_t q =
        static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) + static_cast<std::size_t>(c);
    return in_roi(r, c) ? layer(j)[q] : static_cast<float>(floor_) * mask_.ptr<float>()[q];
  }
  int ground_cells_outside(const cv::Rect& rect) const {
    return cells_ - cv::countNonZero(mask_(rect));
  }

  // Keeps only the window around `centre` (a cell): entering it, the belief outside becomes the
  // floor that keeps the total; moving it, the cells that enter it start at the floor.
  void window_at(const cv::Point& centre) {
    const int half = static_cast<int>(std::ceil(c_.window_m / cell_m_));
    const cv::Rect rect = cv::Rect(centre.x - half, centre.y - half, 2 * half + 1, 2 * half + 1) &
                          cv::Rect(0, 0, cols_, rows_);
    const float* mask = mask_.ptr<float>();
    if (!windowed_) {
      double inside = 0.0;
      for (int j = 0; j < c_.num_headings; ++j) {
        const float* p = layer(j);
        for (int r = rect.y; r < rect.y + rect.height; ++r)
          for (int c = rect.x; c < rect.x + rect.width; ++c)
            inside += p[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
                        static_cast<std::size_t>(c)];
      }
      const int outside = ground_cells_outside(rect);
      floor_ = outside > 0
                   ? std::max(0.0, 1.0 - inside) / (static_cast<double>(outside) * c_.num_headings)
                   : 0.0;
      windowed_ = true;
    } else {
      for (int j = 0; j < c_.num_headings; ++j) {
        float* p = layer(j);
        for (int r = rect.y; r < rect.y + rect.height; ++r)
          for (int c = rect.x; c < rect.x + rect.width; ++c) {
            if (in_roi(r, c)) continue;
            const std::size_t q = static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
                                  static_cast<std::size_t>(c);
            p[q] = static_cast<float>(floor_) * mask[q];
          }
      }
    }
    roi_ = rect;
    outside_cells_ = ground_cells_outside(rect);
  }

  // Back to the whole grid: the cells outside the window take the floor.
  void unwindow() {
    if (!windowed_) return;
    const float* mask = mask_.ptr<float>();
    for (int j = 0; j < c_.num_headings; ++j) {
      float* p = layer(j);
      for (int r = 0; r < rows_; ++r)
        for (int c = 0; c < cols_; ++c) {
          if (in_roi(r, c)) continue;
          const std::size_t q = static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
                                static_cast<std::size_t>(c);
          p[q] = static_cast<float>(floor_) * mask[q];
        }
    }
    roi_ = cv::Rect(0, 0, cols_, rows_);
    windowed_ = false;
    outside_cells_ = 0;
    floor_ = 0.0;
  }

  // SLAM heading drift: each layer shares mass with its neighbours (a discrete diffusion).
  void drift_rotation(double sigma_rad) {
    const double bin = 2.0 * M_PI / c_.num_headings;
    const float mu = static_cast<float>(std::min(0.3, 0.5 * (sigma_rad / bin) * (sigma_rad / bin)));
    if (mu <= 0.0f) return;
    const int n = c_.num_headings;
    const std::size_t m = plane();
    std::vector<float> first(layer(0), layer(0) + m), previous(layer(n - 1), layer(n - 1) + m),
        current(m);
    for (int j = 0; j < n; ++j) {
      float* p = layer(j);
      for_roi([&](std::size_t q) { current[q] = p[q]; });
      const float* next = j + 1 < n ? layer(j + 1) : first.data();
      for_roi([&](std::size_t q) {
        p[q] = (1.0f - 2.0f * mu) * current[q] + mu * (previous[q] + next[q]);
      });
      previous.swap(current);
    }
  }

  void forget_rotation() {
    unwindow();
    const std::vector<float> marginal = marginal_of();
    for (int j = 0; j < c_.num_headings; ++j) {
      float* p = layer(j);
      for (std::size_t q = 0; q < plane(); ++q)
        p[q] = marginal[q] / static_cast<float>(c_.num_headings);
    }
  }

  std::vector<float> marginal_of() const {
    std::vector<float> marginal(plane(), 0.0f);
    if (windowed_) {
      const float* mask = mask_.ptr<float>();
      for (std::size_t q = 0; q < plane(); ++q)
        marginal[q] = static_cast<float>(floor_ * c_.num_headings) * mask[q];
      for_roi([&](std::size_t q) { marginal[q] = 0.0f; });
    }
    for (int j = 0; j < c_.num_headings; ++j) {
      const float* p = layer(j);
      for_roi([&](std::size_t q) { marginal[q] += p[q]; });
    }
    return marginal;
  }

  // Normalises the belief and spreads `share` of it uniformly over the ground cells. A belief
  // with nothing left (it moved off the map) starts again from uniform.
  void finish(double share) {
    double sum = floor_ * static_cast<double>(outside_cells_) * c_.num_headings;
    for (int j = 0; j < c_.num_headings; ++j) {
      const float* p = layer(j);
      for_roi([&](std::size_t q) { sum += p[q]; });
    }
    if (!(sum > 0.0) || !std::isfinite(sum)) {
      unwindow();
      share = 1.0, sum = 1.0;
    }
    const float scale = static_cast<float>((1.0 - share) / sum);
    const float add = static_cast<float>(share / (static_cast<double>(cells_) * c_.num_headings));
    const float* mask = mask_.ptr<float>();
    for (int j = 0; j < c_.num_headings; ++j) {
      float* p = layer(j);
      for_roi([&](std::size_t q) { p[q] = p[q] * scale + add * mask[q]; });
    }
    floor_ = floor_ * scale + add;
  }
  void mix_uniform(double share) {
    if (share <= 0.0) return;
    unwindow();
    finish(share);
  }

  // Measurement update (unnormalised: finish() follows) from the scores of the pixels `read`
  // (nullptr: all); returns the best score per cell (−1 off the ground) and in `top` the best
  // of all read.
  std::vector<float> update(const FrameObservation& f, double slam_yaw,
                            const std::vector<std::uint32_t>* read, double& top) {
    const std::size_t ncells = static_cast<std::size_t>(rows_) * static_cast<std::size_t>(cols_);
    std::vector<float> best(ncells, -1.0f);
    std::vector<std::uint8_t> shift(ncells, 0);
    auto take = [&](std::size_t i) {
      const std::size_t q = static_cast<std::size_t>(cell_of_pixel_[i]);
      if (f.scores[i] > best[q]) best[q] = f.scores[i], shift[q] = f.shifts[i];
    };
    top = f.best_score;
    if (read != nullptr) {
      float read_top = 0.0f;
      for (std::uint32_t i : *read) take(i), read_top = std::max(read_top, f.scores[i]);
      top = read_top;
    } else {
      for (std::size_t i = 0; i < f.scores.size(); ++i) take(i);
    }
    std::vector<float> base(ncells, 0.0f);
    std::vector<int> observed(ncells, 0);
    const double beta = beta_;
    for (std::size_t q = 0; q < ncells; ++q) {
      if (best[q] < 0.0f) continue;
      base[q] = static_cast<float>(
          std::exp(beta * std::max(static_cast<double>(best[q]) - top, -c_.score_cap)));
      const double rot =
          shift[q] * 2.0 * M_PI / num_lines_ - slam_yaw;  // the rotation this heading implies
      int o = static_cast<int>(std::lround(rot * 180.0 / M_PI)) % 360;
      observed[q] = o < 0 ? o + 360 : o;
    }
    for (int j = 0; j < c_.num_headings; ++j) {
      float* p = layer(j);
      const float* h = &agreement_[static_cast<std::size_t>(j) * 360];
      for_roi([&](std::size_t q) { p[q] *= base[q] * h[observed[q]]; });
    }
    return best;
  }

  void estimate(double slam_yaw, Estimate& e, Eigen::Vector2d& mean_px,
                cv::Point& mode_cell) const {
    const std::vector<float> marginal_cells = marginal_of();
    const cv::Mat marginal(rows_, cols_, CV_32F, const_cast<float*>(marginal_cells.data()));
    cv::Point mode;
    cv::minMaxLoc(marginal, nullptr, nullptr, nullptr, &mode);
    mode_cell = mode;
    const int radius = static_cast<int>(std::ceil(c_.cluster_radius_m / cell_m_));
    double mass = 0.0;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    Eigen::Matrix2d second = Eigen::Matrix2d::Zero();
    std::vector<double> rot(static_cast<std::size_t>(c_.num_headings), 0.0);
    for (int r = std::max(0, mode.y - radius); r <= std::min(rows_ - 1, mode.y + radius); ++r)
      for (int c = std::max(0, mode.x - radius); c <= std::min(cols_ - 1, mode.x + radius); ++c) {
        if ((r - mode.y) * (r - mode.y) + (c - mode.x) * (c - mode.x) > radius * radius) continue;
        const double w = marginal.at<float>(r, c);
        if (w <= 0.0) continue;
        const Eigen::Vector2d centre((c + 0.5) * c_.cell_px, (r + 0.5) * c_.cell_px);  // map pixels
        mass += w;
        sum += w * centre;
        second += w * centre * centre.transpose();
        for (int j = 0; j < c_.num_headings; ++j)
          rot[static_cast<std::size_t>(j)] += value(j, r, c);
      }
    const double res = map_.grid.resolution_m;
    mean_px = sum / std::max(mass, 1e-300);
    Eigen::Matrix2d cov_px = second / std::max(mass, 1e-300) - mean_px * mean_px.transpose();
    // Within a cell the position is unknown: a uniform cell adds cell²/12 per axis. Decision
    // (measured in docs/RESULTS.md): half of it, cell²/24; the spread over cells already holds
    // most of it, and with the whole term the 95 % ellipse held the truth on 99.2 % of
    // paper-site's tracking frames (over-cautious) instead of 98.1 %.
    cov_px += Eigen::Matrix2d::Identity() * (c_.cell_px * c_.cell_px / 24.0);
    const Eigen::Matrix2d J = Eigen::Vector2d(res, -res).asDiagonal();  // pixel -> map axes
    e.covariance_m2 = J * cov_px * J.transpose();
    e.position_map = map_.grid.pixel_to_map(mean_px);
    e.mode_mass = mass;
    double cs = 0.0, sn = 0.0, total = 0.0;
    for (int j = 0; j < c_.num_headings; ++j) {
      cs += rot[static_cast<std::size_t>(j)] * std::cos(heading_of(j));
      sn += rot[static_cast<std::size_t>(j)] * std::sin(heading_of(j));
      total += rot[static_cast<std::size_t>(j)];
    }
    const double resultant = total > 0.0 ? std::hypot(cs, sn) / total : 0.0;
    const double bin = 2.0 * M_PI / c_.num_headings;
    e.yaw_rad = wrap(std::atan2(sn, cs) + slam_yaw);
    e.yaw_sigma_rad = resultant > 1e-9
                          ? std::sqrt(std::max(0.0, -2.0 * std::log(resultant)) + bin * bin / 12.0)
                          : M_PI;
  }

  // 1 − (best score near the estimate) / (best score anywhere): how much better the frame's
  // descriptor matches elsewhere.
  double gap_at(const std::vector<float>& cell_score, const Eigen::Vector2d& mean_px,
                double top) const {
    if (!(top > 0.0)) return 0.0;
    const int radius = static_cast<int>(std::ceil(c_.cluster_radius_m / cell_m_));
    const int mc = static_cast<int>(mean_px.x() / c_.cell_px),
              mr = static_cast<int>(mean_px.y() / c_.cell_px);
    float near = 0.0f;
    for (int r = std::max(0, mr - radius); r <= std::min(rows_ - 1, mr + radius); ++r)
      for (int c = std::max(0, mc - radius); c <= std::min(cols_ - 1, mc + radius); ++c)
        near = std::max(near,
                        cell_score[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols_) +
                                   static_cast<std::size_t>(c)]);
    return 1.0 - near / top;
  }

  const MapModel& map_;
  GridTrackerConfig c_;
  int num_lines_;
  double beta_;
  int rows_ = 0, cols_ = 0, cells_ = 0;
  double cell_m_ = 1.0;
  cv::Mat mask_;                    // CV_32F, 1 on cells with ground
  std::vector<int> cell_of_pixel_;  // per MapModel::descriptors pixel
  std::vector<std::uint32_t>
      row_begin_;  // per map row, its first MapModel::descriptors pixel (rows + 1 entries)
  std::vector<std::uint32_t> coarse_;  // the pixels scored outside the window (wanted_pixels)
  std::vector<std::uint32_t> wanted_;
  long steps_ = 0, wanted_step_ = -1;
  std::vector<float> agreement_;  // [j * 360 + observed degrees]
  std::vector<float> belief_;  // [θ][row][column]; sums to 1 (with the floor outside the window)
  // While tracking, only a window of cells around the estimate is kept (window_m): the belief
  // outside it is the uniform floor `floor_` per ground cell and hypothesis, and the stored
  // values there are stale. Everywhere else roi_ is the whole grid.
  cv::Rect roi_;
  bool windowed_ = false;
  double floor_ = 0.0;
  int outside_cells_ = 0;
  cv::Mat scratch_;
  std::optional<StampedPose> previous_;
  int disagreeing_ = 0;
  bool had_fix_ = false, widened_ = false, lost_ = false;
  int good_frames_ = 0;
  std::optional<Eigen::Vector2d> last_fix_;
  Eigen::Vector2d last_fix_slam_{0, 0};
  double last_rotation_ = 0.0;
  std::vector<Eigen::Vector2d> fit_slam_, fit_map_;
};

}  // namespace

std::unique_ptr<Tracker> make_grid_tracker(const MapModel& map, const LocalizerConfig& config) {
  return std::make_unique<GridTracker>(map, config);
}

}  // namespace localizer
