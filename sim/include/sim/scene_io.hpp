#pragma once
// Scene files: Wavefront OBJ + MTL meshes and the scene.yaml that places them
// (format "ugvreg-scene-1", docs/SCENES.md). Every function throws std::runtime_error whose
// message names the file and the problem; nothing is half-read or half-written.

#include <cstdint>
#include <filesystem>
#include <optional>

#include "sim/scene.hpp"
#include "sim/scene_generator.hpp"  // StreetNetwork

namespace sim {

// Limits of a scene (docs/SCENES.md "Limits"): a file beyond them is an error naming the file,
// the key and the limit, before anything large is allocated.
inline constexpr float kMaxSiteSize_m = 5000.0f;  // bounds_m: each side
inline constexpr float kMaxSiteCoordinate_m =
    10000.0f;  // |bounds_m values| (floats keep 1 mm there)
inline constexpr float kMaxOutsideSite_m =
    1000.0f;  // static vertices: within bounds_m grown by this, |z| <= this
inline constexpr float kMaxObjectExtent_m =
    100.0f;  // object-mesh vertices: |x|, |y|, |z| <= this (object frame)
inline constexpr float kMaxRoadWidth_m = 100.0f;        // streets.road_width_m
inline constexpr std::size_t kMaxSceneObjects = 65534;  // objects (16-bit instance ids, 0 = static)
inline constexpr std::size_t kMaxSceneTriangles = 50000000;  // static + every placed object
inline constexpr std::size_t kMaxSceneVertices = 50000000;
inline constexpr std::uintmax_t kMaxObjFileBytes = 2ull << 30;     // one .obj (2 GiB)
inline constexpr std::uintmax_t kMaxMtlFileBytes = 16ull << 20;    // one .mtl (16 MiB)
inline constexpr std::uintmax_t kMaxSceneYamlBytes = 64ull << 20;  // scene.yaml (64 MiB)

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
// The site's bounds_m (scene.yaml validated like load_streets, meshes not read).
Eigen::AlignedBox2f load_scene_bounds(const std::filesystem::path& scene_yaml);

// Writes dir/scene.yaml, dir/static.obj and dir/objects/<mesh name>.obj (+ .mtl files).
// Atomic: everything is written into a temporary sibling folder that replaces `dir` at the end,
// so a failure leaves `dir` as it was. Object ids and mesh names must be non-empty and use only
// [A-Za-z0-9_.-].
void save_scene(const Scene& scene, const StreetNetwork* streets, const std::filesystem::path& dir);

}  // namespace sim
