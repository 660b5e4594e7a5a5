// A scene folder (scene_io.hpp): load_scene reads scene.yaml (scene_yaml.cpp) and the OBJ files
// it names (obj_io.cpp), within the scene's limits; save_scene writes them atomically.

#include "sim/scene_io.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <set>
#include <stdexcept>
#include <string>

#include "scene_io_parts.hpp"

namespace sim {
namespace fs = std::filesystem;
namespace {

using namespace io;

void check_savable(const Scene& scene, const StreetNetwork* streets, const fs::path& dir) {
  if (scene.bounds_m.isEmpty() || !scene.bounds_m.min().allFinite() ||
      !scene.bounds_m.max().allFinite()) {
    fail(dir, "scene bounds are empty or not finite");
  }
  // What load_scene would refuse is not written.
  const Eigen::Vector2f lo = scene.bounds_m.min(), hi = scene.bounds_m.max();
  const std::string problem = bounds_problem(lo.x(), lo.y(), hi.x(), hi.y());
  if (!problem.empty()) fail(dir, "scene bounds: " + problem);
  if (scene.objects.size() > kMaxSceneObjects)
    fail(dir, "more than " + std::to_string(kMaxSceneObjects) + " objects");
  std::set<std::string> names, ids;
  for (const auto& [name, mesh] : scene.object_meshes) {
    if (!is_safe_name(name))
      fail(dir, "object mesh name '" + name + "' must use only [A-Za-z0-9_.-]");
    if (!names.insert(name).second) fail(dir, "duplicate object mesh name '" + name + "'");
  }
  for (const SceneObject& o : scene.objects) {
    if (!is_safe_name(o.id)) fail(dir, "object id '" + o.id + "' must use only [A-Za-z0-9_.-]");
    if (!ids.insert(o.id).second) fail(dir, "duplicate object id '" + o.id + "'");
    if (!names.count(o.mesh)) fail(dir, "object '" + o.id + "' uses unknown mesh '" + o.mesh + "'");
    if (!o.position_m.allFinite() || !std::isfinite(o.yaw_rad))
      fail(dir, "object '" + o.id + "' has a non-finite pose");
    if (!scene.bounds_m.contains(o.position_m))
      fail(dir, "object '" + o.id + "' lies outside the scene bounds");
  }
  if (streets == nullptr) return;
  if (!(streets->road_width_m > 0.0f && streets->road_width_m <= kMaxRoadWidth_m)) {
    fail(dir, "street road width must be in (0, " +
                  std::to_string(static_cast<int>(kMaxRoadWidth_m)) + "]");
  }
  const int n = static_cast<int>(streets->nodes_m.size());
  for (const Eigen::Vector2f& p : streets->nodes_m) {
    if (!p.allFinite()) fail(dir, "street node is not finite");
    if (!grown(scene.bounds_m, kMaxOutsideSite_m).contains(p))
      fail(dir, "a street node lies far outside the scene bounds");
  }
  for (const auto& [a, b] : streets->edges) {
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
      fail(dir, "street edge has invalid node indices");
    if (!((streets->nodes_m[static_cast<std::size_t>(a)] -
           streets->nodes_m[static_cast<std::size_t>(b)])
              .norm() >= 0.01f)) {
      fail(dir, "street edge " + std::to_string(a) + "-" + std::to_string(b) +
                    " joins nodes less than 1 cm apart");
    }
  }
}

void write_scene_files(const Scene& scene, const StreetNetwork* streets, const fs::path& dir) {
  write_obj(scene.static_mesh, dir / "static.obj");
  std::vector<std::string> mesh_files;
  if (!scene.object_meshes.empty()) fs::create_directory(dir / "objects");
  for (const auto& [name, mesh] : scene.object_meshes) {
    mesh_files.push_back("objects/" + name + ".obj");
    write_obj(mesh, dir / mesh_files.back());
  }
  write_text(dir / "scene.yaml", scene_yaml_text(scene, streets, mesh_files, dir / "scene.yaml"));
}

fs::path unique_sibling(const fs::path& dir, const char* what) {
  static std::atomic<unsigned> counter{0};
  return dir.parent_path() / ("." + dir.filename().string() + "." + what + "-" +
                              std::to_string(::getpid()) + "-" + std::to_string(counter++));
}

// Replaces `dir` by the finished `tmp`; on failure `dir` is left as it was.
void replace_dir(const fs::path& tmp, const fs::path& dir) {
  if (!fs::exists(dir)) {
    fs::rename(tmp, dir);
    return;
  }
  const fs::path old = unique_sibling(dir, "old");
  fs::rename(dir, old);
  try {
    fs::rename(tmp, dir);
  } catch (...) {
    fs::rename(old, dir);
    throw;
  }
  fs::remove_all(old);
}

// load_obj with the yaml file and key that named the OBJ in front of its message.
Mesh load_obj_for(const fs::path& scene_yaml, const std::string& key, const fs::path& obj) {
  try {
    return load_obj(obj);
  } catch (const std::runtime_error& e) {
    fail(scene_yaml, "'" + key + "': " + e.what());
  }
}

// Every vertex inside `box` (x, y, z), else an error naming the yaml key, the OBJ and the vertex.
void check_vertices_inside(const fs::path& scene_yaml, const std::string& key, const fs::path& obj,
                           const std::vector<Eigen::Vector3f>& vertices, std::size_t first,
                           const Eigen::AlignedBox3f& box, const std::string& limit) {
  for (std::size_t i = first; i < vertices.size(); ++i) {
    const Eigen::Vector3f& v = vertices[i];
    if (box.contains(v)) continue;
    char text[160];
    std::snprintf(text, sizeof text, "vertex %zu (%g, %g, %g)", i - first + 1, v.x(), v.y(), v.z());
    fail(scene_yaml, "'" + key + "': " + obj.string() + ": " + text + " lies " + limit);
  }
}

std::string metres(float m) { return std::to_string(static_cast<int>(m)) + " m"; }

}  // namespace

Scene load_scene(const fs::path& scene_yaml) {
  const SceneYaml parsed = read_scene_yaml(scene_yaml);
  const fs::path base = scene_yaml.parent_path();
  Scene scene;
  scene.bounds_m = parsed.bounds_m;
  scene.terrain = parsed.terrain;
  // Static geometry may reach a little beyond the site, never far (the renderers grid the whole
  // extent); objects are small; and the whole, once every object is placed, stays countable.
  const Eigen::Vector2f margin = Eigen::Vector2f::Constant(kMaxOutsideSite_m);
  const Eigen::AlignedBox3f static_box(
      Eigen::Vector3f(parsed.bounds_m.min().x() - margin.x(),
                      parsed.bounds_m.min().y() - margin.y(), -kMaxOutsideSite_m),
      Eigen::Vector3f(parsed.bounds_m.max().x() + margin.x(),
                      parsed.bounds_m.max().y() + margin.y(), kMaxOutsideSite_m));
  const Eigen::AlignedBox3f object_box(Eigen::Vector3f::Constant(-kMaxObjectExtent_m),
                                       Eigen::Vector3f::Constant(kMaxObjectExtent_m));
  for (std::size_t i = 0; i < parsed.static_files.size(); ++i) {
    const std::string key = "static[" + std::to_string(i) + "]";
    const fs::path obj = base / parsed.static_files[i];
    Mesh mesh = load_obj_for(scene_yaml, key, obj);
    check_vertices_inside(scene_yaml, key, obj, mesh.vertices, 0, static_box,
                          "more than " + metres(kMaxOutsideSite_m) +
                              " outside bounds_m (or |z| > " + metres(kMaxOutsideSite_m) + ")");
    if (scene.static_mesh.triangles.size() + mesh.triangles.size() > kMaxSceneTriangles ||
        scene.static_mesh.vertices.size() + mesh.vertices.size() > kMaxSceneVertices) {
      fail(scene_yaml, "'" + key + "': the static meshes have more than the limit of " +
                           std::to_string(kMaxSceneTriangles) + " triangles or " +
                           std::to_string(kMaxSceneVertices) + " vertices");
    }
    scene.static_mesh.append(mesh);
  }
  if (scene.static_mesh.materials.size() > 65535)
    fail(scene_yaml, "static meshes use more than 65535 materials");
  for (const auto& [name, file] : parsed.object_meshes) {
    const std::string key = "object_meshes." + name;
    Mesh mesh = load_obj_for(scene_yaml, key, base / file);
    check_vertices_inside(scene_yaml, key, base / file, mesh.vertices, 0, object_box,
                          "more than " + metres(kMaxObjectExtent_m) + " from the object's origin");
    scene.object_meshes.emplace_back(name, std::move(mesh));
  }
  // The flattened scene: static + one copy of its mesh per object.
  std::size_t triangles = scene.static_mesh.triangles.size(),
              vertices = scene.static_mesh.vertices.size();
  for (const SceneObject& o : parsed.objects) {
    const Mesh& m = scene.object_mesh(o.mesh);
    triangles += m.triangles.size();
    vertices += m.vertices.size();
    if (triangles > kMaxSceneTriangles || vertices > kMaxSceneVertices) {
      fail(scene_yaml, "'objects': with every object placed the scene has more than the limit of " +
                           std::to_string(kMaxSceneTriangles) + " triangles or " +
                           std::to_string(kMaxSceneVertices) + " vertices");
    }
  }
  scene.objects = parsed.objects;
  return scene;
}

std::optional<StreetNetwork> load_streets(const fs::path& scene_yaml) {
  return read_scene_yaml(scene_yaml).streets;
}

Eigen::AlignedBox2f load_scene_bounds(const fs::path& scene_yaml) {
  return read_scene_yaml(scene_yaml).bounds_m;
}

void save_scene(const Scene& scene, const StreetNetwork* streets, const fs::path& dir_in) {
  fs::path dir = fs::absolute(dir_in).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();
  check_savable(scene, streets, dir);
  try {
    fs::create_directories(dir.parent_path());
    const fs::path tmp = unique_sibling(dir, "tmp");
    fs::remove_all(tmp);
    fs::create_directory(tmp);
    try {
      write_scene_files(scene, streets, tmp);
      replace_dir(tmp, dir);
    } catch (...) {
      std::error_code ignored;
      fs::remove_all(tmp, ignored);
      throw;
    }
  } catch (const fs::filesystem_error& e) {
    fail(dir, std::string("cannot write scene: ") + e.what());
  }
}

}  // namespace sim
