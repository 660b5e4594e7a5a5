// RANSAC + Procrustes alignment of the SLAM trajectory to the independent predictions (§III-B).
#include "localizer/alignment.hpp"

#include <cmath>
#include <stdexcept>

#include "localizer/rng.hpp"

namespace localizer {

double Similarity2::yaw_rad() const { return std::atan2(R(1, 0), R(0, 0)); }

namespace {

bool all_finite(const std::vector<Eigen::Vector2d>& points) {
  for (const auto& p : points)
    if (!p.allFinite()) return false;
  return true;
}

Eigen::Vector2d mean_of(const std::vector<Eigen::Vector2d>& points, const std::vector<int>& idx) {
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int i : idx) m += points[static_cast<std::size_t>(i)];
  return m / static_cast<double>(idx.size());
}

// Umeyama on the subset `idx`. In 2D the optimal rotation angle is atan2(sum s' x d', sum s' . d')
// of the centred points, and the optimal scale |(a, b)| / var(src).
std::optional<Similarity2> fit_subset(const std::vector<Eigen::Vector2d>& src,
                                      const std::vector<Eigen::Vector2d>& dst,
                                      const std::vector<int>& idx, bool with_scale) {
  if (idx.size() < 2) return std::nullopt;
  const Eigen::Vector2d mu_s = mean_of(src, idx), mu_d = mean_of(dst, idx);
  double a = 0.0, b = 0.0, var_s = 0.0, var_d = 0.0;
  for (int i : idx) {
    const Eigen::Vector2d s = src[static_cast<std::size_t>(i)] - mu_s,
                          d = dst[static_cast<std::size_t>(i)] - mu_d;
    a += s.dot(d);
    b += s.x() * d.y() - s.y() * d.x();
    var_s += s.squaredNorm();
    var_d += d.squaredNorm();
  }
  const double norm = std::hypot(a, b);
  const double eps = 1e-12;
  if (!(var_s > eps * (mu_s.squaredNorm() + 1.0))) return std::nullopt;  // coincident sources
  if (!(norm > eps * std::sqrt(var_s * var_d) + 1e-300))
    return std::nullopt;  // rotation undetermined
  Similarity2 T;
  T.R << a / norm, -b / norm, b / norm, a / norm;
  T.scale = with_scale ? norm / var_s : 1.0;
  T.t = mu_d - T.scale * (T.R * mu_s);
  return T;
}

std::vector<int> inliers_of(const Similarity2& T, const std::vector<Eigen::Vector2d>& src,
                            const std::vector<Eigen::Vector2d>& dst, double threshold,
                            double* sq_sum) {
  std::vector<int> in;
  *sq_sum = 0.0;
  for (std::size_t i = 0; i < src.size(); ++i) {
    const double e2 = (T(src[i]) - dst[i]).squaredNorm();
    if (e2 < threshold * threshold) {
      in.push_back(static_cast<int>(i));
      *sq_sum += e2;
    }
  }
  return in;
}

Eigen::Matrix2d residual_covariance(const Similarity2& T, const std::vector<Eigen::Vector2d>& src,
                                    const std::vector<Eigen::Vector2d>& dst,
                                    const std::vector<int>& idx, double floor) {
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (int i : idx) {
    const Eigen::Vector2d r =
        dst[static_cast<std::size_t>(i)] - T(src[static_cast<std::size_t>(i)]);
    C += r * r.transpose();
  }
  if (!idx.empty()) C /= static_cast<double>(idx.size());
  return C + floor * floor * Eigen::Matrix2d::Identity();
}

}  // namespace

std::optional<Similarity2> umeyama_2d(const std::vector<Eigen::Vector2d>& src,
                                      const std::vector<Eigen::Vector2d>& dst, bool with_scale) {
  if (src.size() != dst.size() || !all_finite(src) || !all_finite(dst)) return std::nullopt;
  std::vector<int> all(src.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  return fit_subset(src, dst, all, with_scale);
}

bool RansacConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (!(iterations >= 1 && iterations <= 1000000))
    return fail("iterations must be in [1, 1000000]");
  if (!(inlier_threshold_m > 0.0) || !std::isfinite(inlier_threshold_m))
    return fail("inlier_threshold_m must be > 0");
  if (!(min_inliers >= 2 && min_inliers <= 100000))
    return fail("min_inliers must be in [2, 100000]");
  if (!(min_sample_separation_m >= 0.0) || !std::isfinite(min_sample_separation_m))
    return fail("min_sample_separation_m must be >= 0");
  if (!(residual_floor_m >= 0.0) || !std::isfinite(residual_floor_m))
    return fail("residual_floor_m must be >= 0");
  return true;
}

RansacResult ransac_align(const std::vector<Eigen::Vector2d>& src,
                          const std::vector<Eigen::Vector2d>& dst, const RansacConfig& config,
                          std::uint64_t seed) {
  if (src.size() != dst.size())
    throw std::runtime_error("ransac_align: src and dst differ in size");
  if (!all_finite(src) || !all_finite(dst))
    throw std::runtime_error("ransac_align: non-finite point");
  if (config.iterations < 0 || !(config.inlier_threshold_m > 0.0) ||
      !(config.residual_floor_m >= 0.0))
    throw std::runtime_error(
        "ransac_align: invalid RansacConfig (iterations >= 0, inlier_threshold_m > 0)");
  RansacResult result;
  const std::size_t n = src.size();
  if (n < 2) return result;
  const double min_sep2 = config.min_sample_separation_m * config.min_sample_separation_m;
  std::vector<int> best_inliers;
  double best_sq = 0.0;
  for (int it = 0; it < config.iterations; ++it) {
    Rng rng(
        hash_key(seed, static_cast<std::uint64_t>(it)));  // sample `it` depends on (seed, it) only
    const auto i = static_cast<int>(rng.below(n));
    const auto j = static_cast<int>(rng.below(n));
    if (i == j ||
        (src[static_cast<std::size_t>(i)] - src[static_cast<std::size_t>(j)]).squaredNorm() <
            min_sep2)
      continue;
    const auto T = fit_subset(src, dst, {i, j}, config.with_scale);
    if (!T) continue;
    double sq = 0.0;
    auto in = inliers_of(*T, src, dst, config.inlier_threshold_m, &sq);
    if (in.size() > best_inliers.size() || (in.size() == best_inliers.size() && sq < best_sq)) {
      best_inliers = std::move(in);
      best_sq = sq;
    }
  }
  // Refit on the consensus set, then re-collect inliers against the refined transform (twice).
  for (int round = 0; round < 2 && best_inliers.size() >= 2; ++round) {
    const auto T = fit_subset(src, dst, best_inliers, config.with_scale);
    if (!T) break;
    double sq = 0.0;
    auto in = inliers_of(*T, src, dst, config.inlier_threshold_m, &sq);
    if (in.size() < best_inliers.size()) break;  // keep the larger consensus
    best_inliers = std::move(in);
  }
  if (static_cast<int>(best_inliers.size()) < std::max(config.min_inliers, 2))
    return RansacResult{};
  if (const auto T = fit_subset(src, dst, best_inliers, config.with_scale))
    result.T_dst_src = *T;
  else
    return RansacResult{};
  result.converged = true;
  result.inliers = best_inliers;
  result.residual_covariance =
      residual_covariance(result.T_dst_src, src, dst, best_inliers, config.residual_floor_m);
  return result;
}

}  // namespace localizer
