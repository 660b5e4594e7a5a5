#pragma once
// Moving actors of the mission (T1): vehicles driving the streets, cyclists in the lanes,
// pedestrians on the sidewalks. Never in the UAV flight (T0). Each actor follows its own seeded
// random walk over the street graph at its own constant speed; its pose is a function of time,
// so the LiDAR sees it at each firing's own time (MovingTriangles, motion blur over one
// revolution) and the camera at the image's time. docs/SCENARIOS.md "actors", docs/DATASET.md.
//
// Actors do not react to each other, to parked vehicles or to the robot (they may pass through
// them); they stand upright (yaw only) on the ground height that `ground_z` gives.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/raycaster.hpp"
#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"
#include "sim/trajectory.hpp"

namespace sim {

enum class ActorKind : std::uint8_t { kVehicle, kCyclist, kPedestrian };

inline constexpr int kMaxActorsPerKind = 1000;
// SemanticKITTI's moving classes (semantic-kitti.yaml) for the actors' points in truth/labels.
inline constexpr std::uint16_t kKittiMovingCar = 252;
inline constexpr std::uint16_t kKittiMovingBicyclist = 253;
inline constexpr std::uint16_t kKittiMovingPerson = 254;

struct ActorConfig {
  int vehicles = 0;
  int cyclists = 0;
  int pedestrians = 0;
  double vehicle_speed_mps = 8.0;  // each actor's speed: this x U(0.8, 1.2)
  double cyclist_speed_mps = 4.5;
  double pedestrian_speed_mps = 1.4;

  bool any() const { return vehicles + cyclists + pedestrians > 0; }
  bool IsValid(std::string* why) const;  // counts in [0, kMaxActorsPerKind], speeds in (0, 30]
};

const char* actor_kind_name(ActorKind kind);   // "vehicle", "cyclist", "pedestrian"
SemanticClass actor_class(ActorKind kind);     // kVehicle; kObstacle for cyclists and pedestrians
std::uint16_t actor_kitti_id(ActorKind kind);  // 252, 253, 254

class Actors {
 public:
  // Lays out config's actors on `streets` (road_width_m from it; pedestrians on sidewalks of
  // sidewalk_width_m) with routes long enough for [0, duration_s]; instance ids first_instance,
  // first_instance + 1, ... in the order vehicles, cyclists, pedestrians. Deterministic in seed.
  // Throws std::invalid_argument for an invalid config, a street graph without edges, or
  // instance ids past 65535.
  Actors(const ActorConfig& config, const StreetNetwork& streets, float sidewalk_width_m,
         double duration_s, std::uint64_t seed, std::uint16_t first_instance,
         std::function<double(const Eigen::Vector2d&)> ground_z);

  std::size_t size() const { return actors_.size(); }
  ActorKind kind(std::size_t a) const { return actors_[a].kind; }
  std::uint16_t instance(std::size_t a) const { return actors_[a].instance; }
  double speed_mps(std::size_t a) const { return actors_[a].speed_mps; }
  std::uint16_t first_instance() const { return first_instance_; }
  // The actor of an instance id, or -1 when it is no actor's.
  int actor_of_instance(std::uint32_t instance) const;

  Pose2 pose(std::size_t a, double t_s) const;                       // xy and heading at t_s
  Eigen::Isometry3f T_world_actor(std::size_t a, double t_s) const;  // on the ground, yaw only
  const Mesh& mesh(std::size_t a) const;  // in the actor frame (x forward, z up)

  // The actors within radius_m of centre_m at t0_s (plus their travel), `time_steps` snapshots
  // evenly spaced over [t0_s, t1_s], world frame, for a MovingRaycaster.
  MovingTriangles moving_triangles(double t0_s, double t1_s, int time_steps,
                                   const Eigen::Vector2d& centre_m, double radius_m) const;
  // Every actor at t_s as world-frame triangles (the camera's view of them).
  FlatScene flat_at(double t_s) const;

 private:
  struct Actor {
    ActorKind kind;
    std::uint16_t instance;
    double speed_mps, phase_m;
    int mesh;
    Route route;
  };
  std::vector<Actor> actors_;
  std::vector<Mesh> meshes_;
  std::uint16_t first_instance_ = 0;
  std::function<double(const Eigen::Vector2d&)> ground_z_;
};

}  // namespace sim
