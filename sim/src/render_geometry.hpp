#pragma once
// The scene as sim::Renderer uploads it (internal to sim/src/render*.cpp): indexed vertices
// grouped by material and by 16 m cells, with a coarser level of detail for far vegetation.
// Built once per Renderer on the CPU (render_geometry.cpp); no GL here.

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/scene.hpp"

namespace sim::render {

// One vertex per triangle corner: normal, albedo and class are per triangle (flat).
struct Vertex {
  float position[3];
  float normal[3];
  float albedo[3];
  std::uint32_t semantic_class;
};

// Surface materials, one shader program each (kSurfaceFs). Buildings are split into walls and
// roofs (triangles facing up), walls into those lit by the sun and those turned away from it
// (the same shader as kWall without the shadow lookup: their sun term is 0 anyway); classes that
// cover few pixels share kMisc.
enum Material : int {
  kMisc,
  kRoad,
  kSidewalk,
  kGrass,
  kWall,
  kWallAway,
  kRoof,
  kVegetation,
  kNumMaterials
};

// Triangles are grouped by material and by the xy cell of their centroid so views draw only
// cells in the frustum, one program per material.
struct Cell {
  Eigen::AlignedBox3f box;
  std::size_t first = 0;      // into the index buffer
  int count = 0;              // indices (a GLsizei in the draw calls)
  std::size_t far_first = 0;  // the far level of detail (vegetation; the same range otherwise)
  int far_count = 0;
  int material = 0;
};

// Camera views draw a vegetation cell farther than this from the eye at its far level of detail
// (see render_geometry.cpp).
constexpr float kLodDistance_m = 35.0f;

// Indexed triangles: corners share a vertex where position, normal, class and albedo agree, so
// llvmpipe shades each vertex once. Vegetation gets smooth (area-weighted) normals, the rest flat.
struct Geometry {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;
  std::vector<Cell> cells;
  Eigen::AlignedBox3f box;
};

inline bool is_ground(int material) {
  return material == kRoad || material == kSidewalk || material == kGrass;
}

// The unit normal of triangle t (+z for a degenerate one), or its unnormalised cross product.
Eigen::Vector3f triangle_normal(const FlatScene& s, std::size_t t, bool unit);

Vertex make_vertex(const Eigen::Vector3f& p, const Eigen::Vector3f& n, const Eigen::Vector3f& a,
                   SemanticClass c);

// The scene's triangles by material (walls split by `sun_dir`, the unit vector towards the sun)
// and cell, with the far level of detail of every vegetation cell.
Geometry build_geometry(const FlatScene& scene, const Eigen::Vector3f& sun_dir);

}  // namespace sim::render
