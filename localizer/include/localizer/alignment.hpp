#pragma once
// The odometry prior (paper §III-B): a 2D rigid (or similarity) transform from the UGV's SLAM
// positions x_0..x_{t-1} to its independent predictions x^_0..x^_{t-1}, fitted with RANSAC over
// minimal samples of two correspondences and a closed-form Procrustes (Umeyama) fit. Scattered
// wrong predictions in ambiguous places fall out as outliers.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace localizer {

// p_dst = scale * R * p_src + t.
struct Similarity2 {
  Eigen::Matrix2d R = Eigen::Matrix2d::Identity();
  Eigen::Vector2d t = Eigen::Vector2d::Zero();
  double scale = 1.0;
  Eigen::Vector2d operator()(const Eigen::Vector2d& p_src) const { return scale * (R * p_src) + t; }
  double yaw_rad() const;
};

// Least-squares fit dst ~ T(src) (Umeyama 1991, in 2D closed form); proper rotations only.
// nullopt if degenerate: fewer than 2 points, sizes differ, non-finite input, coincident
// source points, or (with scale) coincident destination points.
std::optional<Similarity2> umeyama_2d(const std::vector<Eigen::Vector2d>& src,
                                      const std::vector<Eigen::Vector2d>& dst, bool with_scale);

struct RansacConfig {
  int iterations = 400;             // minimal samples drawn
  double inlier_threshold_m = 6.0;  // |T(src) - dst| below this is an inlier (dst units)
  int min_inliers = 3;              // fewer -> converged = false
  bool with_scale = false;  // similarity for monocular SLAM (docs/METHOD.md decision: rigid)
  double min_sample_separation_m =
      5.0;                        // both points of a sample at least this far apart (src units)
  double residual_floor_m = 1.0;  // added as variance to the residual covariance (dst units)
  bool IsValid(std::string* why) const;
};

struct RansacResult {
  bool converged = false;
  Similarity2 T_dst_src;
  std::vector<int> inliers;  // indices, ascending
  Eigen::Matrix2d residual_covariance =
      Eigen::Matrix2d::Identity();  // of inlier residuals + floor^2 I
};

// Deterministic for a seed. Throws std::runtime_error if src and dst differ in size. Called per
// frame, it does not run config.IsValid() (LocalizerConfig::IsValid does, once); it only refuses
// a config it cannot run (negative iterations, a threshold or floor that is not positive).
RansacResult ransac_align(const std::vector<Eigen::Vector2d>& src,
                          const std::vector<Eigen::Vector2d>& dst, const RansacConfig& config,
                          std::uint64_t seed);

}  // namespace localizer
