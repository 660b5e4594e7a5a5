#include "sim/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "sim/faults.hpp"
#include "sim/rng.hpp"
#include "sim/terrain.hpp"

namespace sim {
namespace {

double wrap_pi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

Eigen::Vector2d heading(double yaw) { return {std::cos(yaw), std::sin(yaw)}; }

// Removes consecutive duplicates (closer than 1 mm).
std::vector<Eigen::Vector2d> distinct(std::vector<Eigen::Vector2d> w) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector2d& p : w) {
    if (!p.allFinite()) throw std::invalid_argument("route waypoint is not finite");
    if (out.empty() || (p - out.back()).norm() > 1e-3) out.push_back(p);
  }
  return out;
}

}  // namespace

Eigen::Isometry3d to_isometry3(const Pose2& pose, double z_m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(pose.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() << pose.position_m.x(), pose.position_m.y(), z_m;
  return T;
}

Eigen::Isometry3d to_isometry3(const Pose2& pose, double z_m,
                               const Eigen::Vector2d& ground_gradient) {
  if (ground_gradient.isZero(0.0)) return to_isometry3(pose, z_m);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation_on_slope(ground_gradient, pose.yaw_rad);
  T.translation() << pose.position_m.x(), pose.position_m.y(), z_m;
  return T;
}

Route::Route(std::vector<Eigen::Vector2d> waypoints_m, double speed_mps, double corner_radius_m)
    : speed_mps_(speed_mps) {
  if (waypoints_m.size() > kMaxRouteWaypoints) {
    throw std::invalid_argument("a route has at most " + std::to_string(kMaxRouteWaypoints) +
                                " waypoints, not " + std::to_string(waypoints_m.size()));
  }
  const std::vector<Eigen::Vector2d> w = distinct(std::move(waypoints_m));
  if (w.size() < 2) throw std::invalid_argument("a route needs at least two distinct waypoints");
  if (!(speed_mps > 0.0 && speed_mps < 50.0))
    throw std::invalid_argument("route speed must be in (0, 50) m/s");
  if (!(corner_radius_m >= 0.0) || !std::isfinite(corner_radius_m))
    throw std::invalid_argument("corner radius must be finite and >= 0");
  double polyline_m = 0.0;
  for (std::size_t i = 0; i + 1 < w.size(); ++i) polyline_m += (w[i + 1] - w[i]).norm();
  if (!(polyline_m <= kMaxRouteLength_m)) {
    throw std::invalid_argument("a route is at most " +
                                std::to_string(static_cast<int>(kMaxRouteLength_m)) +
                                " m long, this one " + std::to_string(polyline_m) + " m");
  }

  // Each corner is replaced by an arc tangent to both segments; its tangent length is limited
  // to half of each adjacent segment so arcs never overlap.
  Eigen::Vector2d cursor = w.front();
  for (std::size_t i = 0; i + 1 < w.size(); ++i) {
    const Eigen::Vector2d dir = (w[i + 1] - w[i]).normalized();
    const double yaw = std::atan2(dir.y(), dir.x());
    Eigen::Vector2d segment_end = w[i + 1];
    Piece arc{};
    bool has_arc = false;
    if (i + 2 < w.size()) {
      const Eigen::Vector2d next_dir = (w[i + 2] - w[i + 1]).normalized();
      const double turn = wrap_pi(std::atan2(next_dir.y(), next_dir.x()) - yaw);
      if (std::abs(turn) > 1e-6 && std::abs(turn) < M_PI - 1e-3) {
        const double max_tangent =
            0.5 * std::min((w[i + 1] - w[i]).norm(), (w[i + 2] - w[i + 1]).norm());
        const double radius =
            std::min(corner_radius_m, max_tangent / std::tan(std::abs(turn) / 2.0));
        const double tangent = radius * std::tan(std::abs(turn) / 2.0);
        segment_end = w[i + 1] - tangent * dir;
        if (radius > 1e-6) {
          arc = Piece{segment_end, yaw, radius * std::abs(turn), (turn > 0 ? 1.0 : -1.0) / radius};
          has_arc = true;
        }
      }
    }
    const double straight = (segment_end - cursor).norm();
    if (straight > 1e-9) pieces_.push_back(Piece{cursor, yaw, straight, 0.0});
    cursor = segment_end;
    if (has_arc) {
      pieces_.push_back(arc);
      const Piece& a = pieces_.back();
      const double end_yaw = a.start_yaw_rad + a.curvature_per_m * a.length_m;
      cursor = a.start + (Eigen::Vector2d(std::sin(end_yaw) - std::sin(a.start_yaw_rad),
                                          std::cos(a.start_yaw_rad) - std::cos(end_yaw)) /
                          a.curvature_per_m);
    }
  }
  piece_start_m_.reserve(pieces_.size());
  for (const Piece& p : pieces_) {
    piece_start_m_.push_back(length_m_);
    length_m_ += p.length_m;
  }
}

Pose2 Route::at_distance(double s_m) const {
  if (pieces_.empty()) return {};
  s_m = std::clamp(s_m, 0.0, length_m_);
  const auto it = std::upper_bound(piece_start_m_.begin(), piece_start_m_.end(), s_m);
  const std::size_t k =
      static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, it - piece_start_m_.begin() - 1));
  const Piece& p = pieces_[k];
  const double ds = std::min(s_m - piece_start_m_[k], p.length_m);
  Pose2 pose;
  if (p.curvature_per_m == 0.0) {
    pose.position_m = p.start + ds * heading(p.start_yaw_rad);
    pose.yaw_rad = p.start_yaw_rad;
  } else {
    const double yaw = p.start_yaw_rad + p.curvature_per_m * ds;
    pose.position_m = p.start + Eigen::Vector2d(std::sin(yaw) - std::sin(p.start_yaw_rad),
                                                std::cos(p.start_yaw_rad) - std::cos(yaw)) /
                                    p.curvature_per_m;
    pose.yaw_rad = wrap_pi(yaw);
  }
  return pose;
}

std::vector<Eigen::Vector2d> random_street_route(const std::vector<Eigen::Vector2f>& nodes_m,
                                                 const std::vector<std::pair<int, int>>& edges,
                                                 double length_m, std::uint64_t seed) {
  if (!(length_m > 0.0 && length_m <= kMaxRouteLength_m)) {
    throw std::invalid_argument("a street route's length must be in (0, " +
                                std::to_string(static_cast<int>(kMaxRouteLength_m)) + "] m");
  }
  if (nodes_m.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    throw std::invalid_argument("street graph has too many nodes");
  }
  const int n = static_cast<int>(nodes_m.size());
  std::vector<std::vector<int>> adjacent(static_cast<std::size_t>(n));
  for (const auto& [a, b] : edges) {
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
      throw std::invalid_argument("street graph has an invalid edge");
    const Eigen::Vector2f d =
        nodes_m[static_cast<std::size_t>(a)] - nodes_m[static_cast<std::size_t>(b)];
    if (!d.allFinite() || !(d.norm() >= 0.01f)) {
      throw std::invalid_argument("street graph edge " + std::to_string(a) + "-" +
                                  std::to_string(b) + " is shorter than 1 cm or not finite");
    }
    adjacent[static_cast<std::size_t>(a)].push_back(b);
    adjacent[static_cast<std::size_t>(b)].push_back(a);
  }
  std::vector<int> starts;
  for (int i = 0; i < n; ++i) {
    if (!adjacent[static_cast<std::size_t>(i)].empty()) starts.push_back(i);
  }
  if (starts.empty()) throw std::invalid_argument("street graph has no edges");
  Rng rng(seed);
  int previous = -1;
  int current = starts[rng.below(starts.size())];
  std::vector<Eigen::Vector2d> route{nodes_m[static_cast<std::size_t>(current)].cast<double>()};
  double driven = 0.0;
  while (driven < length_m) {
    std::vector<int> options;
    for (int next : adjacent[static_cast<std::size_t>(current)]) {
      if (next != previous) options.push_back(next);
    }
    if (options.empty()) options.push_back(previous);  // dead end: turn around
    const int next = options[rng.below(options.size())];
    const Eigen::Vector2d p = nodes_m[static_cast<std::size_t>(next)].cast<double>();
    driven += (p - route.back()).norm();
    route.push_back(p);
    previous = current;
    current = next;
  }
  // Stop exactly at length_m on the last edge.
  const double excess = driven - length_m;
  if (excess > 0.0 && route.size() >= 2) {
    const Eigen::Vector2d& a = route[route.size() - 2];
    Eigen::Vector2d& b = route.back();
    const double edge = (b - a).norm();
    b = a + (b - a) * ((edge - excess) / edge);
  }
  return route;
}

bool SlamDriftConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(std::abs(scale_error) < 0.5)) return fail("slam scale_error must be in (-0.5, 0.5)");
  if (!(heading_walk_rad_per_sqrt_m >= 0.0 && heading_walk_rad_per_sqrt_m < 1.0))
    return fail("slam heading_walk_rad_per_sqrt_m must be in [0, 1)");
  if (!(position_noise_m_per_sqrt_m >= 0.0 && position_noise_m_per_sqrt_m < 10.0))
    return fail("slam position_noise_m_per_sqrt_m must be in [0, 10)");
  return true;
}

std::vector<Pose2> simulate_slam(const Route& route, const std::vector<double>& times_s,
                                 const SlamDriftConfig& config, std::uint64_t seed) {
  return simulate_slam(MissionMotion(route), times_s, {}, config, seed);  // faults.cpp
}

bool GpsConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(sigma_m >= 0.0 && sigma_m < 100.0)) return fail("gps sigma_m must be in [0, 100)");
  if (!(correlation_time_s > 0.0)) return fail("gps correlation_time_s must be > 0");
  return true;
}

std::vector<Eigen::Vector2d> simulate_gps(const Route& route, const std::vector<double>& times_s,
                                          const GpsConfig& config, std::uint64_t seed) {
  return simulate_gps(MissionMotion(route), times_s, config, seed);  // faults.cpp
}

}  // namespace sim
