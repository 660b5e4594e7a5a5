// Faults between the flight and the mission (faults.hpp, docs/SCENARIOS.md "Faults"): the rules of
// a fault, the robot's true motion with kidnaps, the time line of what each frame sees, the SLAM
// and GPS the faults corrupt, the truck that drives alongside and occludes the LiDAR, and
// truth/faults.yaml. About 600 lines in six sections (the banners below), kept in one file because
// every section reads the same Fault list in time order; the banners are its seams if it grows.
#include "sim/faults.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "sim/rng.hpp"
#include "sim/semantic_class.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/constants.hpp"

namespace sim {
namespace {

constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

double wrap_pi(double a) { return std::atan2(std::sin(a), std::cos(a)); }

std::string num(double v) {
  std::ostringstream text;
  text << v;
  return text.str();
}

std::string fixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

bool is_slam_fault(FaultType t) { return t == FaultType::kSlamReset || t == FaultType::kSlamJump; }
bool is_lidar_fault(FaultType t) {
  return t == FaultType::kLidarBlackout || t == FaultType::kLidarOcclusion;
}

// "faults[3] (lidar_blackout at 60 s)"
std::string fault_name(const std::vector<Fault>& faults, std::size_t i) {
  return "faults[" + std::to_string(i) + "] (" + fault_type_name(faults[i].type) + " at " +
         num(faults[i].t_s) + " s)";
}

// The kidnaps' indices in time order (ties: list order).
std::vector<std::size_t> kidnaps_in_time_order(const std::vector<Fault>& faults) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    if (faults[i].type == FaultType::kKidnap) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return faults[a].t_s < faults[b].t_s; });
  return order;
}

// A kidnap's route, or std::invalid_argument naming the fault's key.
Route kidnap_route(const std::vector<Fault>& faults, std::size_t i, double speed_mps,
                   double corner_radius_m) {
  try {
    return Route(faults[i].waypoints_m, speed_mps, corner_radius_m);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("faults[" + std::to_string(i) + "].waypoints_m: " + e.what());
  }
}

// The time line of the legs: [start, end] of each route, checking each kidnap lies within the
// route being driven. Throws std::invalid_argument.
struct Span {
  double start_s, end_s;
};
std::vector<Span> leg_spans(const std::vector<Fault>& faults, double first_route_s,
                            double speed_mps, double corner_radius_m, std::vector<Route>* routes) {
  std::vector<Span> spans{{0.0, first_route_s}};
  for (const std::size_t i : kidnaps_in_time_order(faults)) {
    const Span& current = spans.back();
    const double t = faults[i].t_s;
    if (!(t > current.start_s + kFaultTimeTolerance_s)) {
      throw std::invalid_argument("faults[" + std::to_string(i) + "].t_s: the kidnap at " + num(t) +
                                  " s must come after the start of the route being driven (" +
                                  (spans.size() == 1
                                       ? std::string("the mission's start, 0 s")
                                       : "the kidnap at " + num(current.start_s) + " s") +
                                  ")");
    }
    if (!(t <= current.end_s + kFaultTimeTolerance_s)) {
      throw std::invalid_argument("faults[" + std::to_string(i) + "].t_s: the kidnap at " + num(t) +
                                  " s comes after the end of the route being driven (" +
                                  num(current.end_s) + " s)");
    }
    Route route = kidnap_route(faults, i, speed_mps, corner_radius_m);
    spans.push_back({t, t + route.duration_s()});
    if (routes) routes->push_back(std::move(route));
  }
  return spans;
}

}  // namespace

const char* fault_type_name(FaultType type) {
  switch (type) {
    case FaultType::kKidnap:
      return "kidnap";
    case FaultType::kSlamReset:
      return "slam_reset";
    case FaultType::kSlamJump:
      return "slam_jump";
    case FaultType::kLidarBlackout:
      return "lidar_blackout";
    case FaultType::kCameraBlackout:
      return "camera_blackout";
    case FaultType::kLidarOcclusion:
      return "lidar_occlusion";
  }
  return "?";
}

std::optional<FaultType> fault_type_from_name(const std::string& name) {
  for (const FaultType t :
       {FaultType::kKidnap, FaultType::kSlamReset, FaultType::kSlamJump, FaultType::kLidarBlackout,
        FaultType::kCameraBlackout, FaultType::kLidarOcclusion}) {
    if (name == fault_type_name(t)) return t;
  }
  return std::nullopt;
}

std::string fault_type_names() {
  return "kidnap, slam_reset, slam_jump, lidar_blackout, camera_blackout, lidar_occlusion";
}

bool Fault::lasts() const {
  return type == FaultType::kLidarBlackout || type == FaultType::kCameraBlackout ||
         type == FaultType::kLidarOcclusion;
}

bool Fault::hits(double t_frame_s) const {
  if (!(t_frame_s >= t_s - kFaultTimeTolerance_s)) return false;
  return !lasts() || t_frame_s < t_s + duration_s - kFaultTimeTolerance_s;
}

bool Fault::IsValid(std::string* why, std::string* key) const {
  auto fail = [why, key](const std::string& k, const std::string& m) {
    if (why) *why = m;
    if (key) *key = k;
    return false;
  };
  if (!std::isfinite(t_s) || t_s < 0.0) return fail("t_s", "must be a time >= 0 s");
  if (lasts() && !(std::isfinite(duration_s) && duration_s > 0.0))
    return fail("duration_s", "must be > 0 s");
  switch (type) {
    case FaultType::kKidnap:
      if (waypoints_m.size() < 2)
        return fail("waypoints_m",
                    "needs at least 2 waypoints (where the robot is put down, where it heads)");
      if (waypoints_m.size() > kMaxRouteWaypoints)
        return fail("waypoints_m", "has " + std::to_string(waypoints_m.size()) +
                                       " points, more than the limit of " +
                                       std::to_string(kMaxRouteWaypoints));
      for (std::size_t j = 0; j < waypoints_m.size(); ++j) {
        if (!waypoints_m[j].allFinite())
          return fail("waypoints_m[" + std::to_string(j) + "]", "is not finite");
      }
      break;
    case FaultType::kSlamJump:
      if (!(step_m >= 0.0 && step_m <= kMaxSlamJump_m))
        return fail("step_m", "must be in [0, " + num(kMaxSlamJump_m) + "] m");
      if (!(std::abs(direction_deg) <= 360.0))
        return fail("direction_deg", "must be in [-360, 360] degrees");
      if (!(std::abs(yaw_deg) <= 180.0)) return fail("yaw_deg", "must be in [-180, 180] degrees");
      if (step_m == 0.0 && yaw_deg == 0.0)
        return fail("step_m", "and yaw_deg are both 0: a slam_jump needs a step or a turn");
      break;
    case FaultType::kLidarOcclusion:
      if (!(std::abs(centre_deg) <= 360.0))
        return fail("centre_deg", "must be in [-360, 360] degrees");
      if (!(width_deg > 0.0 && width_deg <= kMaxOcclusionWidth_deg))
        return fail("width_deg", "must be in (0, " + num(kMaxOcclusionWidth_deg) + "] degrees");
      if (!(distance_m >= kMinOcclusionDistance_m && distance_m <= kMaxOcclusionDistance_m))
        return fail("distance_m", "must be in [" + num(kMinOcclusionDistance_m) + ", " +
                                      num(kMaxOcclusionDistance_m) + "] m");
      if (!(height_m > 0.0 && height_m <= kMaxOcclusionHeight_m))
        return fail("height_m", "must be in (0, " + num(kMaxOcclusionHeight_m) + "] m");
      break;
    case FaultType::kSlamReset:
    case FaultType::kLidarBlackout:
    case FaultType::kCameraBlackout:
      break;
  }
  return true;
}

std::vector<double> mission_frame_times(double duration_s, double period_s,
                                        std::size_t max_frames) {
  if (!(period_s > 0.0) || !std::isfinite(duration_s))
    throw std::invalid_argument("frames: bad duration or period");
  std::vector<double> times;
  for (double t = 0.0; t <= duration_s + 1e-9; t += period_s) {
    if (times.size() >= max_frames) {
      throw std::invalid_argument("frames: the route gives more than the limit of " +
                                  std::to_string(max_frames) + " frames");
    }
    times.push_back(t);
  }
  return times;
}

// ---- The robot's true motion ------------------------------------------------------------------

MissionMotion::MissionMotion(Route route) { legs_.push_back({0.0, std::move(route)}); }

MissionMotion::MissionMotion(Route route, const std::vector<Fault>& faults, double speed_mps,
                             double corner_radius_m) {
  std::vector<Route> routes;
  const std::vector<Span> spans =
      leg_spans(faults, route.duration_s(), speed_mps, corner_radius_m, &routes);
  legs_.push_back({0.0, std::move(route)});
  for (std::size_t k = 0; k < routes.size(); ++k)
    legs_.push_back({spans[k + 1].start_s, std::move(routes[k])});
}

double MissionMotion::duration_s() const {
  return legs_.back().start_s + legs_.back().route.duration_s();
}

double MissionMotion::length_m() const {
  double length = 0.0;
  for (std::size_t k = 0; k + 1 < legs_.size(); ++k) {
    const Route& r = legs_[k].route;
    const double driven_s = legs_[k + 1].start_s - legs_[k].start_s;
    length += r.length_m() * std::min(1.0, driven_s / r.duration_s());
  }
  return length + legs_.back().route.length_m();
}

std::size_t MissionMotion::leg_at(double t_s) const {
  for (std::size_t k = legs_.size(); k-- > 1;) {
    if (t_s >= legs_[k].start_s - kFaultTimeTolerance_s) return k;
  }
  return 0;
}

Pose2 MissionMotion::leg_pose(std::size_t leg, double t_s) const {
  const Leg& l = legs_.at(leg);
  return l.route.at_time(t_s - l.start_s);
}

// ---- The time line ----------------------------------------------------------------------------

bool check_faults(const std::vector<Fault>& faults, double first_route_s, double speed_mps,
                  double corner_radius_m, double frame_period_s, std::size_t max_frames,
                  std::string* why) {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (faults.size() > kMaxFaults)
    return fail("faults: " + std::to_string(faults.size()) + " faults, more than the limit of " +
                std::to_string(kMaxFaults));
  std::string sub, key;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    if (!faults[i].IsValid(&sub, &key))
      return fail("faults[" + std::to_string(i) + "]." + key + " " + sub);
  }
  std::vector<Span> spans;
  std::vector<double> times;
  try {
    spans = leg_spans(faults, first_route_s, speed_mps, corner_radius_m, nullptr);
    times = mission_frame_times(spans.back().end_s, frame_period_s, max_frames);
  } catch (const std::invalid_argument& e) {
    return fail(e.what());
  }
  const double end_s = spans.back().end_s;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const Fault& f = faults[i];
    const std::string at = "faults[" + std::to_string(i) + "].t_s: the " + fault_type_name(f.type) +
                           " at " + num(f.t_s) + " s";
    std::size_t first = 0, last = 0;
    if (!f.lasts()) {
      if (!(f.t_s > kFaultTimeTolerance_s))
        return fail(at + " must come after the mission's start (t_s > 0)");
      if (!fault_frames(f, times, &first, &last)) {
        return fail(at + " comes after the last frame (" + num(times.back()) +
                    " s; the mission ends at " + num(end_s) + " s)");
      }
      continue;
    }
    if (f.t_s + f.duration_s > end_s + kFaultTimeTolerance_s) {
      return fail(at + " ends at " + num(f.t_s + f.duration_s) +
                  " s, after the end of the mission (" + num(end_s) + " s)");
    }
    if (!fault_frames(f, times, &first, &last)) {
      return fail(at + " lasting " + num(f.duration_s) + " s covers no frame (frames every " +
                  num(frame_period_s) + " s)");
    }
  }
  for (std::size_t i = 0; i < faults.size(); ++i) {
    for (std::size_t j = i + 1; j < faults.size(); ++j) {
      const Fault &a = faults[i], &b = faults[j];
      if (is_slam_fault(a.type) && is_slam_fault(b.type) &&
          std::abs(a.t_s - b.t_s) <= kFaultTimeTolerance_s) {
        return fail(fault_name(faults, i) + " and " + fault_name(faults, j) +
                    " are two SLAM faults at the same time");
      }
      const bool same_sensor =
          (is_lidar_fault(a.type) && is_lidar_fault(b.type)) ||
          (a.type == FaultType::kCameraBlackout && b.type == FaultType::kCameraBlackout);
      if (same_sensor && a.t_s < b.t_s + b.duration_s - kFaultTimeTolerance_s &&
          b.t_s < a.t_s + a.duration_s - kFaultTimeTolerance_s) {
        return fail(fault_name(faults, i) + " and " + fault_name(faults, j) + " overlap in time (" +
                    num(a.t_s) + " to " + num(a.t_s + a.duration_s) + " s, " + num(b.t_s) + " to " +
                    num(b.t_s + b.duration_s) + " s): one " +
                    (a.type == FaultType::kCameraBlackout ? "camera" : "LiDAR") +
                    " fault at a time");
      }
    }
  }
  return true;
}

bool fault_frames(const Fault& fault, const std::vector<double>& frame_times, std::size_t* first,
                  std::size_t* last) {
  const auto begin =
      std::lower_bound(frame_times.begin(), frame_times.end(), fault.t_s - kFaultTimeTolerance_s);
  if (begin == frame_times.end()) return false;
  const std::size_t a = static_cast<std::size_t>(begin - frame_times.begin());
  std::size_t b = a;
  if (fault.lasts()) {
    const auto end = std::lower_bound(begin, frame_times.end(),
                                      fault.t_s + fault.duration_s - kFaultTimeTolerance_s);
    if (end == begin) return false;
    b = static_cast<std::size_t>(end - frame_times.begin()) - 1;
  }
  if (first) *first = a;
  if (last) *last = b;
  return true;
}

// ---- SLAM and GPS -----------------------------------------------------------------------------

std::vector<Pose2> simulate_slam(const MissionMotion& motion, const std::vector<double>& times_s,
                                 const std::vector<Fault>& faults, const SlamDriftConfig& config,
                                 std::uint64_t seed, std::vector<FaultRecord>* records) {
  std::vector<Pose2> slam;
  if (times_s.empty()) return slam;
  // The knots between which increments are drawn: every frame time, and every fault time that
  // is not a frame's (within kFaultTimeTolerance_s); each knot carries the faults that act there.
  struct Knot {
    double t_s;
    std::size_t frame;
    std::vector<std::size_t> faults;
  };
  std::vector<Knot> knots;
  knots.reserve(times_s.size());
  for (std::size_t k = 0; k < times_s.size(); ++k) knots.push_back({times_s[k], k, {}});
  std::vector<Knot> between;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const Fault& f = faults[i];
    if (f.type != FaultType::kKidnap && !is_slam_fault(f.type)) continue;
    const auto it = std::lower_bound(times_s.begin(), times_s.end(), f.t_s - kFaultTimeTolerance_s);
    if (it != times_s.end() && *it <= f.t_s + kFaultTimeTolerance_s) {
      knots[static_cast<std::size_t>(it - times_s.begin())].faults.push_back(i);
    } else {
      between.push_back({f.t_s, kNone, {i}});
    }
  }
  if (!between.empty()) {
    std::stable_sort(between.begin(), between.end(),
                     [](const Knot& a, const Knot& b) { return a.t_s < b.t_s; });
    std::vector<Knot> merged;
    merged.reserve(knots.size() + between.size());
    std::merge(knots.begin(), knots.end(), between.begin(), between.end(),
               std::back_inserter(merged),
               [](const Knot& a, const Knot& b) { return a.t_s < b.t_s; });
    knots = std::move(merged);
  }

  Rng rng(hash_combine(seed, 0x51A4));
  Pose2 estimate;  // identity: the SLAM frame is the first base pose
  slam.reserve(times_s.size());
  for (std::size_t j = 0; j < knots.size(); ++j) {
    if (j > 0) {
      // The true increment on the leg driven since the previous knot, in the previous base frame.
      const std::size_t leg = motion.leg_at(knots[j - 1].t_s);
      const Pose2 truth_prev = motion.leg_pose(leg, knots[j - 1].t_s);
      const Pose2 truth = motion.leg_pose(leg, knots[j].t_s);
      const Eigen::Rotation2Dd R_prev(truth_prev.yaw_rad);
      const Eigen::Vector2d delta_base =
          R_prev.inverse() * (truth.position_m - truth_prev.position_m);
      const double delta_yaw = wrap_pi(truth.yaw_rad - truth_prev.yaw_rad);
      const double dist = delta_base.norm();
      const double heading_step =
          config.heading_walk_rad_per_sqrt_m * std::sqrt(dist) * rng.normal();
      const Eigen::Vector2d noise(rng.normal(), rng.normal());
      const Eigen::Vector2d measured = (1.0 + config.scale_error) * delta_base +
                                       config.position_noise_m_per_sqrt_m * std::sqrt(dist) * noise;
      estimate.position_m += Eigen::Rotation2Dd(estimate.yaw_rad) * measured;
      estimate.yaw_rad =
          wrap_pi(estimate.yaw_rad + delta_yaw + heading_step);  // the walk accumulates
    }
    for (const std::size_t i : knots[j].faults) {
      const Fault& f = faults[i];
      const Pose2 before = estimate;
      if (f.type == FaultType::kSlamReset) {
        estimate = Pose2{};
      } else if (f.type == FaultType::kSlamJump) {
        const double direction = estimate.yaw_rad + ugvreg::deg_to_rad(f.direction_deg);
        estimate.position_m += f.step_m * Eigen::Vector2d(std::cos(direction), std::sin(direction));
        estimate.yaw_rad = wrap_pi(estimate.yaw_rad + ugvreg::deg_to_rad(f.yaw_deg));
      } else {
        continue;  // a kidnap: SLAM does not notice
      }
      if (records && i < records->size()) {
        (*records)[i].before = before;
        (*records)[i].after = estimate;
      }
    }
    if (knots[j].frame != kNone) slam.push_back(estimate);
  }
  return slam;
}

std::vector<Eigen::Vector2d> simulate_gps(const MissionMotion& motion,
                                          const std::vector<double>& times_s,
                                          const GpsConfig& config, std::uint64_t seed) {
  std::vector<Eigen::Vector2d> fixes;
  fixes.reserve(times_s.size());
  Rng rng(hash_combine(seed, 0x6B5));
  Eigen::Vector2d error(rng.normal(), rng.normal());
  error *= config.sigma_m;
  double t_prev = times_s.empty() ? 0.0 : times_s.front();
  for (double t : times_s) {
    // First-order Gauss–Markov: stationary with standard deviation sigma_m.
    const double a = std::exp(-(t - t_prev) / config.correlation_time_s);
    error = a * error +
            std::sqrt(1.0 - a * a) * config.sigma_m * Eigen::Vector2d(rng.normal(), rng.normal());
    fixes.push_back(motion.at_time(t).position_m + error);
    t_prev = t;
  }
  return fixes;
}

// ---- The truck alongside ----------------------------------------------------------------------

std::size_t occlude_scan(LidarScan& scan, const Fault& occlusion, double lidar_height_m,
                         const Hdl32eConfig& config, std::uint64_t seed,
                         std::uint64_t revolution_index) {
  if (occlusion.type != FaultType::kLidarOcclusion)
    throw std::invalid_argument("occlude_scan: not a lidar_occlusion fault");
  std::string why, key;
  if (!occlusion.IsValid(&why, &key))
    throw std::invalid_argument("occlude_scan: " + key + " " + why);
  ugvreg::validate(config, "occlude_scan: Hdl32eConfig");
  if (!std::isfinite(lidar_height_m))
    throw std::invalid_argument("occlude_scan: the LiDAR's height is not finite");
  const int num_firings = hdl32e_firings_per_revolution(config.rotation_hz);
  const std::array<float, kHdl32eNumLasers>& elevations = hdl32e_elevations_deg();
  const double centre = ugvreg::deg_to_rad(occlusion.centre_deg),
               half_width = ugvreg::deg_to_rad(occlusion.width_deg) / 2.0;
  const double bottom_z = -lidar_height_m, top_z = occlusion.height_m - lidar_height_m;
  const double gain = static_cast<double>(config.intensity_gain) *
                      static_cast<double>(class_info(SemanticClass::kVehicle).reflectance);
  const std::uint32_t label = static_cast<std::uint32_t>(SemanticClass::kVehicle) |
                              (static_cast<std::uint32_t>(kOcclusionInstance) << 16);
  const std::uint64_t stream = hash_combine(hash_combine(seed, 0x0CC1), revolution_index);
  const std::vector<LidarPoint>& in = scan.points;
  std::vector<LidarPoint> out;
  out.reserve(in.size() + 1024);
  std::size_t cursor = 0, truck = 0;
  for (int b = 0; b < num_firings; ++b) {
    const std::uint16_t azimuth = hdl32e_azimuth_centideg(b, num_firings);
    std::size_t end = cursor;  // the scene's returns of firing b: in[cursor, end)
    while (end < in.size() && in[end].azimuth_centideg == azimuth) ++end;
    // The packet azimuth turns clockwise; the sector is counter-clockwise from +x.
    const double azimuth_rad = azimuth * ugvreg::kRadPerCentidegree;
    const double offset = wrap_pi(-azimuth_rad - centre);
    if (std::abs(offset) > half_width) {
      out.insert(out.end(), in.begin() + static_cast<std::ptrdiff_t>(cursor),
                 in.begin() + static_cast<std::ptrdiff_t>(end));
      cursor = end;
      continue;
    }
    const float cos_az = static_cast<float>(std::cos(azimuth_rad)),
                sin_az = static_cast<float>(std::sin(azimuth_rad));
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      const std::uint16_t ring = hdl32e_ring(l);
      const LidarPoint* scene = cursor < end && in[cursor].ring == ring ? &in[cursor++] : nullptr;
      const double elevation =
          ugvreg::deg_to_rad(static_cast<double>(elevations[static_cast<std::size_t>(l)]));
      const double cos_incidence =
          std::cos(elevation) * std::cos(offset);  // beam . the side's normal
      const double range_m = occlusion.distance_m / cos_incidence;
      const double z = range_m * std::sin(elevation);
      if (z < bottom_z || z > top_z || (scene && static_cast<double>(scene->range_m) <= range_m)) {
        if (scene) out.push_back(*scene);  // under or over the truck's side, or nearer than it
        continue;
      }
      // The beam ends on the truck: its return, if the sensor model keeps one, replaces the
      // scene's.
      Rng rng(hash_combine(stream, static_cast<std::uint64_t>(kHdl32eNumLasers * b + l)));
      const double noisy_m =
          range_m + static_cast<double>(config.range_noise_sigma_m) * rng.normal();
      const double quantum = static_cast<double>(config.range_quantum_m);
      const double measured_m = quantum * std::floor(noisy_m / quantum + 0.5);
      const bool dropped = static_cast<double>(config.dropout_probability) > 0.0 &&
                           rng.uniform() < static_cast<double>(config.dropout_probability);
      const double value = gain * cos_incidence /
                           (1.0 + measured_m / static_cast<double>(config.intensity_falloff_m));
      if (dropped || !(noisy_m > 0.0) || measured_m < static_cast<double>(config.min_range_m) ||
          measured_m > static_cast<double>(config.max_range_m) ||
          value < static_cast<double>(config.min_intensity) || !(value > 0.0)) {
        continue;
      }
      const float cos_el = static_cast<float>(std::cos(elevation)),
                  sin_el = static_cast<float>(std::sin(elevation));
      LidarPoint p{};
      p.range_m = static_cast<float>(measured_m);
      p.x = p.range_m * (cos_el * cos_az);
      p.y = p.range_m * (-cos_el * sin_az);
      p.z = p.range_m * sin_el;
      p.intensity = static_cast<float>(std::min(std::floor(value + 0.5), 255.0));
      p.ring = ring;
      p.time_s = static_cast<float>(hdl32e_laser_time_s(b, l));
      p.azimuth_centideg = azimuth;
      p.label = label;
      out.push_back(p);
      ++truck;
    }
    if (cursor != end)
      throw std::invalid_argument("occlude_scan: the scan's returns are not in firing order");
  }
  if (cursor != in.size())
    throw std::invalid_argument("occlude_scan: the scan's returns are not on the firing grid");
  scan.points = std::move(out);
  return truck;
}

// ---- truth/faults.yaml ------------------------------------------------------------------------

namespace {

void emit_pose(YAML::Emitter& y, const char* key, const Pose2& p) {
  y << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginMap;
  y << YAML::Key << "position_m" << YAML::Value << YAML::Flow << YAML::BeginSeq
    << fixed(p.position_m.x(), 4) << fixed(p.position_m.y(), 4) << YAML::EndSeq;
  y << YAML::Key << "heading_deg" << YAML::Value << fixed(ugvreg::rad_to_deg(p.yaw_rad), 3);
  y << YAML::EndMap;
}

}  // namespace

std::string faults_yaml(const std::vector<Fault>& faults, const std::vector<FaultRecord>& records) {
  if (records.size() != faults.size())
    throw std::invalid_argument("faults_yaml: one record per fault");
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "format" << YAML::Value << "ugvreg-faults-1";
  y << YAML::Key << "faults" << YAML::Value;
  if (faults.empty()) y << YAML::Flow;
  y << YAML::BeginSeq;
  for (std::size_t i = 0; i < faults.size(); ++i) {
    const Fault& f = faults[i];
    const FaultRecord& r = records[i];
    y << YAML::BeginMap;
    y << YAML::Key << "type" << YAML::Value << fault_type_name(f.type);
    y << YAML::Key << "t_s" << YAML::Value << fixed(f.t_s, 6);
    if (f.lasts()) y << YAML::Key << "duration_s" << YAML::Value << fixed(f.duration_s, 6);
    y << YAML::Key << "first_frame" << YAML::Value << std::to_string(r.first_frame);
    if (f.lasts()) y << YAML::Key << "last_frame" << YAML::Value << std::to_string(r.last_frame);
    switch (f.type) {
      case FaultType::kKidnap:
        emit_pose(y, "truth_before", r.before);
        emit_pose(y, "truth_after", r.after);
        y << YAML::Key << "waypoints_m" << YAML::Value << YAML::Flow << YAML::BeginSeq;
        for (const Eigen::Vector2d& w : f.waypoints_m) {
          y << YAML::Flow << YAML::BeginSeq << fixed(w.x(), 4) << fixed(w.y(), 4) << YAML::EndSeq;
        }
        y << YAML::EndSeq;
        break;
      case FaultType::kSlamReset:
        emit_pose(y, "slam_before", r.before);
        break;
      case FaultType::kSlamJump:
        y << YAML::Key << "step_m" << YAML::Value << fixed(f.step_m, 4);
        y << YAML::Key << "direction_deg" << YAML::Value << fixed(f.direction_deg, 3);
        y << YAML::Key << "yaw_deg" << YAML::Value << fixed(f.yaw_deg, 3);
        emit_pose(y, "slam_before", r.before);
        emit_pose(y, "slam_after", r.after);
        break;
      case FaultType::kLidarOcclusion:
        y << YAML::Key << "centre_deg" << YAML::Value << fixed(f.centre_deg, 3);
        y << YAML::Key << "width_deg" << YAML::Value << fixed(f.width_deg, 3);
        y << YAML::Key << "distance_m" << YAML::Value << fixed(f.distance_m, 4);
        y << YAML::Key << "height_m" << YAML::Value << fixed(f.height_m, 4);
        y << YAML::Key << "truck_points" << YAML::Value << std::to_string(r.truck_points);
        break;
      case FaultType::kLidarBlackout:
      case FaultType::kCameraBlackout:
        break;
    }
    y << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  if (!y.good())
    throw std::runtime_error(std::string("faults.yaml: YAML emitter error: ") + y.GetLastError());
  return std::string(y.c_str()) + "\n";
}

}  // namespace sim
