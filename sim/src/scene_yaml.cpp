// scene.yaml (format "ugvreg-scene-1", docs/SCENES.md): reading it with every key checked
// before any mesh is read, and writing it with yaml-cpp's emitter.

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <set>
#include <string>

#include "scene_io_parts.hpp"

namespace sim::io {
namespace {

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
    obj.yaw_rad =
        static_cast<float>(ugvreg::deg_to_rad(ctx.number(o["yaw_deg"], key + ".yaw_deg")));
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

}  // namespace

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
      << fixed4(ugvreg::rad_to_deg(static_cast<double>(o.yaw_rad))) << YAML::EndMap;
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

}  // namespace sim::io
