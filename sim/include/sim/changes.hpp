#pragma once
// Structural changes between the UAV flight (T0) and the UGV mission (T1): movable objects
// moved, removed, or added (new obstacles). The flight sees the scene before, the mission's
// LiDAR and camera see it after; truth/changes.yaml records what changed.

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"

namespace sim {

struct StructuralChangeConfig {
  // Random changes, drawn from the seed among the objects (or free ground) inside `region_m`.
  int move_count = 0;
  float move_distance_m = 5.0f;  // moved objects shift this far along their own heading (±)
  int remove_count = 0;
  int add_count = 0;                            // new obstacles on open ground off the roads
  std::optional<Eigen::AlignedBox2f> region_m;  // default: the whole site
  // Explicit changes, applied before the random ones.
  std::vector<std::string> remove_ids;
  std::vector<SceneObject> add_objects;  // ids must be new; meshes must exist
  std::uint64_t seed = 1;

  bool IsValid(std::string* why = nullptr) const;
};

struct SceneChange {
  enum class Kind { kMoved, kRemoved, kAdded };
  Kind kind;
  std::string id;
  std::string mesh;
  Eigen::Vector2f from_m{0.0f, 0.0f};  // before (moved, removed)
  Eigen::Vector2f to_m{0.0f, 0.0f};    // after (moved, added)
  float yaw_rad = 0.0f;
};

struct ChangedScene {
  Scene scene;
  std::vector<SceneChange> changes;
};

// Throws std::invalid_argument for unknown ids/meshes or a config that cannot be met (more
// changes than objects). `streets` (optional) keeps added and moved objects off the roads.
ChangedScene apply_structural_changes(const Scene& before, const StructuralChangeConfig& config,
                                      const StreetNetwork* streets);

std::string changes_to_yaml(const std::vector<SceneChange>& changes,
                            const std::string& appearance_summary);

}  // namespace sim
