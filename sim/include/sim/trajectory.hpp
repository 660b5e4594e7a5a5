#pragma once
// Robot motion: a route over traversable ground driven at constant speed, the GPS-free SLAM
// trajectory the robot would estimate (own frame, drift), and simulated GPS fixes.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace sim {

// Limits of one route (docs/SCENARIOS.md "Limits"): longer routes or more waypoints are errors,
// so that a typo in a scenario cannot make the simulator write frames until the disk is full.
inline constexpr double kMaxRouteLength_m = 50000.0;
inline constexpr std::size_t kMaxRouteWaypoints = 100000;

struct Pose2 {
  Eigen::Vector2d position_m{0.0, 0.0};
  double yaw_rad = 0.0;  // counter-clockwise from +x (east)
};

Eigen::Isometry3d to_isometry3(const Pose2& pose, double z_m = 0.0);
// The base standing at `pose`, z_m, on ground whose gradient (dz/dx, dz/dy) is `ground_gradient`:
// pitched and rolled with it (terrain.hpp rotation_on_slope: pitch = -atan(g . heading), roll =
// atan((g . left) cos(pitch))); exactly to_isometry3(pose, z_m) on level ground.
Eigen::Isometry3d to_isometry3(const Pose2& pose, double z_m,
                               const Eigen::Vector2d& ground_gradient);

// A polyline route whose corners are rounded by circular arcs, driven at constant speed.
// Heading follows the path tangent, so it is continuous.
class Route {
 public:
  // Throws std::invalid_argument if there are fewer than two distinct waypoints or more than
  // kMaxRouteWaypoints, a non-finite coordinate, speed/corner radius out of range, or a route
  // longer than kMaxRouteLength_m.
  Route(std::vector<Eigen::Vector2d> waypoints_m, double speed_mps, double corner_radius_m = 3.0);

  double length_m() const { return length_m_; }
  double duration_s() const { return length_m_ / speed_mps_; }
  Pose2 at_distance(double s_m) const;  // clamped to [0, length]
  Pose2 at_time(double t_s) const { return at_distance(t_s * speed_mps_); }

 private:
  struct Piece {  // a straight segment (curvature 0) or an arc
    Eigen::Vector2d start;
    double start_yaw_rad, length_m, curvature_per_m;
  };
  std::vector<Piece> pieces_;
  std::vector<double> piece_start_m_;
  double length_m_ = 0.0;
  double speed_mps_ = 1.0;
};

// A random walk over a street graph: from a seeded start node, follow edges (never straight
// back unless at a dead end) until `length_m` is reached. Returns node positions in order.
// Throws std::invalid_argument for a length outside (0, kMaxRouteLength_m], an edge to a
// missing node, a street shorter than 1 cm (the walk would not advance) or no edges.
std::vector<Eigen::Vector2d> random_street_route(const std::vector<Eigen::Vector2f>& nodes_m,
                                                 const std::vector<std::pair<int, int>>& edges,
                                                 double length_m, std::uint64_t seed);

struct SlamDriftConfig {
  double scale_error = 0.01;                   // relative odometry scale error (0.01 = +1 %)
  double heading_walk_rad_per_sqrt_m = 0.002;  // random-walk heading drift per √metre driven
  double position_noise_m_per_sqrt_m = 0.01;   // white position noise per √metre driven
  bool IsValid(std::string* why) const;
};

// T_slam_base at each time: the SLAM frame is the base pose at times_s[0], increments are
// perturbed by scale error and heading drift. Deterministic for a seed.
std::vector<Pose2> simulate_slam(const Route& route, const std::vector<double>& times_s,
                                 const SlamDriftConfig& config, std::uint64_t seed);

struct GpsConfig {
  double sigma_m = 2.5;              // standard deviation of the horizontal error, per axis
  double correlation_time_s = 60.0;  // first-order Gauss–Markov error
  bool IsValid(std::string* why) const;
};

// GPS positions (map frame) at each time: truth plus a time-correlated error.
std::vector<Eigen::Vector2d> simulate_gps(const Route& route, const std::vector<double>& times_s,
                                          const GpsConfig& config, std::uint64_t seed);

}  // namespace sim
