#pragma once
// Faults injected into a mission (docs/SCENARIOS.md "Faults"): what goes wrong on a real robot
// and what a localizer has to survive. The sensor/ side of a dataset shows only what the robot
// would log; truth/faults.yaml records what happened (docs/DATASET.md).
//
//   kidnap           at t_s the robot is carried elsewhere: the true pose jumps to waypoints_m[0],
//                    facing waypoints_m[1], and the robot drives on along waypoints_m. SLAM does
//                    not notice: it integrates only the robot's own motion.
//   slam_reset       at t_s the SLAM restarts at the identity: its poses from t_s on are relative
//                    to the base pose at t_s; the drift model goes on as before.
//   slam_jump        a wrong loop closure: at t_s the SLAM's estimate steps step_m in the direction
//                    direction_deg (relative to its heading: 0 ahead, 90 left) and turns by
//                    yaw_deg; every SLAM pose from t_s on carries the step.
//   lidar_blackout   no scans for duration_s from t_s (frames listed, scan cell empty).
//   camera_blackout  no images for duration_s from t_s (frames listed, image cell empty).
//   lidar_occlusion  for duration_s from t_s a truck drives alongside: the azimuth sector
//                    centre_deg +- width_deg / 2 (LiDAR frame, counter-clockwise from +x seen from
//                    above: 90 = left) is blocked by a vertical plane distance_m from the LiDAR,
//                    from the ground up to height_m: those beams return from the truck's side.
//
// Time: a frame at t_k is hit by an interval fault when t_s <= t_k < t_s + duration_s and sees an
// instant fault when t_k >= t_s, both with a tolerance of kFaultTimeTolerance_s (a fault time
// given as 6 with frames every 0.1 s hits the frame whose time is 5.999999999999995).

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/hdl32e.hpp"
#include "sim/trajectory.hpp"

namespace sim {

// Limits (docs/SCENARIOS.md "Faults"): they bound the work one scenario's faults can cause.
inline constexpr std::size_t kMaxFaults = 1000;
inline constexpr double kFaultTimeTolerance_s = 1e-6;
inline constexpr double kMaxSlamJump_m = 1000.0;         // slam_jump step_m
inline constexpr double kMaxOcclusionWidth_deg = 170.0;  // lidar_occlusion width_deg: (0, 170]
inline constexpr double kMinOcclusionDistance_m = 0.5;   // lidar_occlusion distance_m: [0.5, 50]
inline constexpr double kMaxOcclusionDistance_m = 50.0;
inline constexpr double kMaxOcclusionHeight_m = 10.0;  // lidar_occlusion height_m: (0, 10]
// truth/labels of the truck's returns: class vehicle, this instance (scene objects use 1..65534).
inline constexpr std::uint16_t kOcclusionInstance = 0xFFFF;

enum class FaultType {
  kKidnap,
  kSlamReset,
  kSlamJump,
  kLidarBlackout,
  kCameraBlackout,
  kLidarOcclusion
};

// "kidnap", "slam_reset", "slam_jump", "lidar_blackout", "camera_blackout", "lidar_occlusion".
const char* fault_type_name(FaultType type);
std::optional<FaultType> fault_type_from_name(const std::string& name);
// The names above, comma-separated, for error messages.
std::string fault_type_names();

struct Fault {
  FaultType type = FaultType::kSlamReset;
  double t_s = 0.0;
  // lidar_blackout, camera_blackout, lidar_occlusion: how long the fault lasts from t_s.
  double duration_s = 0.0;
  // kidnap: where the robot is put down (waypoints_m[0], facing waypoints_m[1]) and its route on.
  std::vector<Eigen::Vector2d> waypoints_m;
  // slam_jump: the step of the SLAM estimate, in its own base frame at t_s.
  double step_m = 0.0;
  double direction_deg = 0.0;  // of the step: 0 ahead, 90 left
  double yaw_deg = 0.0;        // counter-clockwise
  // lidar_occlusion: the blocked sector and the truck's side (LiDAR frame).
  double centre_deg = 90.0;  // counter-clockwise from the LiDAR's +x
  double width_deg = 60.0;
  double distance_m = 3.0;  // from the LiDAR's vertical axis to the plane, along centre_deg
  double height_m = 3.5;    // the truck's side reaches this high above the ground (base z = 0)

  bool lasts() const;  // an interval fault (blackouts, occlusion), else an instant one
  // An interval fault hits a frame at t_frame_s; an instant one has happened by t_frame_s.
  bool hits(double t_frame_s) const;
  // The values alone (the time line: check_faults). On failure *key is the offending key
  // ("duration_s") and *why the problem ("must be > 0").
  bool IsValid(std::string* why, std::string* key = nullptr) const;
};

// The frame times of a mission of duration_s, one every period_s from 0 (as simulate() uses
// them). Throws std::invalid_argument for more than max_frames.
std::vector<double> mission_frame_times(double duration_s, double period_s, std::size_t max_frames);

// The robot's true motion: the route driven from t = 0, then each kidnap's route from its t_s.
class MissionMotion {
 public:
  struct Leg {
    double start_s;  // mission time at which this route's first waypoint is reached
    Route route;
  };
  explicit MissionMotion(Route route);
  // The kidnaps among `faults` (any order) start their legs. Throws std::invalid_argument naming
  // the fault ("faults[2]") for a kidnap route that is no route or a kidnap time outside the
  // route being driven (after its start, at or before its end).
  MissionMotion(Route route, const std::vector<Fault>& faults, double speed_mps,
                double corner_radius_m);

  const std::vector<Leg>& legs() const { return legs_; }
  double duration_s() const;
  double length_m() const;  // driven: each route up to the next kidnap
  // The leg being driven at t_s (a kidnap at t_s has happened) and the pose on a given leg.
  std::size_t leg_at(double t_s) const;
  Pose2 leg_pose(std::size_t leg, double t_s) const;
  Pose2 at_time(double t_s) const { return leg_pose(leg_at(t_s), t_s); }

 private:
  std::vector<Leg> legs_;
};

// Every check of the faults, their values (Fault::IsValid) and the mission's time line, for a
// route of first_route_s seconds (kidnap routes at speed_mps and corner_radius_m, frames every
// frame_period_s, at most max_frames): at most kMaxFaults; each
// kidnap within the route being driven; each instant fault after the start and at or before the
// last frame; each interval fault within the mission and covering a frame; no two LiDAR faults
// (lidar_blackout, lidar_occlusion) overlapping, nor two camera_blackouts; no two SLAM faults
// (slam_reset, slam_jump) at the same time. `why` names the key ("faults[3].t_s: the
// lidar_blackout at 200 s ends at 204 s, after the end of the mission (148.3 s)").
bool check_faults(const std::vector<Fault>& faults, double first_route_s, double speed_mps,
                  double corner_radius_m, double frame_period_s, std::size_t max_frames,
                  std::string* why);

// What a fault did, for truth/faults.yaml.
struct FaultRecord {
  std::size_t first_frame = 0, last_frame = 0;  // instant faults: the first frame that shows it
  Pose2 before, after;  // kidnap: the true pose (map); slam_*: the SLAM estimate (slam frame)
  std::size_t truck_points = 0;  // lidar_occlusion: returns from the truck, all frames together
};

// The frames a fault hits (interval faults) or the first one that shows it (instant faults);
// false when there is none.
bool fault_frames(const Fault& fault, const std::vector<double>& frame_times, std::size_t* first,
                  std::size_t* last);

// T_slam_base at each frame time with the SLAM faults applied (kidnaps: the motion's legs): the
// drift model of simulate_slam (trajectory.hpp), its increments taken between consecutive frame
// and fault times. Without faults and with one leg it equals simulate_slam(route, ...) bit for bit.
// `records` (if given, sized like faults) receives each SLAM fault's estimate before and after.
std::vector<Pose2> simulate_slam(const MissionMotion& motion, const std::vector<double>& times_s,
                                 const std::vector<Fault>& faults, const SlamDriftConfig& config,
                                 std::uint64_t seed, std::vector<FaultRecord>* records = nullptr);

// GPS fixes along the mission's true motion (simulate_gps of trajectory.hpp).
std::vector<Eigen::Vector2d> simulate_gps(const MissionMotion& motion,
                                          const std::vector<double>& times_s,
                                          const GpsConfig& config, std::uint64_t seed);

// lidar_occlusion on one revolution: every beam of the sector that meets the truck's side before
// its scene return (or without one) returns from the truck instead, with the sensor's range
// noise, quantisation, drop-outs and intensity model (class vehicle, instance kOcclusionInstance);
// beams under or over the side keep their return. lidar_height_m is the LiDAR's height above the
// ground (T_base_lidar's z). The scan must be simulate_revolution's (firing-major, lasers in
// firing order); noise from (seed, revolution_index, ray). Returns the truck's returns.
std::size_t occlude_scan(LidarScan& scan, const Fault& occlusion, double lidar_height_m,
                         const Hdl32eConfig& config, std::uint64_t seed,
                         std::uint64_t revolution_index);

// truth/faults.yaml (format ugvreg-faults-1, docs/DATASET.md), records[i] for faults[i].
std::string faults_yaml(const std::vector<Fault>& faults, const std::vector<FaultRecord>& records);

}  // namespace sim
