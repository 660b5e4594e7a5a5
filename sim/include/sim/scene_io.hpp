#pragma once
// Scene files: Wavefront OBJ + MTL meshes and the scene.yaml that places them
// (format "ugvreg-scene-1", docs/SCENES.md). Every function throws std::runtime_error whose
// message names the file and the problem; nothing is half-read or half-written.

#include <filesystem>
#include <optional>

#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"  // StreetNetwork

namespace sim {

// Reads a triangulated mesh; the .mtl is looked up beside the .obj. Every material's name must
// select a class (class_from_material_name); Kd becomes the albedo. Materials keep the .mtl's
// order. Normals and texture coordinates are ignored.
Mesh load_obj(const std::filesystem::path& obj);

// Writes `obj` and, beside it, the .mtl of the same stem. Fixed-point text with 4 decimals
// (0.1 mm), so equal meshes give byte-identical files.
void write_obj(const Mesh& mesh, const std::filesystem::path& obj);

// Reads scene.yaml and the OBJ files it names (relative to the yaml's folder).
Scene load_scene(const std::filesystem::path& scene_yaml);
// The optional `streets:` section of scene.yaml (validated like load_scene, meshes not read).
std::optional<StreetNetwork> load_streets(const std::filesystem::path& scene_yaml);

// Writes dir/scene.yaml, dir/static.obj and dir/objects/<mesh name>.obj (+ .mtl files).
// Atomic: everything is written into a temporary sibling folder that replaces `dir` at the end,
// so a failure leaves `dir` as it was. Object ids and mesh names must be non-empty and use only
// [A-Za-z0-9_.-].
void save_scene(const Scene& scene, const StreetNetwork* streets, const std::filesystem::path& dir);

}  // namespace sim
