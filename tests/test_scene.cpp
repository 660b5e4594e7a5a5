// Scene files: OBJ/MTL reading and writing, scene.yaml, malformed inputs (sim/scene_io.hpp).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <unistd.h>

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
  explicit TempDir(const std::string& name) : path(fs::temp_directory_path() / ("ugvreg_test_scene_" + name + "_" + std::to_string(::getpid()))) {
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
  for (std::size_t i = 0; i < a.vertices.size(); ++i) REQUIRE((a.vertices[i] - b.vertices[i]).cwiseAbs().maxCoeff() <= tol);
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
  CHECK(error_of([&] { sim::write_obj(nan_mesh, dir.path / "nan.obj"); }).find("nan.obj") != std::string::npos);
  sim::Mesh spaced = mesh;
  spaced.materials[0].name = "road with spaces";
  CHECK(error_of([&] { sim::write_obj(spaced, dir.path / "spaced.obj"); }).find("road with spaces") != std::string::npos);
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
  for (const SemanticClass c : {SemanticClass::kRoad, SemanticClass::kSidewalk, SemanticClass::kGrass,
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
  CHECK(error_of([] { sim::load_streets(kData / "bad" / "unknown_key.yaml"); }).find("unknown_key.yaml") != std::string::npos);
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
  for (const char* f : {"scene.yaml", "static.obj", "static.mtl", "objects/car_red.obj", "objects/car_red.mtl"}) {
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
  CHECK(error_of([&] { sim::save_scene(broken, nullptr, target); }).find("car_red.obj") != std::string::npos);
  sim::Scene bad_id = scene;  // fails before writing anything
  bad_id.objects[0].id = "car 0";
  CHECK(error_of([&] { sim::save_scene(bad_id, nullptr, target); }).find("'car 0'") != std::string::npos);
  sim::Scene dup = scene;
  dup.objects.push_back(dup.objects[0]);
  CHECK(error_of([&] { sim::save_scene(dup, nullptr, target); }).find("duplicate object id") != std::string::npos);

  CHECK(read_bytes(target / "static.obj") == before);
  CHECK(sim::load_scene(target / "scene.yaml").objects.size() == 1);
  int entries = 0;  // no temporary folders left beside it
  for (const auto& e : fs::directory_iterator(dir.path)) entries += e.path().filename() != "" ? 1 : 0;
  CHECK(entries == 1);
}
