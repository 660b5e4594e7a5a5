// Fuzz target: sim::load_scene, a scene folder (scene.yaml + the Wavefront OBJ/MTL files it names).
//
// The input is the folder as one text: scene.yaml first, then any number of files, each after a
// line "@@ <relative path>" (e.g. "@@ static.obj", "@@ objects/car.mtl"). Paths use only
// [A-Za-z0-9_.-] and at most one '/'; a part with any other name, or one that collides with an
// earlier part's file or folder, is dropped. The folder is emptied before each input.
#include <string_view>

#include "fuzz_common.hpp"
#include "sim/scene_io.hpp"

namespace {

bool safe_relative_path(std::string_view name) {
  if (name.empty() || name.size() > 64 || name.front() == '/' || name.back() == '/') return false;
  int slashes = 0;
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                    (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.' || ch == '/';
    if (!ok) return false;
    slashes += ch == '/';
  }
  if (slashes > 1) return false;
  for (std::string_view part : {name.substr(0, name.find('/')), name.substr(name.find('/') + 1)}) {
    if (part == "." || part == "..") return false;
  }
  return true;
}

// Writes the parts of the input into `dir` (at most 16 files).
void unpack(std::string_view input, const std::filesystem::path& dir) {
  int files = 0;
  auto emit = [&](const std::string& name, std::size_t begin, std::size_t end) {
    if (files >= 16 || !safe_relative_path(name)) return;
    const std::filesystem::path file = dir / name;
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
    // A part that collides with an earlier one ("objects" after "objects/car.obj") is dropped.
    if (ec || !ugvreg_fuzz::try_write_file(
                  file, reinterpret_cast<const std::uint8_t*>(input.data()) + begin, end - begin))
      return;
    ++files;
  };
  std::string name = "scene.yaml";
  std::size_t begin = 0;
  for (std::size_t line = 0; line < input.size();) {
    const std::size_t newline = input.find('\n', line);
    const std::size_t next = newline == std::string_view::npos ? input.size() : newline + 1;
    if (input.substr(line, 3) == "@@ ") {
      emit(name, begin, line);
      const std::size_t name_end = newline == std::string_view::npos ? input.size() : newline;
      name = std::string(input.substr(line + 3, name_end - line - 3));
      begin = next;
    }
    line = next;
  }
  emit(name, begin, input.size());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static ugvreg_fuzz::ScratchDir scratch("scene");
  const std::filesystem::path dir = scratch.path() / "scene";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  unpack(std::string_view(reinterpret_cast<const char*>(data), size), dir);
  return ugvreg_fuzz::guarded<std::runtime_error>([&] {
    const sim::Scene scene = sim::load_scene(dir / "scene.yaml");
    std::vector<const sim::Mesh*> meshes{&scene.static_mesh};
    for (const auto& [name, mesh] : scene.object_meshes) meshes.push_back(&mesh);
    for (const sim::Mesh* m : meshes) {
      ugvreg_fuzz::check(m->triangle_material.size() == m->triangles.size(),
                         "one material per triangle");
      for (std::size_t t = 0; t < m->triangles.size(); ++t) {
        const Eigen::Vector3i& tri = m->triangles[t];
        if (tri.minCoeff() < 0 || tri.maxCoeff() >= static_cast<int>(m->vertices.size()) ||
            m->triangle_material[t] >= m->materials.size()) {
          ugvreg_fuzz::check(false, "triangle vertex and material indices in range");
          break;
        }
      }
    }
    for (const sim::SceneObject& o : scene.objects) {
      bool known = false;
      for (const auto& [name, mesh] : scene.object_meshes) known = known || name == o.mesh;
      ugvreg_fuzz::check(known, "every object's mesh is one of object_meshes");
    }
  });
}
