#include "sim/changes.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sim/rng.hpp"

namespace sim {
namespace {

bool inside(const std::optional<Eigen::AlignedBox2f>& region, const Eigen::Vector2f& p) {
  return !region || region->contains(p);
}

bool clear_of_objects(const Scene& scene, const Eigen::Vector2f& p, float clearance_m) {
  for (const SceneObject& o : scene.objects) {
    if ((o.position_m - p).norm() < clearance_m) return false;
  }
  return true;
}

// The mesh new obstacles are instanced from: the first prototype made of obstacle material.
std::string obstacle_mesh(const Scene& scene) {
  for (const auto& [name, mesh] : scene.object_meshes) {
    for (const Material& m : mesh.materials) {
      if (m.semantic_class == SemanticClass::kObstacle) return name;
    }
  }
  if (scene.object_meshes.empty())
    throw std::invalid_argument("the scene has no object meshes to add obstacles from");
  return scene.object_meshes.front().first;
}

const char* kind_name(SceneChange::Kind k) {
  switch (k) {
    case SceneChange::Kind::kMoved:
      return "moved";
    case SceneChange::Kind::kRemoved:
      return "removed";
    default:
      return "added";
  }
}

}  // namespace

bool StructuralChangeConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (move_count < 0 || remove_count < 0 || add_count < 0)
    return fail("change counts must be >= 0");
  if (!(std::isfinite(move_distance_m) && move_distance_m >= 0.0f))
    return fail("move_distance_m must be >= 0");
  if (region_m &&
      (region_m->isEmpty() || !region_m->min().allFinite() || !region_m->max().allFinite()))
    return fail("region_m must be a finite, non-empty box");
  return true;
}

ChangedScene apply_structural_changes(const Scene& before, const StructuralChangeConfig& config,
                                      const StreetNetwork* streets) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument(why);
  ChangedScene out{before, {}};
  Scene& scene = out.scene;
  Rng rng(hash_combine(config.seed, 0xC4A6));
  auto find = [&scene](const std::string& id) {
    return std::find_if(scene.objects.begin(), scene.objects.end(),
                        [&id](const SceneObject& o) { return o.id == id; });
  };
  auto remove = [&](std::vector<SceneObject>::iterator it) {
    out.changes.push_back({SceneChange::Kind::kRemoved, it->id, it->mesh, it->position_m,
                           it->position_m, it->yaw_rad});
    scene.objects.erase(it);
  };
  for (const std::string& id : config.remove_ids) {
    const auto it = find(id);
    if (it == scene.objects.end())
      throw std::invalid_argument("cannot remove object '" + id + "': no such object");
    remove(it);
  }
  for (const SceneObject& o : config.add_objects) {
    if (find(o.id) != scene.objects.end())
      throw std::invalid_argument("cannot add object '" + o.id + "': id exists");
    scene.object_mesh(o.mesh);  // throws for an unknown mesh
    scene.objects.push_back(o);
    out.changes.push_back(
        {SceneChange::Kind::kAdded, o.id, o.mesh, o.position_m, o.position_m, o.yaw_rad});
  }
  // Random changes pick among objects inside the region, in a seeded order; an object moves at
  // most once (a second move could bring it back).
  std::vector<std::string> moved;
  auto candidates = [&]() {
    std::vector<std::size_t> c;
    for (std::size_t i = 0; i < scene.objects.size(); ++i) {
      const SceneObject& o = scene.objects[i];
      if (inside(config.region_m, o.position_m) &&
          std::find(moved.begin(), moved.end(), o.id) == moved.end())
        c.push_back(i);
    }
    return c;
  };
  for (int k = 0; k < config.remove_count; ++k) {
    const auto c = candidates();
    if (c.empty()) throw std::invalid_argument("not enough objects in the region to remove");
    remove(scene.objects.begin() + static_cast<std::ptrdiff_t>(c[rng.below(c.size())]));
  }
  const auto off_road = [streets](const Eigen::Vector2f& p) {
    return !streets || !is_drivable(*streets, p, -1.0f);
  };
  for (int k = 0; k < config.move_count; ++k) {
    const auto c = candidates();
    if (c.empty()) throw std::invalid_argument("not enough objects in the region to move");
    SceneObject& o = scene.objects[c[rng.below(c.size())]];
    const Eigen::Vector2f dir(std::cos(o.yaw_rad), std::sin(o.yaw_rad));
    const float sign = rng.uniform() < 0.5 ? -1.0f : 1.0f;
    const Eigen::Vector2f to = o.position_m + sign * config.move_distance_m * dir;
    out.changes.push_back({SceneChange::Kind::kMoved, o.id, o.mesh, o.position_m, to, o.yaw_rad});
    o.position_m = to;
    moved.push_back(o.id);
  }
  const Eigen::AlignedBox2f area = config.region_m.value_or(scene.bounds_m);
  const std::string mesh = config.add_count > 0 ? obstacle_mesh(scene) : std::string();
  for (int k = 0, attempts = 0; k < config.add_count; ++attempts) {
    if (attempts > 10000)
      throw std::invalid_argument("no free ground left in the region for new obstacles");
    const Eigen::Vector2f p(static_cast<float>(rng.uniform(area.min().x(), area.max().x())),
                            static_cast<float>(rng.uniform(area.min().y(), area.max().y())));
    if (!off_road(p) || !clear_of_objects(scene, p, 4.0f)) continue;
    SceneObject o;
    o.id = "new_obstacle_" + std::to_string(k);
    o.mesh = mesh;
    o.position_m = p;
    o.yaw_rad = static_cast<float>(rng.uniform(0.0, 2.0 * M_PI));
    scene.objects.push_back(o);
    out.changes.push_back({SceneChange::Kind::kAdded, o.id, o.mesh, p, p, o.yaw_rad});
    ++k;
  }
  return out;
}

std::string changes_to_yaml(const std::vector<SceneChange>& changes,
                            const std::string& appearance_summary) {
  std::ostringstream y;
  y << "format: ugvreg-changes-1\n" << appearance_summary << "structural:\n";
  if (changes.empty()) y << "  []\n";
  char line[256];
  for (const SceneChange& c : changes) {
    std::snprintf(line, sizeof line,
                  "  - {kind: %s, id: %s, mesh: %s, from_m: [%.3f, %.3f], to_m: [%.3f, %.3f], "
                  "yaw_deg: %.2f}\n",
                  kind_name(c.kind), c.id.c_str(), c.mesh.c_str(), c.from_m.x(), c.from_m.y(),
                  c.to_m.x(), c.to_m.y(), c.yaw_rad * 180.0 / M_PI);
    y << line;
  }
  return y.str();
}

}  // namespace sim
