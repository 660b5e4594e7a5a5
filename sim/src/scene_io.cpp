#include "sim/scene_io.hpp"

#include <tiny_obj_loader.h>
#include <unistd.h>
#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

namespace sim {
namespace fs = std::filesystem;
namespace {

constexpr const char* kFormat = "ugvreg-scene-1";
constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

// tinyobjloader's multi-line messages as one line.
std::string one_line(std::string text) {
  for (char& ch : text) ch = ch == '\n' ? ';' : ch;
  while (!text.empty() && (text.back() == ';' || text.back() == ' ' || text.back() == '.'))
    text.pop_back();
  return text;
}

// ---------------------------------------------------------------------------------------------
// OBJ reading

constexpr std::size_t kMaxFaceVertices =
    256;  // a polygon's corners (tinyobjloader triangulates it)

std::string mib(std::uintmax_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

// A regular file of at most `max_bytes`, else an error naming it.
void check_input_file(const fs::path& file, std::uintmax_t max_bytes) {
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (ec || !fs::exists(status)) fail(file, "no such file");
  if (!fs::is_regular_file(status)) fail(file, "is not a regular file");
  const std::uintmax_t bytes = fs::file_size(file, ec);
  if (ec) fail(file, "cannot read its size: " + ec.message());
  if (bytes > max_bytes)
    fail(file, "is " + std::to_string(bytes) + " bytes, more than the limit of " + mib(max_bytes));
}

// What tinyobjloader does not check, line by line: it reads unparsable numbers as 0 and has no
// NaN (every `v` line is checked here), triangulates polygons of any size (at most
// kMaxFaceVertices corners), and reads .mtl files of any size (at most kMaxMtlFileBytes).
void check_obj_lines(const fs::path& obj) {
  std::ifstream in(obj, std::ios::binary);
  if (!in) fail(obj, "cannot open file");
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    const auto starts = [&line](const char* word) {
      const std::size_t n = std::char_traits<char>::length(word);
      return line.size() > n && line.compare(0, n, word) == 0 &&
             (line[n] == ' ' || line[n] == '\t');
    };
    if (starts("f")) {
      std::istringstream tokens(line.substr(2));
      std::size_t corners = 0;
      for (std::string token; tokens >> token && token[0] != '#';) ++corners;
      if (corners > kMaxFaceVertices) {
        fail(obj, "line " + std::to_string(line_no) + ": a face has " + std::to_string(corners) +
                      " corners, more than " + std::to_string(kMaxFaceVertices));
      }
      continue;
    }
    if (starts("mtllib")) {
      std::istringstream tokens(line.substr(7));
      for (std::string name; tokens >> name && name[0] != '#';) {
        const fs::path mtl = obj.parent_path() / name;
        std::error_code ec;
        if (fs::is_regular_file(mtl, ec) && fs::file_size(mtl, ec) > kMaxMtlFileBytes) {
          fail(mtl, "is more than the limit of " + mib(kMaxMtlFileBytes) + " (named by " +
                        obj.string() + " line " + std::to_string(line_no) + ")");
        }
      }
      continue;
    }
    if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
    std::istringstream tokens(line.substr(2));
    std::string token;
    int count = 0;
    for (; tokens >> token && count < 3; ++count) {
      char* end = nullptr;
      const double value = std::strtod(token.c_str(), &end);
      if (end != token.c_str() + token.size() || !std::isfinite(value)) {
        fail(obj, "line " + std::to_string(line_no) + ": vertex coordinate '" + token +
                      "' is not a finite number");
      }
    }
    if (count < 3) fail(obj, "line " + std::to_string(line_no) + ": vertex needs 3 coordinates");
  }
}

Material convert_material(const fs::path& obj, const tinyobj::material_t& m) {
  const std::optional<SemanticClass> c = class_from_material_name(m.name);
  if (!c) fail(obj, "material '" + m.name + "' has no semantic class (see docs/SCENES.md)");
  Material out;
  out.name = m.name;
  out.semantic_class = *c;
  out.albedo = Eigen::Vector3f(m.diffuse[0], m.diffuse[1], m.diffuse[2]);
  if (!out.albedo.allFinite() || out.albedo.minCoeff() < 0.0f || out.albedo.maxCoeff() > 1.0f) {
    fail(obj, "material '" + m.name + "': Kd must be three numbers in [0, 1]");
  }
  return out;
}

void append_shape_triangles(const fs::path& obj, const tinyobj::shape_t& shape,
                            std::size_t num_vertices, std::size_t num_materials, Mesh& mesh) {
  const tinyobj::mesh_t& m = shape.mesh;
  std::size_t offset = 0;
  for (std::size_t f = 0; f < m.num_face_vertices.size(); ++f) {
    if (m.num_face_vertices[f] != 3)
      fail(obj, "shape '" + shape.name + "': face is not a triangle");
    Eigen::Vector3i tri;
    for (int k = 0; k < 3; ++k) {
      const int v = m.indices[offset + static_cast<std::size_t>(k)].vertex_index;
      if (v < 0 || static_cast<std::size_t>(v) >= num_vertices) {
        fail(obj, "shape '" + shape.name + "': face index out of range");
      }
      tri[k] = v;
    }
    offset += 3;
    const int material = m.material_ids[f];
    if (material < 0 || static_cast<std::size_t>(material) >= num_materials) {
      fail(obj, "shape '" + shape.name + "': face without a material (usemtl missing or unknown)");
    }
    mesh.triangles.push_back(tri);
    mesh.triangle_material.push_back(static_cast<std::uint16_t>(material));
  }
}

// ---------------------------------------------------------------------------------------------
// Text writing

std::string fixed4(double value) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.4f", value);
  std::string s(buf);
  if (s == "-0.0000") s = "0.0000";
  return s;
}

bool is_safe_name(const std::string& name) {
  if (name.empty()) return false;
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.';
    if (!ok) return false;
  }
  return true;
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(file, "cannot create file");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) fail(file, "write failed");
}

std::string mtl_text(const Mesh& mesh, const fs::path& obj) {
  std::string text =
      "# ugvreg materials: name prefix = semantic class, Kd = albedo (docs/SCENES.md)\n";
  for (const Material& m : mesh.materials) {
    if (!is_safe_name(m.name))
      fail(obj, "material name '" + m.name + "' must use only [A-Za-z0-9_.-]");
    if (!m.albedo.allFinite()) fail(obj, "material '" + m.name + "' has a non-finite albedo");
    text += "newmtl " + m.name + "\nKd " + fixed4(m.albedo.x()) + " " + fixed4(m.albedo.y()) + " " +
            fixed4(m.albedo.z()) + "\n";
  }
  return text;
}

std::string obj_text(const Mesh& mesh, const fs::path& obj) {
  std::string text = "# ugvreg mesh: " + std::to_string(mesh.vertices.size()) + " vertices, " +
                     std::to_string(mesh.triangles.size()) + " triangles\n";
  text += "mtllib " + obj.stem().string() + ".mtl\n";
  char buf[128];
  for (const Eigen::Vector3f& v : mesh.vertices) {
    if (!v.allFinite()) fail(obj, "mesh has a non-finite vertex");
    text += "v " + fixed4(v.x()) + " " + fixed4(v.y()) + " " + fixed4(v.z()) + "\n";
  }
  int current = -1;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const int material = mesh.triangle_material[t];
    if (material >= static_cast<int>(mesh.materials.size()))
      fail(obj, "triangle material out of range");
    if (material != current)
      text += "usemtl " + mesh.materials[static_cast<std::size_t>(material)].name + "\n";
    current = material;
    const Eigen::Vector3i& tri = mesh.triangles[t];
    if (tri.minCoeff() < 0 || tri.maxCoeff() >= static_cast<int>(mesh.vertices.size())) {
      fail(obj, "triangle index out of range");
    }
    std::snprintf(buf, sizeof(buf), "f %d %d %d\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    text += buf;
  }
  return text;
}

// ---------------------------------------------------------------------------------------------
// scene.yaml reading

struct YamlContext {
  fs::path file;
  [[noreturn]] void fail_at(const YAML::Node& node, const std::string& key,
                            const std::string& problem) const {
    std::string where;
    if (node.IsDefined() && node.Mark().line >= 0)
      where = " (line " + std::to_string(node.Mark().line + 1) + ")";
    fail(file, "'" + key + "': " + problem + where);
  }
  // Every key a plain string, known and given once (yaml-cpp keeps the first of duplicates
  // silently), every required key present.
  void check_keys(const YAML::Node& map, const std::string& key,
                  const std::set<std::string>& allowed,
                  const std::set<std::string>& required) const {
    if (!map.IsMap()) fail_at(map, key.empty() ? "(top level)" : key, "must be a map");
    std::set<std::string> seen;
    for (const auto& kv : map) {
      if (!kv.first.IsScalar())
        fail_at(kv.first, key.empty() ? "(top level)" : key, "has a key that is not a string");
      const std::string name = kv.first.Scalar();
      const std::string full = key.empty() ? name : key + "." + name;  // key "" = top level
      if (!allowed.count(name)) fail_at(kv.first, full, "unknown key");
      if (!seen.insert(name).second) fail_at(kv.first, full, "duplicate key");
    }
    for (const std::string& name : required) {
      if (!seen.count(name)) fail_at(map, key.empty() ? name : key + "." + name, "missing");
    }
  }
  double number(const YAML::Node& node, const std::string& key) const {
    double value = 0.0;
    if (!node.IsScalar() || !YAML::convert<double>::decode(node, value))
      fail_at(node, key, "must be a number");
    if (!std::isfinite(value)) fail_at(node, key, "must be finite");
    return value;
  }
  int integer(const YAML::Node& node, const std::string& key) const {
    int value = 0;
    if (!node.IsScalar() || !YAML::convert<int>::decode(node, value))
      fail_at(node, key, "must be an integer");
    return value;
  }
  std::string string(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar() || node.Scalar().empty()) fail_at(node, key, "must be a non-empty string");
    return node.Scalar();
  }
  std::vector<double> numbers(const YAML::Node& node, const std::string& key, std::size_t n) const {
    if (!node.IsSequence() || node.size() != n)
      fail_at(node, key, "must be a list of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i)
      out.push_back(number(node[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
};

YAML::Node parse_yaml(const fs::path& file) {
  check_input_file(file, kMaxSceneYamlBytes);
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::DeepRecursion& e) {  // its own message says "bad file"
    fail(file, "YAML error: nested too deeply (" + std::to_string(e.depth()) + " levels, line " +
                   std::to_string(e.mark.line + 1) + ")");
  } catch (const YAML::Exception& e) {
    fail(file, std::string("YAML error: ") + e.what());
  }
}

std::string xy(double x, double y) {
  char text[96];
  std::snprintf(text, sizeof text, "(%g, %g)", x, y);
  return text;
}

std::string box_text(const Eigen::AlignedBox2f& b) {
  char text[160];
  std::snprintf(text, sizeof text, "[%g, %g] x [%g, %g]", b.min().x(), b.max().x(), b.min().y(),
                b.max().y());
  return text;
}

Eigen::AlignedBox2f grown(const Eigen::AlignedBox2f& b, float margin) {
  return Eigen::AlignedBox2f(b.min() - Eigen::Vector2f::Constant(margin),
                             b.max() + Eigen::Vector2f::Constant(margin));
}

// The limits of bounds_m (scene_io.hpp), or "" when it keeps them.
std::string bounds_problem(double xmin, double ymin, double xmax, double ymax) {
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

Eigen::AlignedBox2f read_bounds(const YamlContext& ctx, const YAML::Node& node) {
  const std::vector<double> b = ctx.numbers(node, "bounds_m", 4);
  if (!(b[0] < b[2] && b[1] < b[3]))
    ctx.fail_at(node, "bounds_m", "needs xmin < xmax and ymin < ymax");
  const std::string problem = bounds_problem(b[0], b[1], b[2], b[3]);
  if (!problem.empty()) ctx.fail_at(node, "bounds_m", problem);
  return Eigen::AlignedBox2f(Eigen::Vector2f(static_cast<float>(b[0]), static_cast<float>(b[1])),
                             Eigen::Vector2f(static_cast<float>(b[2]), static_cast<float>(b[3])));
}

std::vector<std::string> read_static(const YamlContext& ctx, const YAML::Node& node) {
  if (!node.IsSequence() || node.size() == 0)
    ctx.fail_at(node, "static", "must be a non-empty list of .obj files");
  std::vector<std::string> files;
  for (std::size_t i = 0; i < node.size(); ++i)
    files.push_back(ctx.string(node[i], "static[" + std::to_string(i) + "]"));
  return files;
}

std::vector<std::pair<std::string, std::string>> read_object_meshes(const YamlContext& ctx,
                                                                    const YAML::Node& node) {
  std::vector<std::pair<std::string, std::string>> meshes;
  if (!node.IsDefined()) return meshes;
  if (!node.IsMap()) ctx.fail_at(node, "object_meshes", "must be a map of name: file.obj");
  std::set<std::string> names;
  for (const auto& kv : node) {
    const std::string name = ctx.string(kv.first, "object_meshes");
    if (!names.insert(name).second)
      ctx.fail_at(kv.first, "object_meshes." + name, "duplicate mesh name");
    meshes.emplace_back(name, ctx.string(kv.second, "object_meshes." + name));
  }
  return meshes;
}

std::vector<SceneObject> read_objects(const YamlContext& ctx, const YAML::Node& node,
                                      const std::set<std::string>& mesh_names,
                                      const Eigen::AlignedBox2f& bounds) {
  std::vector<SceneObject> objects;
  if (!node.IsDefined()) return objects;
  if (!node.IsSequence()) ctx.fail_at(node, "objects", "must be a list");
  // Instance numbers are 16-bit (FlatScene::triangle_instance), 0 being the static mesh.
  if (node.size() > kMaxSceneObjects)
    ctx.fail_at(node, "objects", "more than " + std::to_string(kMaxSceneObjects) + " objects");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string key = "objects[" + std::to_string(i) + "]";
    const YAML::Node o = node[i];
    ctx.check_keys(o, key, {"id", "mesh", "position_m", "yaw_deg"},
                   {"id", "mesh", "position_m", "yaw_deg"});
    SceneObject obj;
    obj.id = ctx.string(o["id"], key + ".id");
    if (!ids.insert(obj.id).second)
      ctx.fail_at(o["id"], key + ".id", "duplicate object id '" + obj.id + "'");
    obj.mesh = ctx.string(o["mesh"], key + ".mesh");
    if (!mesh_names.count(obj.mesh))
      ctx.fail_at(o["mesh"], key + ".mesh", "unknown mesh '" + obj.mesh + "'");
    const std::vector<double> p = ctx.numbers(o["position_m"], key + ".position_m", 2);
    obj.position_m = Eigen::Vector2f(static_cast<float>(p[0]), static_cast<float>(p[1]));
    if (!bounds.contains(obj.position_m)) {
      ctx.fail_at(o["position_m"], key + ".position_m",
                  xy(p[0], p[1]) + " lies outside bounds_m " + box_text(bounds));
    }
    obj.yaw_rad = static_cast<float>(ctx.number(o["yaw_deg"], key + ".yaw_deg") * kPi / 180.0);
    objects.push_back(obj);
  }
  return objects;
}

StreetNetwork read_streets(const YamlContext& ctx, const YAML::Node& node,
                           const Eigen::AlignedBox2f& bounds) {
  ctx.check_keys(node, "streets", {"road_width_m", "nodes_m", "edges", "edge_width_m"},
                 {"road_width_m", "nodes_m", "edges"});
  StreetNetwork streets;
  const double road_width_m = ctx.number(node["road_width_m"], "streets.road_width_m");
  if (!(road_width_m > 0.0 && road_width_m <= kMaxRoadWidth_m)) {
    ctx.fail_at(node["road_width_m"], "streets.road_width_m",
                "must be in (0, " + std::to_string(static_cast<int>(kMaxRoadWidth_m)) + "]");
  }
  streets.road_width_m = static_cast<float>(road_width_m);
  const YAML::Node nodes = node["nodes_m"];
  if (!nodes.IsSequence()) ctx.fail_at(nodes, "streets.nodes_m", "must be a list of [x, y]");
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const std::string key = "streets.nodes_m[" + std::to_string(i) + "]";
    const std::vector<double> p = ctx.numbers(nodes[i], key, 2);
    streets.nodes_m.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]));
    if (!grown(bounds, kMaxOutsideSite_m).contains(streets.nodes_m.back())) {
      ctx.fail_at(nodes[i], key,
                  xy(p[0], p[1]) + " lies more than " +
                      std::to_string(static_cast<int>(kMaxOutsideSite_m)) + " m outside bounds_m " +
                      box_text(bounds));
    }
  }
  const YAML::Node edges = node["edges"];
  if (!edges.IsSequence()) ctx.fail_at(edges, "streets.edges", "must be a list of [i, j]");
  const int n = static_cast<int>(streets.nodes_m.size());
  for (std::size_t i = 0; i < edges.size(); ++i) {
    const std::string key = "streets.edges[" + std::to_string(i) + "]";
    if (!edges[i].IsSequence() || edges[i].size() != 2)
      ctx.fail_at(edges[i], key, "must be [i, j]");
    const int a = ctx.integer(edges[i][0], key);
    const int b = ctx.integer(edges[i][1], key);
    if (a < 0 || b < 0 || a >= n || b >= n || a == b)
      ctx.fail_at(edges[i], key, "needs two different node indices");
    if (!((streets.nodes_m[static_cast<std::size_t>(a)] -
           streets.nodes_m[static_cast<std::size_t>(b)])
              .norm() >= 0.01f)) {
      ctx.fail_at(edges[i], key, "joins two nodes less than 1 cm apart");
    }
    streets.edges.emplace_back(a, b);
  }
  if (node["edge_width_m"].IsDefined()) {
    const std::vector<double> w =
        ctx.numbers(node["edge_width_m"], "streets.edge_width_m", streets.edges.size());
    for (const double v : w) {
      if (!(v > 0.0 && v <= kMaxRoadWidth_m)) {
        ctx.fail_at(node["edge_width_m"], "streets.edge_width_m",
                    "every width must be in (0, " +
                        std::to_string(static_cast<int>(kMaxRoadWidth_m)) + " m]");
      }
      streets.edge_width_m.push_back(static_cast<float>(v));
    }
  }
  return streets;
}

// The whole file's structure, checked before any mesh is read.
struct SceneYaml {
  Eigen::AlignedBox2f bounds_m;
  std::vector<std::string> static_files;
  std::vector<std::pair<std::string, std::string>> object_meshes;  // name, file
  std::vector<SceneObject> objects;
  std::optional<StreetNetwork> streets;
  Terrain terrain;
};

// terrain: a list of [amplitude_m, kx_per_m, ky_per_m, phase_rad] waves (terrain.hpp).
Terrain read_terrain(const YamlContext& ctx, const YAML::Node& node) {
  if (!node.IsSequence())
    ctx.fail_at(node, "terrain", "must be a list of [amplitude_m, kx_per_m, ky_per_m, phase_rad]");
  if (node.size() > 64) ctx.fail_at(node, "terrain", "has more than the limit of 64 waves");
  Terrain t;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const std::string key = "terrain[" + std::to_string(i) + "]";
    const std::vector<double> v = ctx.numbers(node[i], key, 4);
    if (!(std::abs(v[0]) <= 100.0 && std::abs(v[1]) <= 10.0 && std::abs(v[2]) <= 10.0 &&
          std::abs(v[3]) <= 1000.0)) {
      ctx.fail_at(node[i], key,
                  "out of range (|amplitude_m| <= 100, |k| <= 10 per m, |phase_rad| <= 1000)");
    }
    t.waves.push_back({v[0], Eigen::Vector2d(v[1], v[2]), v[3]});
  }
  return t;
}

SceneYaml read_scene_yaml(const fs::path& file) {
  const YamlContext ctx{file};
  const YAML::Node root = parse_yaml(file);
  ctx.check_keys(root, "",
                 {"format", "bounds_m", "static", "object_meshes", "objects", "streets", "terrain"},
                 {"format", "bounds_m", "static"});
  if (ctx.string(root["format"], "format") != kFormat) {
    ctx.fail_at(root["format"], "format", std::string("must be ") + kFormat);
  }
  SceneYaml out;
  out.bounds_m = read_bounds(ctx, root["bounds_m"]);
  out.static_files = read_static(ctx, root["static"]);
  out.object_meshes = read_object_meshes(ctx, root["object_meshes"]);
  std::set<std::string> names;
  for (const auto& [name, path] : out.object_meshes) names.insert(name);
  out.objects = read_objects(ctx, root["objects"], names, out.bounds_m);
  if (root["streets"].IsDefined()) out.streets = read_streets(ctx, root["streets"], out.bounds_m);
  if (root["terrain"].IsDefined()) out.terrain = read_terrain(ctx, root["terrain"]);
  return out;
}

// ---------------------------------------------------------------------------------------------
// scene.yaml writing

// With yaml-cpp's emitter (quoting whatever needs it); numbers as fixed4 text, so equal scenes
// give byte-identical files.
std::string scene_yaml_text(const Scene& scene, const StreetNetwork* streets,
                            const std::vector<std::string>& mesh_files, const fs::path& file) {
  const Eigen::Vector2f lo = scene.bounds_m.min(), hi = scene.bounds_m.max();
  YAML::Emitter y;
  y << YAML::Comment("ugvreg scene, format described in docs/SCENES.md") << YAML::BeginMap;
  y << YAML::Key << "format" << YAML::Value << kFormat;
  y << YAML::Key << "bounds_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << fixed4(lo.x())
    << fixed4(lo.y()) << fixed4(hi.x()) << fixed4(hi.y()) << YAML::EndSeq;
  y << YAML::Key << "static" << YAML::Value << YAML::Flow << YAML::BeginSeq << YAML::DoubleQuoted
    << "static.obj" << YAML::EndSeq;
  y << YAML::Key << "object_meshes" << YAML::Value;
  if (scene.object_meshes.empty()) y << YAML::Flow;
  y << YAML::BeginMap;
  for (std::size_t i = 0; i < scene.object_meshes.size(); ++i) {
    y << YAML::Key << YAML::DoubleQuoted << scene.object_meshes[i].first << YAML::Value
      << YAML::DoubleQuoted << mesh_files[i];
  }
  y << YAML::EndMap;
  y << YAML::Key << "objects" << YAML::Value;
  if (scene.objects.empty()) y << YAML::Flow;
  y << YAML::BeginSeq;
  for (const SceneObject& o : scene.objects) {
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << YAML::DoubleQuoted
      << o.id << YAML::Key << "mesh" << YAML::Value << YAML::DoubleQuoted << o.mesh << YAML::Key
      << "position_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << fixed4(o.position_m.x())
      << fixed4(o.position_m.y()) << YAML::EndSeq << YAML::Key << "yaw_deg" << YAML::Value
      << fixed4(static_cast<double>(o.yaw_rad) * 180.0 / kPi) << YAML::EndMap;
  }
  y << YAML::EndSeq;
  if (streets != nullptr) {
    y << YAML::Key << "streets" << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "road_width_m" << YAML::Value << fixed4(streets->road_width_m);
    y << YAML::Key << "nodes_m" << YAML::Value;
    if (streets->nodes_m.empty()) y << YAML::Flow;
    y << YAML::BeginSeq;
    for (const Eigen::Vector2f& p : streets->nodes_m) {
      y << YAML::Flow << YAML::BeginSeq << fixed4(p.x()) << fixed4(p.y()) << YAML::EndSeq;
    }
    y << YAML::EndSeq;
    y << YAML::Key << "edges" << YAML::Value;
    if (streets->edges.empty()) y << YAML::Flow;
    y << YAML::BeginSeq;
    for (const auto& [a, b] : streets->edges)
      y << YAML::Flow << YAML::BeginSeq << a << b << YAML::EndSeq;
    y << YAML::EndSeq;
    if (!streets->edge_width_m.empty()) {
      y << YAML::Key << "edge_width_m" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const float w : streets->edge_width_m) y << fixed4(w);
      y << YAML::EndSeq;
    }
    y << YAML::EndMap;
  }
  if (!scene.terrain.flat()) {  // waves with 12 significant digits: the height field reads back
                                // exactly enough
    y << YAML::Key << "terrain" << YAML::Value << YAML::BeginSeq;
    for (const TerrainWave& w : scene.terrain.waves) {
      char text[4][40];
      std::snprintf(text[0], sizeof text[0], "%.12g", w.amplitude_m);
      std::snprintf(text[1], sizeof text[1], "%.12g", w.wavenumber_per_m.x());
      std::snprintf(text[2], sizeof text[2], "%.12g", w.wavenumber_per_m.y());
      std::snprintf(text[3], sizeof text[3], "%.12g", w.phase_rad);
      y << YAML::Flow << YAML::BeginSeq << text[0] << text[1] << text[2] << text[3] << YAML::EndSeq;
    }
    y << YAML::EndSeq;
  }
  y << YAML::EndMap;
  if (!y.good()) fail(file, "YAML emitter error: " + y.GetLastError());
  return std::string(y.c_str()) + "\n";
}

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

}  // namespace

namespace {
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

Mesh load_obj(const fs::path& obj) {
  check_input_file(obj, kMaxObjFileBytes);
  check_obj_lines(obj);
  tinyobj::ObjReaderConfig config;
  config.triangulate = true;
  config.vertex_color = false;
  config.mtl_search_path = obj.parent_path().empty() ? "." : obj.parent_path().string();
  tinyobj::ObjReader reader;
  if (!reader.ParseFromFile(obj.string(), config))
    fail(obj, "parse error: " + one_line(reader.Error()));
  // Every warning of tinyobjloader means data it skipped: missing .mtl or material, bad face.
  if (!reader.Warning().empty()) fail(obj, "broken data: " + one_line(reader.Warning()));
  const tinyobj::attrib_t& attrib = reader.GetAttrib();
  if (reader.GetMaterials().size() > 65535) fail(obj, "more than 65535 materials");
  if (attrib.vertices.size() / 3 > kMaxSceneVertices) {
    fail(obj, std::to_string(attrib.vertices.size() / 3) + " vertices, more than the limit of " +
                  std::to_string(kMaxSceneVertices));
  }
  std::size_t faces = 0;
  for (const tinyobj::shape_t& shape : reader.GetShapes())
    faces += shape.mesh.num_face_vertices.size();
  if (faces > kMaxSceneTriangles) {
    fail(obj, std::to_string(faces) + " triangles, more than the limit of " +
                  std::to_string(kMaxSceneTriangles));
  }
  Mesh mesh;
  for (std::size_t i = 0; i + 2 < attrib.vertices.size(); i += 3) {
    mesh.vertices.emplace_back(attrib.vertices[i], attrib.vertices[i + 1], attrib.vertices[i + 2]);
    if (!mesh.vertices.back().allFinite())
      fail(obj, "vertex " + std::to_string(i / 3 + 1) + " is not finite");
  }
  for (const tinyobj::material_t& m : reader.GetMaterials())
    mesh.materials.push_back(convert_material(obj, m));
  for (const tinyobj::shape_t& shape : reader.GetShapes()) {
    append_shape_triangles(obj, shape, mesh.vertices.size(), mesh.materials.size(), mesh);
  }
  if (mesh.triangles.empty()) fail(obj, "no triangles");
  return mesh;
}

void write_obj(const Mesh& mesh, const fs::path& obj) {
  if (mesh.triangle_material.size() != mesh.triangles.size())
    fail(obj, "mesh needs one material per triangle");
  fs::path mtl = obj;
  mtl.replace_extension(".mtl");
  const std::string obj_content = obj_text(mesh, obj);
  const std::string mtl_content = mtl_text(mesh, obj);
  write_text(mtl, mtl_content);
  write_text(obj, obj_content);
}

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
