#pragma once
// The scene model: triangle meshes whose materials carry semantic classes, plus movable
// objects placed by a pose. Units are metres; the world frame is x east, y north, z up,
// with the ground at z = 0 unless the scene has a terrain (terrain.hpp). File format:
// docs/SCENES.md.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/semantic_class.hpp"
#include "sim/terrain.hpp"

namespace sim {

struct Material {
  std::string name;  // MTL name; its prefix selects the class
  SemanticClass semantic_class = SemanticClass::kUnlabeled;
  Eigen::Vector3f albedo{0.5f, 0.5f, 0.5f};  // MTL Kd, linear RGB in [0, 1]
};

// An indexed triangle mesh. Each triangle references one entry of `materials`.
struct Mesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;  // vertex indices, counter-clockwise seen from outside
  std::vector<std::uint16_t> triangle_material;  // index into materials, one per triangle
  std::vector<Material> materials;

  // Appends `other` transformed by T_this_other; materials with the same name are merged.
  void append(const Mesh& other,
              const Eigen::Isometry3f& T_this_other = Eigen::Isometry3f::Identity());
  std::uint16_t material_index(const Material& m);  // finds by name or adds
};

// A movable object (vehicle, container, barrier) instanced from a mesh in its own frame.
struct SceneObject {
  std::string id;                          // unique in the scene, e.g. "car_12"
  std::string mesh;                        // key into Scene::object_meshes
  Eigen::Vector2f position_m{0.0f, 0.0f};  // xy of the object frame's origin in the world
  float yaw_rad = 0.0f;                    // rotation about z
  Eigen::Isometry3f T_world_object() const;
};

struct Scene {
  Mesh static_mesh;                                         // ground, roads, buildings, vegetation
  std::vector<std::pair<std::string, Mesh>> object_meshes;  // named prototypes, object frame
  std::vector<SceneObject> objects;
  Eigen::AlignedBox2f bounds_m;  // the site's extent in xy
  Terrain terrain;               // objects stand on it (flat: z = 0)

  // Where object `o` stands: on flat terrain o.T_world_object(), else on the terrain's surface
  // under its position, tilted with it.
  Eigen::Isometry3f T_world_object(const SceneObject& o) const;
  const Mesh& object_mesh(const std::string& name) const;  // throws std::out_of_range
};

// The whole scene as world-frame triangles, with what raycasters and renderers need per
// triangle. Instance 0 is the static mesh; object k (in Scene::objects order) is k + 1.
struct FlatScene {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<SemanticClass> triangle_class;
  std::vector<Eigen::Vector3f> triangle_albedo;
  std::vector<std::uint16_t> triangle_instance;
  Eigen::AlignedBox2f bounds_m;
};
FlatScene flatten(const Scene& scene);

}  // namespace sim
