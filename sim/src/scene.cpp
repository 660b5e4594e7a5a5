#include "sim/scene.hpp"

#include <stdexcept>

namespace sim {

std::uint16_t Mesh::material_index(const Material& m) {
  for (std::size_t i = 0; i < materials.size(); ++i) {
    if (materials[i].name == m.name) return static_cast<std::uint16_t>(i);
  }
  materials.push_back(m);
  return static_cast<std::uint16_t>(materials.size() - 1);
}

void Mesh::append(const Mesh& other, const Eigen::Isometry3f& T_this_other) {
  const int base = static_cast<int>(vertices.size());
  vertices.reserve(vertices.size() + other.vertices.size());
  for (const Eigen::Vector3f& v : other.vertices) vertices.push_back(T_this_other * v);
  std::vector<std::uint16_t> remap(other.materials.size());
  for (std::size_t i = 0; i < other.materials.size(); ++i)
    remap[i] = material_index(other.materials[i]);
  triangles.reserve(triangles.size() + other.triangles.size());
  triangle_material.reserve(triangle_material.size() + other.triangles.size());
  for (std::size_t t = 0; t < other.triangles.size(); ++t) {
    triangles.push_back(other.triangles[t] + Eigen::Vector3i::Constant(base));
    triangle_material.push_back(remap[other.triangle_material[t]]);
  }
}

Eigen::Isometry3f SceneObject::T_world_object() const {
  Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
  T.linear() = Eigen::AngleAxisf(yaw_rad, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  T.translation() << position_m.x(), position_m.y(), 0.0f;
  return T;
}

Eigen::Isometry3f Scene::T_world_object(const SceneObject& o) const {
  if (terrain.flat()) return o.T_world_object();
  return terrain.frame_on_surface(o.position_m.cast<double>(), static_cast<double>(o.yaw_rad))
      .cast<float>();
}

const Mesh& Scene::object_mesh(const std::string& name) const {
  for (const auto& [key, mesh] : object_meshes) {
    if (key == name) return mesh;
  }
  throw std::out_of_range("scene has no object mesh named '" + name + "'");
}

namespace {

void append_flat(FlatScene& flat, const Mesh& mesh, const Eigen::Isometry3f& T_world_mesh,
                 std::uint16_t instance) {
  const int base = static_cast<int>(flat.vertices.size());
  for (const Eigen::Vector3f& v : mesh.vertices) flat.vertices.push_back(T_world_mesh * v);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Material& m = mesh.materials[mesh.triangle_material[t]];
    flat.triangles.push_back(mesh.triangles[t] + Eigen::Vector3i::Constant(base));
    flat.triangle_class.push_back(m.semantic_class);
    flat.triangle_albedo.push_back(m.albedo);
    flat.triangle_instance.push_back(instance);
  }
}

}  // namespace

FlatScene flatten(const Scene& scene) {
  FlatScene flat;
  flat.bounds_m = scene.bounds_m;
  append_flat(flat, scene.static_mesh, Eigen::Isometry3f::Identity(), 0);
  for (std::size_t k = 0; k < scene.objects.size(); ++k) {
    const SceneObject& o = scene.objects[k];
    append_flat(flat, scene.object_mesh(o.mesh), scene.T_world_object(o),
                static_cast<std::uint16_t>(k + 1));
  }
  return flat;
}

}  // namespace sim
