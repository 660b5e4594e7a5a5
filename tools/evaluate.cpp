#include "evaluate.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "localizer/pipeline.hpp"

namespace ugvreg {

ErrorStats error_stats(std::vector<double> e) {
  ErrorStats s;
  s.count = e.size();
  if (e.empty()) return s;
  std::sort(e.begin(), e.end());
  s.mean_m = std::accumulate(e.begin(), e.end(), 0.0) / static_cast<double>(e.size());
  auto quantile = [&e](double q) {
    const double pos = q * static_cast<double>(e.size() - 1);
    const std::size_t i = static_cast<std::size_t>(pos);
    const double f = pos - static_cast<double>(i);
    return i + 1 < e.size() ? e[i] * (1 - f) + e[i + 1] * f : e[i];
  };
  s.median_m = quantile(0.5);
  s.p95_m = quantile(0.95);
  s.max_m = e.back();
  return s;
}

namespace {

const localizer::StampedPose* at_time(const std::vector<localizer::StampedPose>& poses, double t) {
  const auto it =
      std::lower_bound(poses.begin(), poses.end(), t - 1e-3,
                       [](const localizer::StampedPose& p, double v) { return p.t_s < v; });
  return it != poses.end() && std::abs(it->t_s - t) <= 1e-3 ? &*it : nullptr;
}

}  // namespace

std::size_t sharpest_turn(const std::vector<localizer::StampedPose>& truth, std::size_t half) {
  std::size_t best = 0;
  double best_turn = -1.0;
  for (std::size_t k = half; k + half < truth.size(); ++k) {
    const double turn = std::abs(std::remainder(
        localizer::yaw_of(truth[k + half].T) - localizer::yaw_of(truth[k - half].T), 2.0 * M_PI));
    if (turn > best_turn) {
      best_turn = turn;
      best = k;
    }
  }
  return best;
}

TrajectoryErrors evaluate_trajectory(const std::vector<localizer::StampedPose>& estimate,
                                     const std::vector<localizer::StampedPose>& truth,
                                     const std::vector<localizer::StampedPose>& gps,
                                     const std::filesystem::path& estimate_file) {
  TrajectoryErrors r;
  for (const localizer::StampedPose& e : estimate) {
    const localizer::StampedPose* t = at_time(truth, e.t_s);
    const localizer::StampedPose* g = at_time(gps, e.t_s);
    if (!t || !g)
      throw localizer::DatasetError(estimate_file,
                                    "no truth/GPS pose at t = " + std::to_string(e.t_s));
    r.t_s.push_back(e.t_s);
    r.error_vector_m.push_back(t->T.translation().head<2>() - e.T.translation().head<2>());
    r.error_truth_m.push_back(r.error_vector_m.back().norm());
    r.error_gps_m.push_back((e.T.translation().head<2>() - g->T.translation().head<2>()).norm());
    const double dyaw = localizer::yaw_of(e.T) - localizer::yaw_of(t->T);
    r.heading_error_deg.push_back(std::abs(std::atan2(std::sin(dyaw), std::cos(dyaw))) * 180.0 /
                                  M_PI);
  }
  r.vs_truth = error_stats(r.error_truth_m);
  r.vs_gps = error_stats(r.error_gps_m);
  if (!r.heading_error_deg.empty())
    r.mean_heading_error_deg =
        std::accumulate(r.heading_error_deg.begin(), r.heading_error_deg.end(), 0.0) /
        static_cast<double>(r.heading_error_deg.size());
  // Time to first fix: the first frame after which the error vs truth stays under 5 m.
  std::size_t k = r.error_truth_m.size();
  while (k > 0 && r.error_truth_m[k - 1] < 5.0) --k;
  if (k < r.error_truth_m.size())
    r.time_to_first_fix_s = r.t_s[k] - (r.t_s.empty() ? 0.0 : r.t_s.front());
  return r;
}

}  // namespace ugvreg
