// Scene files: OBJ/MTL reading and writing, scene.yaml, malformed inputs (sim/scene_io.hpp).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>

#include "sim/scene.hpp"
#include "sim/scene_io.hpp"

namespace fs = std::filesystem;
using sim::SemanticClass;

namespace {

const fs::path kData = fs::path(UGVREG_TEST_DATA_DIR) / "scenes";
const fs::path kCourtyard = fs::path(UGVREG_SOURCE_DIR) / "scenes" / "courtyard" / "scene.yaml";

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A fresh, empty folder under the system temp dir, removed when the test ends.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() /
             ("ugvreg_test_scene_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// The message of the std::runtime_error that `f` throws ("" when it does not throw).
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

void require_same_mesh(const sim::Mesh& a, const sim::Mesh& b, float tol) {
  REQUIRE(a.vertices.size() == b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    REQUIRE((a.vertices[i] - b.vertices[i]).cwiseAbs().maxCoeff() <= tol);
  REQUIRE(a.triangles == b.triangles);
  REQUIRE(a.triangle_material == b.triangle_material);
  REQUIRE(a.materials.size() == b.materials.size());
  for (std::size_t m = 0; m < a.materials.size(); ++m) {
    REQUIRE(a.materials[m].name == b.materials[m].name);
    REQUIRE(a.materials[m].semantic_class == b.materials[m].semantic_class);
    REQUIRE((a.materials[m].albedo - b.materials[m].albedo).cwiseAbs().maxCoeff() <= 1e-4f);
  }
}

}  // namespace

TEST_CASE("load_obj reads the hand-written fixture exactly") {
  const sim::Mesh mesh = sim::load_obj(kData / "simple" / "simple.obj");
  REQUIRE(mesh.vertices.size() == 5);
  CHECK(mesh.vertices[1] == Eigen::Vector3f(1.0f, -2.0f, 0.0f));
  CHECK(mesh.vertices[4] == Eigen::Vector3f(0.0f, 0.0f, 3.5f));
  // The quad 1 2 3 4 is split along its shorter diagonal (1-3 in OBJ numbering).
  REQUIRE(mesh.triangles.size() == 3);
  CHECK(mesh.triangles[0] == Eigen::Vector3i(0, 1, 2));
  CHECK(mesh.triangles[1] == Eigen::Vector3i(0, 2, 3));
  CHECK(mesh.triangles[2] == Eigen::Vector3i(0, 2, 4));
  CHECK(mesh.triangle_material == std::vector<std::uint16_t>{0, 0, 1});
  REQUIRE(mesh.materials.size() == 2);
  CHECK(mesh.materials[0].name == "road_asphalt");
  CHECK(mesh.materials[0].semantic_class == SemanticClass::kRoad);
  CHECK(mesh.materials[0].albedo == Eigen::Vector3f(0.25f, 0.25f, 0.5f));
  CHECK(mesh.materials[1].name == "building_brick");
  CHECK(mesh.materials[1].semantic_class == SemanticClass::kBuilding);
  CHECK(mesh.materials[1].albedo == Eigen::Vector3f(0.5f, 0.25f, 0.125f));
}

TEST_CASE("write_obj then load_obj returns the same mesh, and the text is reproducible") {
  const sim::Mesh mesh = sim::load_obj(kData / "simple" / "simple.obj");
  TempDir dir("write_obj");
  sim::write_obj(mesh, dir.path / "a.obj");
  sim::write_obj(mesh, dir.path / "b.obj");
  REQUIRE(fs::exists(dir.path / "a.mtl"));
  require_same_mesh(sim::load_obj(dir.path / "a.obj"), mesh, 0.0f);
  // Same mesh, same bytes (apart from the mtllib line naming the .mtl).
  std::string a = read_bytes(dir.path / "a.obj"), b = read_bytes(dir.path / "b.obj");
  a.replace(a.find("a.mtl"), 5, "x.mtl");
  b.replace(b.find("b.mtl"), 5, "x.mtl");
  CHECK(a == b);
  CHECK(read_bytes(dir.path / "a.mtl") == read_bytes(dir.path / "b.mtl"));
  CHECK(a.find("v 1.0000 -2.0000 0.0000\n") != std::string::npos);
}

TEST_CASE("write_obj refuses non-finite vertices and unsafe material names") {
  sim::Mesh mesh = sim::load_obj(kData / "simple" / "simple.obj");
  TempDir dir("write_obj_bad");
  sim::Mesh nan_mesh = mesh;
  nan_mesh.vertices[2].x() = std::numeric_limits<float>::quiet_NaN();
  CHECK(error_of([&] { sim::write_obj(nan_mesh, dir.path / "nan.obj"); }).find("nan.obj") !=
        std::string::npos);
  sim::Mesh spaced = mesh;
  spaced.materials[0].name = "road with spaces";
  CHECK(error_of([&] {
          sim::write_obj(spaced, dir.path / "spaced.obj");
        }).find("road with spaces") != std::string::npos);
}

TEST_CASE("malformed OBJ files give errors naming the file and the problem") {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"unknown_material.obj", "marble_floor"},
      {"missing_mtl.obj", "nowhere.mtl"},
      {"usemtl_unknown.obj", "road_gravel"},
      {"no_usemtl.obj", "without a material"},
      {"index_out_of_range.obj", "ut of"},  // "out of range" / "Out of bounds"
      {"zero_index.obj", "parse error"},
      {"nan_vertex.obj", "'nan'"},
      {"bad_number.obj", "'abc'"},
      {"short_vertex.obj", "3 coordinates"},
      {"no_triangles.obj", "no triangles"},
      {"bad_kd.obj", "Kd"},
      {"does_not_exist.obj", "no such file"},
  };
  for (const auto& [file, problem] : cases) {
    INFO(file);
    const std::string what = error_of([&] { sim::load_obj(kData / "bad" / file); });
    CHECK(what.find(file) != std::string::npos);
    CHECK(what.find(problem) != std::string::npos);
  }
}

TEST_CASE("the committed courtyard example loads") {
  const sim::Scene scene = sim::load_scene(kCourtyard);
  CHECK(scene.bounds_m.min() == Eigen::Vector2f(0.0f, 0.0f));
  CHECK(scene.bounds_m.max() == Eigen::Vector2f(24.0f, 24.0f));
  CHECK(scene.static_mesh.triangles.size() == 290);
  REQUIRE(scene.objects.size() == 1);
  CHECK(scene.objects[0].id == "car_0");
  CHECK(scene.objects[0].position_m == Eigen::Vector2f(12.0f, 1.6f));
  CHECK(scene.object_mesh("car_red").triangles.size() == 24);
  const sim::FlatScene flat = sim::flatten(scene);
  std::vector<int> count(sim::kNumSemanticClasses, 0);
  for (const SemanticClass c : flat.triangle_class) ++count[static_cast<std::size_t>(c)];
  for (const SemanticClass c :
       {SemanticClass::kRoad, SemanticClass::kSidewalk, SemanticClass::kGrass,
        SemanticClass::kBuilding, SemanticClass::kTreeCanopy, SemanticClass::kTreeTrunk,
        SemanticClass::kVehicle}) {
    CHECK(count[static_cast<std::size_t>(c)] > 0);
  }
  const std::optional<sim::StreetNetwork> streets = sim::load_streets(kCourtyard);
  REQUIRE(streets);
  CHECK(streets->road_width_m == 7.0f);
  CHECK(streets->nodes_m.size() == 2);
  CHECK(streets->edges == std::vector<std::pair<int, int>>{{0, 1}});
}

TEST_CASE("malformed scene.yaml files give errors naming the file and the problem") {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"bad_syntax.yaml", "YAML error"},
      {"unknown_key.yaml", "'colour': unknown key"},
      {"unknown_object_key.yaml", "'objects[0].speed': unknown key"},
      {"duplicate_id.yaml", "duplicate object id 'a'"},
      {"unknown_mesh.yaml", "unknown mesh 'tower'"},
      {"nan_position.yaml", "'objects[0].position_m[0]': must be finite"},
      {"missing_obj.yaml", "nowhere.obj: no such file"},
      {"wrong_format.yaml", "'format': must be ugvreg-scene-1"},
      {"empty_bounds.yaml", "'bounds_m'"},
      {"missing_static.yaml", "'static': missing"},
      {"bad_street_edge.yaml", "'streets.edges[0]'"},
      {"bad_obj_inside.yaml", "unknown_material.obj: material 'marble_floor'"},
      {"does_not_exist.yaml", "no such file"},
  };
  for (const auto& [file, problem] : cases) {
    INFO(file);
    const std::string what = error_of([&] { sim::load_scene(kData / "bad" / file); });
    CHECK(what.find(file) != std::string::npos);
    CHECK(what.find(problem) != std::string::npos);
  }
  // load_streets validates the whole file too.
  CHECK(error_of([] {
          sim::load_streets(kData / "bad" / "unknown_key.yaml");
        }).find("unknown_key.yaml") != std::string::npos);
}

TEST_CASE("save_scene then load_scene returns the same scene") {
  const sim::Scene scene = sim::load_scene(kCourtyard);
  sim::StreetNetwork streets;
  streets.road_width_m = 6.5f;
  streets.nodes_m = {{1.0f, 2.0f}, {3.25f, 4.5f}, {-1.0f, 0.0f}};
  streets.edges = {{0, 1}, {1, 2}};
  TempDir dir("round_trip");
  sim::save_scene(scene, &streets, dir.path / "a");
  const sim::Scene back = sim::load_scene(dir.path / "a" / "scene.yaml");
  require_same_mesh(back.static_mesh, scene.static_mesh, 1e-4f);
  REQUIRE(back.object_meshes.size() == scene.object_meshes.size());
  CHECK(back.object_meshes[0].first == "car_red");
  require_same_mesh(back.object_meshes[0].second, scene.object_meshes[0].second, 1e-4f);
  REQUIRE(back.objects.size() == 1);
  CHECK(back.objects[0].id == scene.objects[0].id);
  CHECK(back.objects[0].mesh == scene.objects[0].mesh);
  CHECK((back.objects[0].position_m - scene.objects[0].position_m).norm() < 1e-4f);
  CHECK(back.objects[0].yaw_rad == Approx(scene.objects[0].yaw_rad).margin(1e-5));
  CHECK(back.bounds_m.min() == scene.bounds_m.min());
  CHECK(back.bounds_m.max() == scene.bounds_m.max());
  const std::optional<sim::StreetNetwork> s = sim::load_streets(dir.path / "a" / "scene.yaml");
  REQUIRE(s);
  CHECK(s->nodes_m == streets.nodes_m);
  CHECK(s->edges == streets.edges);
  CHECK(s->road_width_m == streets.road_width_m);
  // Saving what was loaded reproduces the files byte for byte.
  sim::save_scene(back, &*s, dir.path / "b");
  for (const char* f :
       {"scene.yaml", "static.obj", "static.mtl", "objects/car_red.obj", "objects/car_red.mtl"}) {
    INFO(f);
    CHECK(read_bytes(dir.path / "a" / f) == read_bytes(dir.path / "b" / f));
  }
  // Without streets there is no streets section.
  sim::save_scene(back, nullptr, dir.path / "c");
  CHECK_FALSE(sim::load_streets(dir.path / "c" / "scene.yaml"));
}

TEST_CASE("save_scene replaces a folder whole, and a failure leaves it as it was") {
  const sim::Scene scene = sim::load_scene(kCourtyard);
  TempDir dir("atomic");
  const fs::path target = dir.path / "site";
  fs::create_directories(target);
  std::ofstream(target / "stale.txt") << "from an older run";
  sim::save_scene(scene, nullptr, target);
  CHECK_FALSE(fs::exists(target / "stale.txt"));
  const std::string before = read_bytes(target / "static.obj");

  sim::Scene broken = scene;  // fails while writing the object meshes, after static.obj
  broken.object_meshes[0].second.vertices[0].z() = std::numeric_limits<float>::infinity();
  CHECK(error_of([&] { sim::save_scene(broken, nullptr, target); }).find("car_red.obj") !=
        std::string::npos);
  sim::Scene bad_id = scene;  // fails before writing anything
  bad_id.objects[0].id = "car 0";
  CHECK(error_of([&] { sim::save_scene(bad_id, nullptr, target); }).find("'car 0'") !=
        std::string::npos);
  sim::Scene dup = scene;
  dup.objects.push_back(dup.objects[0]);
  CHECK(error_of([&] { sim::save_scene(dup, nullptr, target); }).find("duplicate object id") !=
        std::string::npos);

  CHECK(read_bytes(target / "static.obj") == before);
  CHECK(sim::load_scene(target / "scene.yaml").objects.size() == 1);
  int entries = 0;  // no temporary folders left beside it
  for (const auto& e : fs::directory_iterator(dir.path))
    entries += e.path().filename() != "" ? 1 : 0;
  CHECK(entries == 1);
}

// --- Hostile scene folders (docs/SCENES.md "Limits") -------------------------------------------

namespace {

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

// A copy of the courtyard in `dir`, its scene.yaml edited by `edit`; returns the scene.yaml.
fs::path courtyard_copy(const fs::path& dir,
                        const std::function<std::string(std::string)>& edit = {}) {
  fs::remove_all(dir);
  fs::copy(kCourtyard.parent_path(), dir, fs::copy_options::recursive);
  const fs::path yaml = dir / "scene.yaml";
  if (edit) {
    const std::string text = edit(read_bytes(yaml));
    std::ofstream(yaml, std::ios::binary | std::ios::trunc) << text;
  }
  return yaml;
}

void write_file(const fs::path& file, const std::string& text) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
}

const std::string kTriangleObj =
    "mtllib car_red.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl vehicle_glass\nf 1 2 3\n";

}  // namespace

TEST_CASE("hostile scene.yaml files: an error naming the file and the key, never a crash") {
  TempDir tmp("hostile_yaml");
  struct Case {
    std::string name, from, to, key, problem;
  };
  const std::string objects_line =
      "  - {id: \"car_0\", mesh: \"car_red\", position_m: [12.0, 1.6], yaw_deg: 0.0}";
  const std::vector<Case> cases{
      {"dup_top", "format: ugvreg-scene-1", "format: ugvreg-scene-1\nformat: ugvreg-scene-1",
       "'format'", "duplicate key"},
      {"dup_object", "yaw_deg: 0.0}", "yaw_deg: 0.0, yaw_deg: 1}", "'objects[0].yaw_deg'",
       "duplicate key"},
      {"dup_streets", "road_width_m: 7.0", "road_width_m: 7.0\n  road_width_m: 8.0",
       "'streets.road_width_m'", "duplicate key"},
      {"dup_mesh", "car_red: \"objects/car_red.obj\"",
       "car_red: \"objects/car_red.obj\"\n  car_red: \"objects/car_red.obj\"",
       "'object_meshes.car_red'", "duplicate mesh name"},
      {"key_list", "format: ugvreg-scene-1", "format: ugvreg-scene-1\n[1, 2]: 3", "'(top level)'",
       "not a string"},
      {"key_null", "format: ugvreg-scene-1", "format: ugvreg-scene-1\n~: 3", "'(top level)'",
       "not a string"},
      {"object_scalar", objects_line, "  - 5", "'objects[0]'", "must be a map"},
      {"position_3", "position_m: [12.0, 1.6]", "position_m: [12.0, 1.6, 3]",
       "'objects[0].position_m'", "list of 2 numbers"},
      {"position_text", "position_m: [12.0, 1.6]", "position_m: [abc, 1.6]",
       "'objects[0].position_m[0]'", "must be a number"},
      {"object_outside", "position_m: [12.0, 1.6]", "position_m: [1e9, 1.6]",
       "'objects[0].position_m'", "outside bounds_m"},
      {"bounds_scalar", "bounds_m: [0, 0, 24, 24]", "bounds_m: 5", "'bounds_m'",
       "list of 4 numbers"},
      {"bounds_huge", "bounds_m: [0, 0, 24, 24]", "bounds_m: [0, 0, 6000, 24]", "'bounds_m'",
       "more than the limit of 5000 m"},
      {"bounds_far", "bounds_m: [0, 0, 24, 24]", "bounds_m: [1e9, 0, 1.00000001e9, 24]",
       "'bounds_m'", "within +-10000 m"},
      {"streets_scalar",
       "  road_width_m: 7.0\n  nodes_m:\n    - [2.0, 3.5]\n    - [22.0, 3.5]\n  edges:\n    - [0, "
       "1]",
       "  5", "'streets'", "must be a map"},
      {"node_scalar", "    - [2.0, 3.5]\n", "    - 7\n", "'streets.nodes_m[0]'",
       "list of 2 numbers"},
      {"node_far", "    - [2.0, 3.5]\n", "    - [5000.0, 3.5]\n", "'streets.nodes_m[0]'",
       "outside bounds_m"},
      {"edge_huge_index", "    - [0, 1]", "    - [0, 4294967296]", "'streets.edges[0]'",
       "must be an integer"},
      {"edge_zero_length", "    - [22.0, 3.5]", "    - [2.0, 3.5]", "'streets.edges[0]'",
       "less than 1 cm apart"},
      {"road_width_huge", "road_width_m: 7.0", "road_width_m: 1e30", "'streets.road_width_m'",
       "must be in (0, 100]"},
      {"static_map", "static: [\"static.obj\"]", "static: {a: 1}", "'static'", "non-empty list"},
      {"mesh_value_list", "car_red: \"objects/car_red.obj\"", "car_red: [1]",
       "'object_meshes.car_red'", "non-empty string"},
      {"deep", "    - [0, 1]", "    - [0, 1]\nx: " + std::string(2000, '['), "YAML error",
       "nested too deeply"},
      {"too_many_objects", objects_line,
       [&] {
         std::string many;
         for (int i = 0; i < 65535; ++i) many += "  - 0\n";  // counted before any entry is read
         return many;
       }(),
       "'objects'", "more than 65534 objects"},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const fs::path yaml =
        courtyard_copy(tmp.path / c.name, [&](std::string t) { return replaced(t, c.from, c.to); });
    const std::string what = error_of([&] { sim::load_scene(yaml); });
    CHECK_THAT(what, Catch::Contains(yaml.string() + ": ") && Catch::Contains(c.key) &&
                         Catch::Contains(c.problem));
    // load_streets and load_scene_bounds check the same file the same way.
    CHECK(error_of([&] { sim::load_scene_bounds(yaml); }) == what);
    CHECK(error_of([&] { sim::load_streets(yaml); }) == what);
  }
  // A scene.yaml of more than 64 MiB is refused before it is parsed (a sparse file).
  const fs::path big = courtyard_copy(tmp.path / "big_yaml");
  fs::resize_file(big, sim::kMaxSceneYamlBytes + 1);
  CHECK_THAT(error_of([&] { sim::load_scene(big); }),
             Catch::Contains(big.string()) && Catch::Contains("more than the limit of 64 MiB"));
  // A folder where scene.yaml should be.
  const fs::path folder = tmp.path / "folder" / "scene.yaml";
  fs::create_directories(folder);
  CHECK_THAT(error_of([&] { sim::load_scene(folder); }),
             Catch::Contains(folder.string()) && Catch::Contains("not a regular file"));
}

TEST_CASE("hostile OBJ and MTL files in a scene: an error naming scene.yaml, the key and the OBJ") {
  TempDir tmp("hostile_obj");
  struct Case {
    std::string name, file, text, key, problem;
  };
  const std::string car = "objects/car_red.obj", key = "'object_meshes.car_red'";
  const std::vector<Case> cases{
      {"index_past_end", car, replaced(kTriangleObj, "f 1 2 3", "f 1 2 99"), key, "ut of"},
      {"index_before_start", car, replaced(kTriangleObj, "f 1 2 3", "f 1 2 -9"), key,
       "face index out of range"},
      {"index_2_to_32", car, replaced(kTriangleObj, "f 1 2 3", "f 1 2 4294967296"), key,
       "parse error"},
      {"index_zero", car, replaced(kTriangleObj, "f 1 2 3", "f 0 1 2"), key, "parse error"},
      {"texcoord_index", car, replaced(kTriangleObj, "f 1 2 3", "f 1/5 2/7 3/9"), key, "ut of"},
      {"nan_vertex", car, replaced(kTriangleObj, "v 0 0 0", "v 0 0 nan"), key,
       "'nan' is not a finite number"},
      {"huge_polygon", car,
       replaced(
           kTriangleObj, "f 1 2 3",
           "f" +
               [] {
                 std::string corners;
                 for (int i = 0; i < 100; ++i) corners += " 1 2 3";
                 return corners;
               }()),
       key, "300 corners, more than 256"},
      {"unknown_material", car, replaced(kTriangleObj, "usemtl vehicle_glass", "usemtl marble"),
       key, "marble"},
      {"no_usemtl", car, replaced(kTriangleObj, "usemtl vehicle_glass\n", ""), key,
       "without a material"},
      {"missing_mtl", car, replaced(kTriangleObj, "mtllib car_red.mtl", "mtllib nowhere.mtl"), key,
       "nowhere.mtl"},
      {"unknown_class", "objects/car_red.mtl",
       "newmtl wall_brick\nKd 0.5 0.5 0.5\nnewmtl vehicle_glass\nKd 0.1 0.1 0.1\n", key,
       "material 'wall_brick' has no semantic class"},
      {"kd_out_of_range", "objects/car_red.mtl", "newmtl vehicle_glass\nKd 7 0.1 0.1\n", key,
       "Kd must be three numbers in [0, 1]"},
      {"object_vertex_far", car, replaced(kTriangleObj, "v 0 0 0", "v 0 0 1e30"), key,
       "more than 100 m from the object's origin"},
      {"binary_garbage", car,
       [] {
         const char garbage[] = "\0\1\2v\0 1 2\nf\0\n";
         return std::string(garbage, sizeof garbage - 1);
       }(),
       key, "no triangles"},
      {"static_vertex_far", "static.obj", "", "'static[0]'", "more than 1000 m outside bounds_m"},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const fs::path yaml = courtyard_copy(tmp.path / c.name);
    if (c.name == "static_vertex_far") {
      std::ofstream(yaml.parent_path() / "static.obj", std::ios::app)
          << "v 1e9 1e9 0\nv 1.000001e9 1e9 0\nv 1e9 1.000001e9 0\nusemtl road_asphalt\nf -3 -2 "
             "-1\n";
    } else {
      write_file(yaml.parent_path() / c.file, c.text);
      if (c.file != car)
        write_file(yaml.parent_path() / car, kTriangleObj);  // uses vehicle_glass only
    }
    const std::string what = error_of([&] { sim::load_scene(yaml); });
    CHECK_THAT(what, Catch::Contains(yaml.string() + ": " + c.key) && Catch::Contains(c.problem));
    CHECK_THAT(
        what,
        Catch::Contains(
            (yaml.parent_path() / (c.name == "static_vertex_far" ? "static.obj" : car)).string()));
  }
  // Missing, a folder, too large (sparse files): refused before tinyobjloader reads anything.
  const fs::path missing = courtyard_copy(tmp.path / "missing_obj", [](std::string t) {
    return replaced(t, "static: [\"static.obj\"]", "static: [\"nope.obj\"]");
  });
  CHECK_THAT(error_of([&] { sim::load_scene(missing); }),
             Catch::Contains("'static[0]'") && Catch::Contains("nope.obj: no such file"));
  const fs::path folder = courtyard_copy(tmp.path / "folder_obj", [](std::string t) {
    return replaced(t, "static: [\"static.obj\"]", "static: [\"objects\"]");
  });
  CHECK_THAT(error_of([&] { sim::load_scene(folder); }),
             Catch::Contains("'static[0]'") && Catch::Contains("objects: is not a regular file"));
  const fs::path big = courtyard_copy(tmp.path / "big_obj");
  fs::resize_file(big.parent_path() / car, sim::kMaxObjFileBytes + 1);
  CHECK_THAT(error_of([&] { sim::load_scene(big); }),
             Catch::Contains(key) && Catch::Contains("car_red.obj") &&
                 Catch::Contains("more than the limit of 2048 MiB"));
  const fs::path big_mtl = courtyard_copy(tmp.path / "big_mtl");
  fs::resize_file(big_mtl.parent_path() / "objects/car_red.mtl", sim::kMaxMtlFileBytes + 1);
  CHECK_THAT(error_of([&] { sim::load_scene(big_mtl); }),
             Catch::Contains(key) && Catch::Contains("car_red.mtl") &&
                 Catch::Contains("more than the limit of 16 MiB"));
}

TEST_CASE(
    "a scene whose placed objects exceed the triangle limit is refused before it is flattened") {
  TempDir tmp("too_many_triangles");
  // 1000 objects of a 60,000-triangle mesh: 60 M triangles once placed, more than 50 M.
  const fs::path yaml = courtyard_copy(tmp.path / "site", [](std::string t) {
    std::string many;
    for (int i = 0; i < 1000; ++i)
      many += "  - {id: c" + std::to_string(i) +
              ", mesh: car_red, position_m: [12, 1.6], yaw_deg: 0}\n";
    return replaced(
        t, "  - {id: \"car_0\", mesh: \"car_red\", position_m: [12.0, 1.6], yaw_deg: 0.0}\n", many);
  });
  std::string obj = "mtllib car_red.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl vehicle_glass\n";
  for (int i = 0; i < 60000; ++i) obj += "f 1 2 3\n";
  write_file(yaml.parent_path() / "objects/car_red.obj", obj);
  CHECK_THAT(error_of([&] { sim::load_scene(yaml); }),
             Catch::Contains(yaml.string() + ": 'objects'") &&
                 Catch::Contains("more than the limit of 50000000 triangles"));
}

TEST_CASE(
    "save_scene refuses what load_scene would refuse, and writes scene.yaml with the emitter") {
  const sim::Scene scene = sim::load_scene(kCourtyard);
  TempDir tmp("save_limits");
  sim::Scene outside = scene;
  outside.objects[0].position_m = {100.0f, 1.0f};
  CHECK_THAT(error_of([&] { sim::save_scene(outside, nullptr, tmp.path / "a"); }),
             Catch::Contains("outside the scene bounds"));
  sim::Scene huge = scene;
  huge.bounds_m.max() = {6000.0f, 24.0f};
  CHECK_THAT(error_of([&] { sim::save_scene(huge, nullptr, tmp.path / "a"); }),
             Catch::Contains("more than the limit of 5000 m"));
  sim::StreetNetwork streets;
  streets.road_width_m = 7.0f;
  streets.nodes_m = {{2.0f, 3.5f}, {2.0f, 3.5f}};
  streets.edges = {{0, 1}};
  CHECK_THAT(error_of([&] { sim::save_scene(scene, &streets, tmp.path / "a"); }),
             Catch::Contains("less than 1 cm apart"));
  CHECK_FALSE(fs::exists(tmp.path / "a"));
  // The emitter's scene.yaml: the layout docs/SCENES.md shows, read back exactly.
  streets.nodes_m[1] = {22.0f, 3.5f};
  sim::save_scene(scene, &streets, tmp.path / "b");
  const std::string text = read_bytes(tmp.path / "b" / "scene.yaml");
  CHECK(text.rfind("# ugvreg scene, format described in docs/SCENES.md\nformat: "
                   "ugvreg-scene-1\nbounds_m: [0.0000, 0.0000, 24.0000, 24.0000]\n"
                   "static: [\"static.obj\"]\nobject_meshes:\n  \"car_red\": "
                   "\"objects/car_red.obj\"\nobjects:\n"
                   "  - {id: \"car_0\", mesh: \"car_red\", position_m: [12.0000, 1.6000], yaw_deg: "
                   "0.0000}\nstreets:\n"
                   "  road_width_m: 7.0000\n  nodes_m:\n    - [2.0000, 3.5000]\n    - [22.0000, "
                   "3.5000]\n  edges:\n    - [0, 1]\n",
                   0) == 0);
  CHECK(sim::load_scene_bounds(tmp.path / "b" / "scene.yaml").max() ==
        Eigen::Vector2f(24.0f, 24.0f));
}
