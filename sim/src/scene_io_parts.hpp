#pragma once
// Internal to the scene files (scene_io.hpp): the helpers the OBJ files (obj_io.cpp), the
// scene.yaml (scene_yaml.cpp) and the scene folder (scene_io.cpp) share, and the parsed
// scene.yaml that scene_yaml.cpp hands to scene_io.cpp.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "sim/scene_io.hpp"
#include "ugvreg/constants.hpp"

namespace sim::io {
namespace fs = std::filesystem;

inline constexpr const char* kFormat = "ugvreg-scene-1";

[[noreturn]] inline void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

inline std::string mib(std::uintmax_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

// A regular file of at most `max_bytes`, else an error naming it.
inline void check_input_file(const fs::path& file, std::uintmax_t max_bytes) {
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (ec || !fs::exists(status)) fail(file, "no such file");
  if (!fs::is_regular_file(status)) fail(file, "is not a regular file");
  const std::uintmax_t bytes = fs::file_size(file, ec);
  if (ec) fail(file, "cannot read its size: " + ec.message());
  if (bytes > max_bytes)
    fail(file, "is " + std::to_string(bytes) + " bytes, more than the limit of " + mib(max_bytes));
}

// ---------------------------------------------------------------------------------------------
// Text writing

inline std::string fixed4(double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4f", value);
  std::string s(buf);
  if (s == "-0.0000") s = "0.0000";
  return s;
}

inline bool is_safe_name(const std::string& name) {
  if (name.empty()) return false;
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.';
    if (!ok) return false;
  }
  return true;
}

inline void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(file, "cannot create file");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) fail(file, "write failed");
}

inline Eigen::AlignedBox2f grown(const Eigen::AlignedBox2f& b, float margin) {
  return Eigen::AlignedBox2f(b.min() - Eigen::Vector2f::Constant(margin),
                             b.max() + Eigen::Vector2f::Constant(margin));
}

// The limits of bounds_m (scene_io.hpp), or "" when it keeps them.
inline std::string bounds_problem(double xmin, double ymin, double xmax, double ymax) {
  for (const double v : {xmin, ymin, xmax, ymax}) {
    if (!(std::abs(v) <= kMaxSiteCoordinate_m)) {
      return "values must be within +-" + std::to_string(static_cast<int>(kMaxSiteCoordinate_m)) +
             " m (put the site near the origin; docs/INTEROP.md georeferences it)";
    }
  }
  if (xmax - xmin > kMaxSiteSize_m || ymax - ymin > kMaxSiteSize_m) {
    return "the site is " + std::to_string(xmax - xmin) + " m x " + std::to_string(ymax - ymin) +
           " m, more than the limit of " + std::to_string(static_cast<int>(kMaxSiteSize_m)) +
           " m a side";
  }
  return "";
}

// ---------------------------------------------------------------------------------------------
// scene.yaml (scene_yaml.cpp)

// The whole file's structure, checked before any mesh is read.
struct SceneYaml {
  Eigen::AlignedBox2f bounds_m;
  std::vector<std::string> static_files;
  std::vector<std::pair<std::string, std::string>> object_meshes;  // name, file
  std::vector<SceneObject> objects;
  std::optional<StreetNetwork> streets;
  Terrain terrain;
};

// Reads and checks scene.yaml's structure; no mesh is read.
SceneYaml read_scene_yaml(const fs::path& file);
// scene.yaml's text for `scene` whose object meshes are in `mesh_files` (relative paths, in
// scene.object_meshes' order).
std::string scene_yaml_text(const Scene& scene, const StreetNetwork* streets,
                            const std::vector<std::string>& mesh_files, const fs::path& file);

}  // namespace sim::io
