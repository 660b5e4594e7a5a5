// Wavefront OBJ + MTL meshes: reading (tinyobjloader, behind the checks it does not make) and
// writing (fixed-point text, so equal meshes give byte-identical files).

#include <tiny_obj_loader.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "scene_io_parts.hpp"

namespace sim {
namespace {

using namespace io;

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

}  // namespace sim
