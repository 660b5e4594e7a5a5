#include "sim/renderer.hpp"

#include "sim/rng.hpp"

// osmesa.h brings gl.h, which glext.h needs first: keep this order.
// clang-format off
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>
// clang-format on

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace sim {
namespace {

// GLSL 330 core sources of sim::Renderer (included by renderer.cpp only).
// Pixel rows: every projection flips y so that framebuffer row r (from the bottom, which
// glReadPixels returns first) is image row r (from the top). Triangle winding is therefore
// mirrored: camera and ortho views cull back faces with glFrontFace(GL_CW) (see draw_views).

// Scene geometry, shared by the surface, label and shadow programs (see scene_vs). VERTEX_SUN:
// the sun's visibility per vertex (the vegetation program, SHADOWS == 3).
constexpr const char* kSceneVs = R"(
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_albedo;
layout(location = 3) in uint a_class;
uniform mat4 u_clip_from_world;
uniform vec4 u_value_row;  // the value channel: camera z-depth or world z, affine in position
out vec3 v_pos;
out vec3 v_normal;
flat out vec3 v_albedo;  // per triangle
out float v_value;
flat out uint v_class;
#if VERTEX_SUN
out float v_sun;
#endif
void main() {
#if VERTEX_SUN
  v_sun = sun_visibility(a_pos, a_normal);
#endif
  v_pos = a_pos;
  v_normal = a_normal;
  v_albedo = a_albedo;
  v_class = a_class;
  v_value = dot(u_value_row, vec4(a_pos, 1.0));
  gl_Position = u_clip_from_world * vec4(a_pos, 1.0);
}
)";

// Ground truth only: class id and depth/height, no shading, no discard.
constexpr const char* kLabelFs = R"(#version 330 core
in float v_value;
flat in uint v_class;
layout(location = 1) out uint o_label;
layout(location = 2) out float o_value;
void main() {
  o_label = v_class;
  o_value = v_value;
}
)";

// The sun's depth pass; a leafless winter canopy lets the sun through where its colour pass does.
constexpr const char* kShadowFs = R"(#version 330 core
in vec3 v_pos;
in vec3 v_normal;
flat in uint v_class;
uniform sampler2D u_noise;
void main() {
#ifdef SEE_THROUGH
  if (v_class == 5u) {
    vec3 a = abs(v_normal);  // the same planar projection as the colour pass
    vec2 uv = a.z > 0.6 ? v_pos.xy : a.x > a.y ? v_pos.yz : v_pos.xz;
    vec4 fine = texture(u_noise, uv * 0.125);
    if (0.6 * fine.b + 0.4 * fine.r < 0.62) discard;
  }
#endif
}
)";

// Shaded colour with one procedural material, plus label and value. One program per material
// (see Material): MATERIAL, SEASON (0 summer, 1 autumn, 2 winter), SHADOWS and SEE_THROUGH are
// compile-time constants (see surface_source), because llvmpipe runs every branch of an if for
// every 8-pixel SIMD block: per-class branches made each pixel pay for all materials, and a shader
// that may discard loses the early depth test (only the winter vegetation may discard). Classes
// that cover few pixels share the M_MISC program and its branches (each program costs ~50 ms of
// LLVM compilation per Renderer when the Mesa shader cache is cold). All materials share one
// tileable noise texture (R 0.125 m, G 0.5 m, B 2 m, A 0.0625 m lattices at the fine scale; ×25 at
// the coarse scale); a material that does not read the coarse scale gets no second lookup (dead
// code).
constexpr const char* kSurfaceFs = R"(
in vec3 v_pos;
in vec3 v_normal;
flat in vec3 v_albedo;
in float v_value;
flat in uint v_class;
layout(location = 0) out vec4 o_colour;
layout(location = 1) out uint o_label;
layout(location = 2) out float o_value;

uniform uint u_seed;
uniform bool u_ortho;          // top-down view: the viewer is at +z
uniform vec3 u_eye;            // camera centre (world), perspective views
uniform vec3 u_sun_dir;        // unit, towards the sun
uniform vec3 u_sun_colour;     // linear RGB, direct light
uniform vec3 u_sky_ambient;    // linear RGB, light from above
uniform vec3 u_ground_ambient; // linear RGB, light from below
uniform vec3 u_gain;
uniform float u_desaturate;
#if SHADOWS == 3
in float v_sun;
#endif
uniform sampler2D u_noise;
uniform sampler2D u_ground;  // SHADOWS == 2: the ground's sun visibility and coarse noise (bake_ground)
uniform vec4 u_ground_map;   // world xy -> its texture coordinates: xy * map.xy + map.zw

#define VEGETATION (MATERIAL == M_VEGETATION)

float hash2(vec2 cell) {  // one random value per integer cell
  uint x = uint(int(cell.x)) * 0x9E3779B1u + uint(int(cell.y)) * 0x85EBCA77u + u_seed;
  x ^= x >> 15; x *= 0x2C1B3C6Du; x ^= x >> 12;
  return float(x >> 8) * (1.0 / 16777216.0);
}

// Texture coordinates (m): vegetation is projected on the plane most facing the normal, flat
// surfaces on xy, walls on (along the wall, z).
vec2 surface_uv(vec3 p, vec3 n) {
#if VEGETATION
  vec3 an = abs(n);
  return an.z > 0.6 ? p.xy : an.x > an.y ? p.yz : p.xz;
#else
  vec2 along = normalize(vec2(-n.y, n.x) + vec2(1e-6, 0.0));
  return abs(n.z) > 0.7 ? p.xy : vec2(dot(p.xy, along), p.z);
#endif
}

// The material's albedo (linear RGB) at p; `ao` darkens wall feet.
vec3 material_albedo(vec3 a, vec3 p, vec2 uv, vec4 coarse, out float ao) {
  vec4 fine = texture(u_noise, uv * 0.125);
  ao = 1.0;
#if MATERIAL == M_ROAD  // asphalt grain, patches of wear
  return a * (0.75 + 0.45 * fine.a) * (0.8 + 0.4 * coarse.g);
#elif MATERIAL == M_SIDEWALK  // 0.6 m slabs with dark joints
  vec2 g = fract(uv / 0.6);
  float joint = min(min(g.x, 1.0 - g.x), min(g.y, 1.0 - g.y));
  return a * (0.85 + 0.25 * hash2(floor(uv / 0.6))) * (0.9 + 0.2 * fine.r) * (joint < 0.04 ? 0.65 : 1.0);
#elif MATERIAL == M_GRASS  // blades, clumps, dry patches; autumn yellower, winter brown
  vec3 base = SEASON == 2 ? vec3(0.26, 0.20, 0.11) : SEASON == 1 ? mix(a, vec3(0.30, 0.28, 0.10), 0.35) : a;
  vec3 c = base * (0.6 + 0.6 * fine.a) * (0.8 + 0.4 * fine.g);
  return mix(c, c * vec3(1.35, 1.15, 0.55), 0.6 * smoothstep(0.55, 0.85, coarse.b));
#elif MATERIAL == M_WALL  // storeys of 3 m, windows every 2.5 m
  vec2 cell = vec2(uv.x / 2.5, uv.y / 3.0);
  vec2 f = fract(cell);
  bool window = p.z > 1.0 && f.x > 0.2 && f.x < 0.8 && f.y > 0.3 && f.y < 0.8;
  float lit = hash2(floor(cell));
  ao = mix(0.7, 1.0, clamp(p.z / 1.5, 0.0, 1.0));
  return window ? mix(vec3(0.04, 0.05, 0.07), vec3(0.25, 0.28, 0.32), lit * lit)
                : a * (0.85 + 0.3 * coarse.b) * (0.9 + 0.2 * fine.g);
#elif MATERIAL == M_ROOF  // sheets, stains, small dark fixtures
  float sheets = 0.92 + 0.08 * step(0.5, fract(uv.x * 1.5));
  return mix(a * (0.85 + 0.3 * coarse.b) * sheets * (0.8 + 0.35 * fine.b), vec3(0.05), 0.7 * step(0.9, coarse.r));
#elif MATERIAL == M_VEGETATION && SEASON == 2  // bare winter canopy (see-through) and shrubs
  bool shrub = v_class == 7u;
#if SEE_THROUGH
  if (!shrub && 0.6 * fine.b + 0.4 * fine.r < 0.62) discard;
#endif
  return vec3(0.14, 0.11, 0.09) * (0.6 + 0.8 * fine.g) * (shrub ? 1.3 : 1.0);
#elif MATERIAL == M_VEGETATION  // canopy and shrub clumps; autumn orange/brown
  vec3 base = SEASON == 1 ? mix(vec3(0.55, 0.20, 0.04), vec3(0.50, 0.38, 0.06), coarse.r) : a;
  return base * (v_class == 7u ? 0.8 : 1.0) * (0.4 + 0.8 * fine.b) * (0.75 + 0.5 * fine.r);
#else  // M_MISC
  if (v_class == 6u) return a * (0.6 + 0.6 * fine.a);  // bark
  if (v_class == 8u) return a * (0.92 + 0.16 * fine.g);  // vehicle paint (highlight in main)
  if (v_class == 9u) return a * (0.82 + 0.18 * step(0.5, fract(uv.x * 3.0)));  // corrugation
  return a;
#endif
}

void main() {
  o_label = v_class;
  o_value = v_value;
  vec3 p = v_pos;
  vec3 to_eye = u_ortho ? vec3(0.0, 0.0, 1.0) : normalize(u_eye - p);
  vec3 n = normalize(v_normal);
  if (dot(n, to_eye) < 0.0) n = -n;  // two-sided lighting
  float ao;
  vec2 uv = surface_uv(p, n);
#if SHADOWS == 2  // ground: one lookup instead of the depth-compare and the coarse-noise lookups
  vec4 ground = texture(u_ground, p.xy * u_ground_map.xy + u_ground_map.zw);
  vec4 coarse = vec4(0.0, ground.g, ground.b, 0.0);  // the ground programs read only these two
#else
  vec4 coarse = texture(u_noise, uv * 0.005);  // dead code where a material does not read it
#endif
  vec3 albedo = material_albedo(v_albedo, p, uv, coarse, ao);
  float ndl = max(dot(n, u_sun_dir), 0.0);
#if SHADOWS == 2
  float vis = ground.r;
#elif SHADOWS == 3  // vegetation: interpolated from its vertices (crowns are finely tessellated)
  float vis = v_sun;
#elif SHADOWS
  float vis = sun_visibility(p, n);  // unconditional: a branch would not save the lookup
#else
  float vis = 1.0;
#endif
  vec3 ambient = mix(u_ground_ambient, u_sky_ambient, 0.5 + 0.5 * n.z);
  vec3 c = albedo * (u_sun_colour * ndl * vis + ambient) * ao;
#if MATERIAL == M_MISC  // vehicles: a highlight
  vec3 h = normalize(u_sun_dir + to_eye);
  c += (v_class == 8u ? 0.5 : 0.0) * u_sun_colour * vis * pow(max(dot(n, h), 0.0), 40.0);
#endif
  c *= u_gain;
  c = mix(c, vec3(dot(c, vec3(0.299, 0.587, 0.114))), u_desaturate);
  o_colour = vec4(sqrt(clamp(c, 0.0, 1.0)), 1.0);  // gamma 2
}
)";

// The sun's visibility at p with normal n, shared by the surface and the ground-bake programs.
constexpr const char* kSunFs = R"(
uniform float u_shadow_strength;
uniform mat4 u_light_clip;
uniform sampler2DShadow u_shadow_map;
uniform float u_shadow_offset_m;  // normal offset against acne (m)
float sun_visibility(vec3 p, vec3 n) {  // one bilinear (2x2 PCF) shadow-map lookup
  vec4 q = u_light_clip * vec4(p + n * u_shadow_offset_m, 1.0);
  vec3 s = clamp(q.xyz * 0.5 + 0.5, 0.0, 1.0);
  return mix(1.0, texture(u_shadow_map, s), u_shadow_strength);
}
)";

// The ground seen from above, baked once into a world-xy texture: sun visibility (r) and the
// coarse noise the ground materials read (g, b: kSurfaceFs's coarse.g and coarse.b at uv = xy).
constexpr const char* kGroundFs = R"(
in vec3 v_pos;
in vec3 v_normal;
uniform sampler2D u_noise;
layout(location = 0) out vec4 o_ground;
void main() {
  vec3 n = normalize(v_normal);
  vec4 coarse = texture(u_noise, v_pos.xy * 0.005);
  o_ground = vec4(sun_visibility(v_pos, n.z < 0.0 ? -n : n), coarse.g, coarse.b, 1.0);
}
)";

// Sky gradient behind perspective views: a full-screen triangle at the far plane.
constexpr const char* kSkyVs = R"(#version 330 core
uniform mat3 u_world_from_pixel;  // R_world_camera · K⁻¹ (image pixel -> unnormalised ray)
uniform vec2 u_viewport_px;
out vec3 v_ray;                   // affine in the pixel, so interpolating it is exact
void main() {
  vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2) * 2.0 - 1.0;
  gl_Position = vec4(p, 1.0, 1.0);
  v_ray = u_world_from_pixel * vec3(0.5 * (p + 1.0) * vec2(u_viewport_px) - 0.5, 1.0);
}
)";

constexpr const char* kSkyFs = R"(#version 330 core
in vec3 v_ray;
uniform vec3 u_zenith;      // sRGB
uniform vec3 u_horizon;     // sRGB
uniform vec3 u_sun_dir;
uniform float u_sun_glow;
layout(location = 0) out vec4 o_colour;
void main() {  // labels and values keep their cleared 0 (sky)
  vec3 d = normalize(v_ray);
  float up = clamp(d.z, 0.0, 1.0);
  vec3 c = mix(u_horizon, u_zenith, pow(up, 0.55));
  if (d.z < 0.0) c = u_horizon * 0.8;
  float glow = max(dot(d, u_sun_dir), 0.0);
  for (int k = 0; k < 6; ++k) glow *= glow;  // ^64
  c += u_sun_glow * vec3(1.0, 0.9, 0.7) * glow;
  o_colour = vec4(clamp(c, 0.0, 1.0), 1.0);
}
)";

constexpr double kPi = 3.14159265358979323846;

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
constexpr std::array<const char*, kNumMaterials> kMaterialMacros{
    "M_MISC", "M_ROAD", "M_SIDEWALK", "M_GRASS", "M_WALL", "M_WALL_AWAY", "M_ROOF", "M_VEGETATION"};
// Colour-pass order: what stands on the ground first (it hides the ground far more often than the
// ground hides it), so the early depth test skips most shading of hidden surfaces.
constexpr std::array<int, kNumMaterials> kDrawOrder{kMisc, kVegetation, kWall, kWallAway,
                                                    kRoof, kSidewalk,   kRoad, kGrass};

// Triangles are grouped by material and by the xy cell of their centroid so views draw only
// cells in the frustum, one program per material.
struct Cell {
  Eigen::AlignedBox3f box;
  std::size_t first = 0;  // into the index buffer
  GLsizei count = 0;
  std::size_t far_first = 0;  // the far level of detail (vegetation; the same range otherwise)
  GLsizei far_count = 0;
  int material = 0;
};
constexpr float kCellSize_m = 16.0f;

// Level of detail, camera views only (the shadow map, the ortho views and the LiDAR keep the full
// geometry): a vegetation cell whose box is farther than kLodDistance_m from the eye draws each
// crown vertex-clustered on a kLodLattice³ lattice over the crown's box (720 -> ~100 triangles
// for a generated canopy). At 35 m a lattice step of a 3 m crown is ~1.5 m (~15 px), its outline
// stays within a pixel of the full mesh's (test_renderer). Crowns of fewer than
// kLodMinTriangles are drawn as they are.
constexpr float kLodDistance_m = 35.0f;
constexpr int kLodLattice = 4;
constexpr int kLodMinTriangles = 64;

// Indexed triangles: corners share a vertex where position, normal, class and albedo agree, so
// llvmpipe shades each vertex once. Vegetation gets smooth (area-weighted) normals, the rest flat.
struct Geometry {
  std::vector<Vertex> vertices;
  std::vector<std::uint32_t> indices;
  std::vector<Cell> cells;
  Eigen::AlignedBox3f box;
};

bool is_vegetation(SemanticClass c) {
  return c == SemanticClass::kTreeCanopy || c == SemanticClass::kShrub;
}
bool is_ground(int material) {
  return material == kRoad || material == kSidewalk || material == kGrass;
}

// Vegetation crowns: the connected components (through shared vertices) of the vegetation
// triangles.
struct Crowns {
  std::vector<int> of_triangle;  // crown id, -1 for other classes
  std::vector<Eigen::AlignedBox3f> box;
  std::vector<int> num_triangles;
};

Crowns vegetation_crowns(const FlatScene& s) {
  std::vector<int> parent(s.vertices.size());
  for (std::size_t v = 0; v < parent.size(); ++v) parent[v] = static_cast<int>(v);
  auto root = [&parent](int v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    for (int k = 1; k < 3; ++k)
      parent[static_cast<std::size_t>(root(s.triangles[t][k]))] = root(s.triangles[t][0]);
  }
  Crowns c;
  c.of_triangle.assign(s.triangles.size(), -1);
  std::vector<int> crown_of_root(s.vertices.size(), -1);
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    int& id = crown_of_root[static_cast<std::size_t>(root(s.triangles[t][0]))];
    if (id < 0) {
      id = static_cast<int>(c.box.size());
      c.box.emplace_back();
      c.num_triangles.push_back(0);
    }
    c.of_triangle[t] = id;
    ++c.num_triangles[static_cast<std::size_t>(id)];
    for (int k = 0; k < 3; ++k)
      c.box[static_cast<std::size_t>(id)].extend(
          s.vertices[static_cast<std::size_t>(s.triangles[t][k])]);
  }
  return c;
}

int material_of(SemanticClass c, const Eigen::Vector3f& flat_normal,
                const Eigen::Vector3f& sun_dir) {
  switch (c) {
    case SemanticClass::kRoad:
      return kRoad;
    case SemanticClass::kSidewalk:
      return kSidewalk;
    case SemanticClass::kGrass:
      return kGrass;
    case SemanticClass::kBuilding:
      return std::abs(flat_normal.z()) > 0.7f  ? kRoof
             : flat_normal.dot(sun_dir) > 0.0f ? kWall
                                               : kWallAway;
    case SemanticClass::kTreeCanopy:
    case SemanticClass::kShrub:
      return kVegetation;
    default:
      return kMisc;
  }
}

Eigen::Vector3f triangle_normal(const FlatScene& s, std::size_t t, bool unit) {
  const Eigen::Vector3i& tri = s.triangles[t];
  const Eigen::Vector3f n =
      (s.vertices[tri[1]] - s.vertices[tri[0]]).cross(s.vertices[tri[2]] - s.vertices[tri[0]]);
  if (!unit) return n;
  const float len = n.norm();
  return len > 0.0f ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
}

// Sum of the (area-weighted) normals of the vegetation triangles at each scene vertex.
std::vector<Eigen::Vector3f> vegetation_normals(const FlatScene& s) {
  std::vector<Eigen::Vector3f> n(s.vertices.size(), Eigen::Vector3f::Zero());
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    const Eigen::Vector3f nt = triangle_normal(s, t, false);
    for (int k = 0; k < 3; ++k) n[static_cast<std::size_t>(s.triangles[t][k])] += nt;
  }
  for (Eigen::Vector3f& v : n)
    v = v.norm() > 0.0f ? Eigen::Vector3f(v.normalized()) : Eigen::Vector3f::UnitZ();
  return n;
}

// Triangle order: by material, then by the xy cell of the centroid (of the crown's box for
// vegetation, so a crown lies in one cell and has one level of detail) (counting sort), so each
// (material, cell) is an index range; cell_start has kNumMaterials·nx·ny + 1 entries.
std::vector<std::uint32_t> triangles_by_cell(const FlatScene& s, const Crowns& crowns,
                                             const Eigen::AlignedBox3f& box,
                                             const Eigen::Vector3f& sun_dir,
                                             std::vector<std::size_t>& cell_start) {
  const Eigen::Vector3f lo = box.min();
  const int nx = std::max(1, static_cast<int>(std::ceil((box.max().x() - lo.x()) / kCellSize_m)));
  const int ny = std::max(1, static_cast<int>(std::ceil((box.max().y() - lo.y()) / kCellSize_m)));
  std::vector<int> cell(s.triangles.size());
  cell_start.assign(static_cast<std::size_t>(kNumMaterials * nx * ny) + 1, 0);
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = s.triangles[t];
    const int crown = crowns.of_triangle[t];
    const Eigen::Vector3f c =
        crown >= 0 ? crowns.box[static_cast<std::size_t>(crown)].center()
                   : Eigen::Vector3f(
                         (s.vertices[tri[0]] + s.vertices[tri[1]] + s.vertices[tri[2]]) / 3.0f);
    const int ix = std::clamp(static_cast<int>((c.x() - lo.x()) / kCellSize_m), 0, nx - 1);
    const int iy = std::clamp(static_cast<int>((c.y() - lo.y()) / kCellSize_m), 0, ny - 1);
    const int material = material_of(s.triangle_class[t], triangle_normal(s, t, true), sun_dir);
    cell[t] = (material * ny + iy) * nx + ix;
    ++cell_start[static_cast<std::size_t>(cell[t]) + 1];
  }
  for (std::size_t k = 1; k < cell_start.size(); ++k) cell_start[k] += cell_start[k - 1];
  std::vector<std::uint32_t> order(s.triangles.size());
  std::vector<std::size_t> next(cell_start.begin(), cell_start.end() - 1);
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    order[next[static_cast<std::size_t>(cell[t])]++] = static_cast<std::uint32_t>(t);
  return order;
}

bool same_vertex(const Vertex& a, const Vertex& b) {
  return std::memcmp(&a, &b, sizeof(Vertex)) == 0;
}
static_assert(sizeof(Vertex) == 40, "Vertex must be tightly packed for same_vertex");

// Appends vertices so that corners agreeing in position, normal, albedo and class share one; the
// variants of one key (a scene vertex, or a cluster) form a linked list.
class VertexPool {
 public:
  VertexPool(std::vector<Vertex>& vertices, std::size_t num_keys)
      : vertices_(vertices), base_(vertices.size()), first_(num_keys, kNone) {}
  std::uint32_t add(std::size_t key, const Vertex& v) {
    std::uint32_t j = first_[key];
    while (j != kNone && !same_vertex(vertices_[j], v)) j = next_[j - base_];
    if (j != kNone) return j;
    j = static_cast<std::uint32_t>(vertices_.size());
    vertices_.push_back(v);
    next_.push_back(first_[key]);
    first_[key] = j;
    return j;
  }

 private:
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;
  std::vector<Vertex>& vertices_;
  std::size_t base_;
  std::vector<std::uint32_t> first_, next_;
};

Vertex make_vertex(const Eigen::Vector3f& p, const Eigen::Vector3f& n, const Eigen::Vector3f& a,
                   SemanticClass c) {
  return {{p.x(), p.y(), p.z()},
          {n.x(), n.y(), n.z()},
          {a.x(), a.y(), a.z()},
          static_cast<std::uint32_t>(c)};
}

// Vertex clustering (Rossignac & Borrel 1993) of the vegetation triangles `tris` of one cell.
struct Clusters {
  std::vector<std::uint32_t> of_vertex;  // per scene vertex, kUnset where not in `tris`
  std::vector<Eigen::Vector3f> position, normal;
  static constexpr std::uint32_t kUnset = 0xFFFFFFFFu;
};

// Lattice cell of p in the crown's box, or -1 - vertex where the crown is kept as it is.
std::int64_t cluster_key(const Crowns& crowns, int crown, const Eigen::Vector3f& p,
                         std::size_t vertex) {
  if (crowns.num_triangles[static_cast<std::size_t>(crown)] < kLodMinTriangles)
    return -1 - static_cast<std::int64_t>(vertex);
  const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown)];
  std::int64_t key = crown;
  for (int i = 0; i < 3; ++i) {
    const float f = (p[i] - box.min()[i]) / std::max(box.sizes()[i], 1e-6f);
    key = key * kLodLattice + std::clamp(static_cast<int>(f * kLodLattice), 0, kLodLattice - 1);
  }
  return key;
}

// A cluster's vertex lies along its members' mean direction from the crown's centre at their mean
// distance (both in box-normalised coordinates), so the coarse crown keeps the outline of the
// full one instead of shrinking to the members' centroid; its normal is their mean smooth normal.
// Edges between cluster vertices ~θ = 2/kLodLattice rad apart on the unit sphere run on average
// θ²/12 inside it: the vertices are lifted by that, so the silhouette keeps its area.
constexpr float kChordLift = 1.0f / (1.0f - 1.0f / (3.0f * kLodLattice * kLodLattice));
Clusters cluster_crowns(const FlatScene& s, const Crowns& crowns,
                        const std::vector<Eigen::Vector3f>& smooth, const std::uint32_t* tris,
                        std::size_t n) {
  Clusters c;
  c.of_vertex.assign(s.vertices.size(), Clusters::kUnset);
  std::map<std::int64_t, std::uint32_t> of_key;
  std::vector<Eigen::Vector3f> sum_q;
  std::vector<float> sum_r;
  std::vector<int> count, crown_of;
  for (std::size_t i = 0; i < n; ++i) {
    const int crown = crowns.of_triangle[tris[i]];
    const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown)];
    const Eigen::Vector3f half = (0.5f * box.sizes()).cwiseMax(1e-6f);
    for (int k = 0; k < 3; ++k) {
      const auto vi = static_cast<std::size_t>(s.triangles[tris[i]][k]);
      if (c.of_vertex[vi] != Clusters::kUnset) continue;
      const Eigen::Vector3f& p = s.vertices[vi];
      const auto [it, added] = of_key.emplace(cluster_key(crowns, crown, p, vi),
                                              static_cast<std::uint32_t>(count.size()));
      if (added) {
        sum_q.emplace_back(Eigen::Vector3f::Zero());
        sum_r.push_back(0.0f);
        count.push_back(0);
        crown_of.push_back(crown);
        c.position.push_back(p);  // kept for a cluster of one vertex
        c.normal.emplace_back(Eigen::Vector3f::Zero());
      }
      const std::uint32_t j = c.of_vertex[vi] = it->second;
      const Eigen::Vector3f q = (p - box.center()).cwiseQuotient(half);
      sum_q[j] += q;
      sum_r[j] += q.norm();
      ++count[j];
      c.normal[j] += smooth[vi];
    }
  }
  for (std::size_t j = 0; j < count.size(); ++j) {
    c.normal[j] = c.normal[j].norm() > 0.0f ? Eigen::Vector3f(c.normal[j].normalized())
                                            : Eigen::Vector3f::UnitZ();
    if (count[j] == 1 || sum_q[j].norm() == 0.0f) continue;
    const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown_of[j])];
    const Eigen::Vector3f q =
        sum_q[j].normalized() * (kChordLift * sum_r[j] / static_cast<float>(count[j]));
    c.position[j] = box.center() + q.cwiseProduct(0.5f * box.sizes());
  }
  return c;
}

// Appends the far level of detail of one cell's vegetation triangles: clustered corners;
// triangles whose corners share a cluster, and repeats, vanish.
void append_far_vegetation(const FlatScene& s, const Crowns& crowns,
                           const std::vector<Eigen::Vector3f>& smooth, const std::uint32_t* tris,
                           std::size_t n, Geometry& g, Eigen::AlignedBox3f& cell_box) {
  const Clusters c = cluster_crowns(s, crowns, smooth, tris, n);
  VertexPool pool(g.vertices, c.position.size());
  std::set<std::array<std::uint32_t, 3>> emitted;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t t = tris[i];
    std::array<std::uint32_t, 3> q{};
    for (int k = 0; k < 3; ++k)
      q[static_cast<std::size_t>(k)] = c.of_vertex[static_cast<std::size_t>(s.triangles[t][k])];
    if (q[0] == q[1] || q[1] == q[2] || q[0] == q[2]) continue;
    std::rotate(q.begin(), std::min_element(q.begin(), q.end()),
                q.end());  // same winding, canonical start
    if (!emitted.insert(q).second) continue;
    for (const std::uint32_t j : q) {
      g.indices.push_back(pool.add(
          j, make_vertex(c.position[j], c.normal[j], s.triangle_albedo[t], s.triangle_class[t])));
      cell_box.extend(c.position[j]);
    }
  }
}

Geometry build_geometry(const FlatScene& scene, const Eigen::Vector3f& sun_dir) {
  Geometry g;
  for (const Eigen::Vector3f& v : scene.vertices) g.box.extend(v);
  if (scene.triangles.empty()) return g;
  const std::vector<Eigen::Vector3f> smooth = vegetation_normals(scene);
  const Crowns crowns = vegetation_crowns(scene);
  std::vector<std::size_t> cell_start;
  const std::vector<std::uint32_t> order =
      triangles_by_cell(scene, crowns, g.box, sun_dir, cell_start);
  VertexPool pool(g.vertices, scene.vertices.size());
  g.indices.reserve(3 * order.size());
  std::vector<std::size_t> order_first;  // per cell, into `order`
  const std::size_t cells_per_material = (cell_start.size() - 1) / kNumMaterials;
  for (std::size_t k = 0; k + 1 < cell_start.size(); ++k) {
    Cell cell;
    cell.first = g.indices.size();
    cell.material = static_cast<int>(k / cells_per_material);
    for (std::size_t i = cell_start[k]; i < cell_start[k + 1]; ++i) {
      const std::size_t t = order[i];
      const Eigen::Vector3f flat = triangle_normal(scene, t, true);
      for (int c = 0; c < 3; ++c) {
        const auto vi = static_cast<std::size_t>(scene.triangles[t][c]);
        const Eigen::Vector3f& n = is_vegetation(scene.triangle_class[t]) ? smooth[vi] : flat;
        g.indices.push_back(pool.add(
            vi,
            make_vertex(scene.vertices[vi], n, scene.triangle_albedo[t], scene.triangle_class[t])));
        cell.box.extend(scene.vertices[vi]);
      }
    }
    cell.count = static_cast<GLsizei>(g.indices.size() - cell.first);
    cell.far_first = cell.first;
    cell.far_count = cell.count;
    if (cell.count == 0) continue;
    g.cells.push_back(cell);
    order_first.push_back(cell_start[k]);
  }
  for (std::size_t k = 0; k < g.cells.size();
       ++k) {  // far ranges after all full ones, so those stay contiguous
    Cell& cell = g.cells[k];
    if (cell.material != kVegetation) continue;
    cell.far_first = g.indices.size();
    append_far_vegetation(scene, crowns, smooth, &order[order_first[k]],
                          static_cast<std::size_t>(cell.count / 3), g, cell.box);
    cell.far_count = static_cast<GLsizei>(g.indices.size() - cell.far_first);
  }
  return g;
}

// True when the box is at least partly inside the clip volume of `clip_from_world`
// (planes after Gribb & Hartmann).
bool in_frustum(const Eigen::Matrix4f& clip_from_world, const Eigen::AlignedBox3f& box) {
  for (int axis = 0; axis < 3; ++axis) {
    for (float sign : {1.0f, -1.0f}) {
      const Eigen::Vector4f plane = clip_from_world.row(3) + sign * clip_from_world.row(axis);
      Eigen::Vector3f p;  // the box corner farthest along the plane normal
      for (int i = 0; i < 3; ++i) p[i] = plane[i] >= 0.0f ? box.max()[i] : box.min()[i];
      if (plane.head<3>().dot(p) + plane[3] < 0.0f) return false;
    }
  }
  return true;
}

// A tileable RGBA value-noise texture; channel k has kNoiseCells[k] lattice cells per side.
constexpr int kNoiseSize = 256;
constexpr std::array<int, 4> kNoiseCells{64, 16, 4, 128};

std::vector<std::uint8_t> noise_texels(std::uint64_t seed) {
  std::vector<std::uint8_t> texels(4 * kNoiseSize * kNoiseSize);
  for (int k = 0; k < 4; ++k) {
    const int cells = kNoiseCells[static_cast<std::size_t>(k)];
    auto lattice = [&](int i, int j) {
      const std::uint64_t key = (static_cast<std::uint64_t>(k) << 40) ^
                                (static_cast<std::uint64_t>((i + cells) % cells) << 20) ^
                                static_cast<std::uint64_t>((j + cells) % cells);
      return static_cast<float>(splitmix64(splitmix64(seed) ^ key) >> 40) * 0x1.0p-24f;
    };
    const float scale = static_cast<float>(cells) / kNoiseSize;
    for (int y = 0; y < kNoiseSize; ++y) {
      for (int x = 0; x < kNoiseSize; ++x) {
        const float fx = (static_cast<float>(x) + 0.5f) * scale,
                    fy = (static_cast<float>(y) + 0.5f) * scale;
        const int i = static_cast<int>(fx), j = static_cast<int>(fy);
        float u = fx - static_cast<float>(i), v = fy - static_cast<float>(j);
        u = u * u * (3.0f - 2.0f * u);
        v = v * v * (3.0f - 2.0f * v);
        const float top = lattice(i, j) * (1.0f - u) + lattice(i + 1, j) * u;
        const float bottom = lattice(i, j + 1) * (1.0f - u) + lattice(i + 1, j + 1) * u;
        const float value = top * (1.0f - v) + bottom * v;
        texels[static_cast<std::size_t>(4 * (y * kNoiseSize + x) + k)] =
            static_cast<std::uint8_t>(value * 255.0f + 0.5f);
      }
    }
  }
  return texels;
}

GLuint compile_shader(GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    std::array<char, 4096> log{};
    glGetShaderInfoLog(shader, static_cast<GLsizei>(log.size()), nullptr, log.data());
    glDeleteShader(shader);
    throw std::runtime_error(std::string("Renderer: GLSL compile error: ") + log.data());
  }
  return shader;
}

GLuint link_program(const char* vs, const char* fs) {
  const GLuint v = compile_shader(GL_VERTEX_SHADER, vs);
  const GLuint f = compile_shader(GL_FRAGMENT_SHADER, fs);
  const GLuint program = glCreateProgram();
  glAttachShader(program, v);
  glAttachShader(program, f);
  glLinkProgram(program);
  glDeleteShader(v);
  glDeleteShader(f);
  GLint ok = 0;
  glGetProgramiv(program, GL_LINK_STATUS, &ok);
  if (!ok) {
    std::array<char, 4096> log{};
    glGetProgramInfoLog(program, static_cast<GLsizei>(log.size()), nullptr, log.data());
    glDeleteProgram(program);
    throw std::runtime_error(std::string("Renderer: GLSL link error: ") + log.data());
  }
  return program;
}

GLint uniform(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

void set_vec3(GLuint program, const char* name, const Eigen::Vector3f& v) {
  glUniform3f(uniform(program, name), v.x(), v.y(), v.z());
}

void set_mat4(GLuint program, const char* name, const Eigen::Matrix4f& m) {
  glUniformMatrix4fv(uniform(program, name), 1, GL_FALSE, m.data());  // Eigen is column-major
}

// Lighting derived once from the Appearance (linear RGB; sky colours in sRGB).
struct Lighting {
  Eigen::Vector3f sun_dir_world;
  Eigen::Vector3f sun_colour, sky_ambient, ground_ambient;
  Eigen::Vector3f zenith_srgb, horizon_srgb;
  float shadow_strength = 1.0f;
  float desaturate = 0.0f;
};

Lighting make_lighting(const Appearance& a) {
  Lighting l;
  const double az = a.sun_azimuth_deg * kPi / 180.0;
  const double el = a.sun_elevation_deg * kPi / 180.0;
  l.sun_dir_world =
      Eigen::Vector3d(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el))
          .cast<float>();
  const bool winter = a.season == Season::kWinter;
  const float direct = 1.0f - a.overcast;
  const float diffuse = 1.0f + 1.4f * a.overcast;
  l.sun_colour =
      (winter ? Eigen::Vector3f(0.80f, 0.80f, 0.84f) : Eigen::Vector3f(1.05f, 0.98f, 0.88f)) *
      direct;
  l.sky_ambient =
      (winter ? Eigen::Vector3f(0.36f, 0.37f, 0.40f) : Eigen::Vector3f(0.30f, 0.34f, 0.42f)) *
      diffuse;
  l.ground_ambient = 0.45f * l.sky_ambient;
  const Eigen::Vector3f grey(0.72f, 0.74f, 0.77f);
  const float cloud = std::max(a.overcast, winter ? 0.5f : 0.0f);
  l.zenith_srgb = Eigen::Vector3f(0.33f, 0.52f, 0.82f) * (1.0f - cloud) + grey * cloud;
  l.horizon_srgb = Eigen::Vector3f(0.75f, 0.83f, 0.92f) * (1.0f - cloud) + (grey * 1.08f) * cloud;
  l.shadow_strength = direct;
  l.desaturate = winter ? 0.3f : 0.15f * a.overcast;
  return l;
}

// World -> light clip space: an orthographic view along the sun direction fitted to `box`.
Eigen::Matrix4f light_clip_from_world(const Eigen::Vector3f& sun_dir,
                                      const Eigen::AlignedBox3f& box) {
  const Eigen::Vector3f helper =
      std::abs(sun_dir.z()) < 0.99f ? Eigen::Vector3f::UnitZ() : Eigen::Vector3f::UnitY();
  const Eigen::Vector3f right = helper.cross(sun_dir).normalized();
  const Eigen::Vector3f up = sun_dir.cross(right);
  Eigen::Matrix3f R;
  R.row(0) = right;
  R.row(1) = up;
  R.row(2) = sun_dir;
  Eigen::AlignedBox3f light_box;
  for (int k = 0; k < 8; ++k)
    light_box.extend(R * box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(k)));
  const Eigen::Vector3f lo = light_box.min() - Eigen::Vector3f::Constant(1.0f);
  const Eigen::Vector3f hi = light_box.max() + Eigen::Vector3f::Constant(1.0f);
  Eigen::Matrix4f M = Eigen::Matrix4f::Identity();
  for (int i = 0; i < 2; ++i) {
    M.block<1, 3>(i, 0) = 2.0f / (hi[i] - lo[i]) * R.row(i);
    M(i, 3) = -(hi[i] + lo[i]) / (hi[i] - lo[i]);
  }
  M.block<1, 3>(2, 0) = -2.0f / (hi[2] - lo[2]) * R.row(2);  // nearer the sun = smaller depth
  M(2, 3) = (hi[2] + lo[2]) / (hi[2] - lo[2]);
  return M;
}

// Camera (OpenCV) -> clip, with image row v on framebuffer row v (see the note on rows above).
Eigen::Matrix4d camera_projection(const PinholeCamera& cam, double near_m, double far_m) {
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2.0 * cam.fx_px / cam.width_px;
  P(0, 2) = 2.0 * (cam.cx_px + 0.5) / cam.width_px - 1.0;
  P(1, 1) = 2.0 * cam.fy_px / cam.height_px;
  P(1, 2) = 2.0 * (cam.cy_px + 0.5) / cam.height_px - 1.0;
  P(2, 2) = (far_m + near_m) / (far_m - near_m);
  P(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  P(3, 2) = 1.0;
  return P;
}

// World -> clip for a north-up tile whose north-west corner is (west_m, north_m); higher z is
// nearer.
Eigen::Matrix4f ortho_projection(double west_m, double north_m, double res_m, int w, int h,
                                 double z_lo, double z_hi) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  M(0, 0) = 2.0 / (res_m * w);
  M(0, 3) = -2.0 * west_m / (res_m * w) - 1.0;
  M(1, 1) = -2.0 / (res_m * h);
  M(1, 3) = 2.0 * north_m / (res_m * h) - 1.0;
  M(2, 2) = -2.0 / (z_hi - z_lo);
  M(2, 3) = 2.0 * z_hi / (z_hi - z_lo) - 1.0;
  return M.cast<float>();
}

// An off-screen framebuffer: colour (RGBA8), label (R8UI), value (R32F), depth.
struct Target {
  GLuint fbo = 0;
  std::array<GLuint, 4> buffers{};
  int width = 0, height = 0;
};

Target make_target(int w, int h) {
  Target t;
  t.width = w;
  t.height = h;
  glGenFramebuffers(1, &t.fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  glGenRenderbuffers(4, t.buffers.data());
  const std::array<GLenum, 4> formats{GL_RGBA8, GL_R8UI, GL_R32F, GL_DEPTH_COMPONENT32F};
  const std::array<GLenum, 4> slots{GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1,
                                    GL_COLOR_ATTACHMENT2, GL_DEPTH_ATTACHMENT};
  for (int i = 0; i < 4; ++i) {
    glBindRenderbuffer(GL_RENDERBUFFER, t.buffers[i]);
    glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, slots[i], GL_RENDERBUFFER, t.buffers[i]);
  }
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("Renderer: incomplete framebuffer " + std::to_string(w) + "x" +
                             std::to_string(h));
  }
  return t;
}

void select_outputs(bool colour, bool truth) {
  const GLenum none = GL_NONE;
  const std::array<GLenum, 3> bufs{colour ? GLenum{GL_COLOR_ATTACHMENT0} : none,
                                   truth ? GLenum{GL_COLOR_ATTACHMENT1} : none,
                                   truth ? GLenum{GL_COLOR_ATTACHMENT2} : none};
  glDrawBuffers(3, bufs.data());
}

void clear_target(const Eigen::Vector3f& background) {
  select_outputs(true, true);
  const std::array<GLfloat, 4> colour{background.x(), background.y(), background.z(), 1.0f};
  const std::array<GLuint, 4> no_label{};
  const std::array<GLfloat, 4> no_value{};
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, colour.data());
  glClearBufferuiv(GL_COLOR, 1, no_label.data());
  glClearBufferfv(GL_COLOR, 2, no_value.data());
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
}

}  // namespace

bool Appearance::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (season != Season::kSummer && season != Season::kAutumn && season != Season::kWinter)
    return fail("unknown season");
  if (!std::isfinite(sun_azimuth_deg) || sun_azimuth_deg < 0.0f || sun_azimuth_deg >= 360.0f) {
    return fail("sun_azimuth_deg must be in [0, 360)");
  }
  if (!std::isfinite(sun_elevation_deg) || sun_elevation_deg <= 0.0f || sun_elevation_deg > 90.0f) {
    return fail("sun_elevation_deg must be in (0, 90]");
  }
  if (!std::isfinite(overcast) || overcast < 0.0f || overcast > 1.0f)
    return fail("overcast must be in [0, 1]");
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(colour_gain[i]) || colour_gain[i] <= 0.0f || colour_gain[i] > 4.0f) {
      return fail("colour_gain components must be in (0, 4]");
    }
  }
  return true;
}

PinholeCamera PinholeCamera::from_hfov(int width_px, int height_px, double hfov_deg) {
  PinholeCamera c;
  c.width_px = width_px;
  c.height_px = height_px;
  c.fx_px = c.fy_px = 0.5 * width_px / std::tan(0.5 * hfov_deg * kPi / 180.0);
  c.cx_px = 0.5 * width_px - 0.5;
  c.cy_px = 0.5 * height_px - 0.5;
  return c;
}

struct Renderer::Impl {
  OSMesaContext context = nullptr;
  std::array<unsigned char, 4 * 8 * 8>
      context_buffer{};  // the context's own (unused) colour buffer
  Lighting lighting;
  bool see_through = false;
  std::vector<Cell> cells;
  Eigen::AlignedBox3f box;
  GLuint vao = 0, vbo = 0, ibo = 0, noise_tex = 0;
  GLuint moving_vao = 0, moving_vbo = 0;  // set_moving: flat triangles, 3 vertices each
  GLsizei moving_vertices = 0;
  std::array<GLuint, kNumMaterials> surface{};  // per material; 0 where the scene has none
  GLuint label = 0, shadow = 0, sky = 0, ground = 0;
  GLuint shadow_fbo = 0, shadow_tex = 0, ground_tex = 0;
  GLint max_size = 0;
  std::map<std::pair<int, int>, Target> targets;       // one framebuffer per size, reused
  std::vector<std::pair<float, std::size_t>> visible;  // (distance, cell), per frame
  std::vector<const void*> draw_first;                 // byte offsets into the index buffer
  std::vector<GLsizei> draw_count;

  Impl(const FlatScene& scene, const Appearance& appearance);
  ~Impl();
  void make_current();
  void upload(const Geometry& g);
  void setup_programs(const Appearance& appearance);
  void set_surface_constants(GLuint program, const Appearance& appearance);
  void setup_noise(std::uint64_t texture_seed);
  void render_shadow_map();
  void bake_ground(const Eigen::Matrix4f& light_clip, float offset_m);
  Target& target(int w, int h);
  void draw_scene(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector3f* eye = nullptr,
                  int material = -1);
  void draw_views(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector4f& value_row,
                  bool ortho, const Eigen::Vector3f& eye, bool with_sky);
  void read_outputs(int w, int h, cv::Mat& rgb, cv::Mat& labels, cv::Mat& value);
  void draw_moving();
};

Renderer::Impl::Impl(const FlatScene& scene, const Appearance& appearance) {
  std::string why;
  if (!appearance.IsValid(&why))
    throw std::invalid_argument("Renderer: invalid Appearance: " + why);
  lighting = make_lighting(appearance);
  see_through = appearance.season == Season::kWinter;
  const std::array<int, 15> attribs{OSMESA_FORMAT,
                                    OSMESA_RGBA,
                                    OSMESA_DEPTH_BITS,
                                    0,
                                    OSMESA_STENCIL_BITS,
                                    0,
                                    OSMESA_PROFILE,
                                    OSMESA_CORE_PROFILE,
                                    OSMESA_CONTEXT_MAJOR_VERSION,
                                    3,
                                    OSMESA_CONTEXT_MINOR_VERSION,
                                    3,
                                    0,
                                    0,
                                    0};
  context = OSMesaCreateContextAttribs(attribs.data(), nullptr);
  if (!context)
    throw std::runtime_error("Renderer: OSMesaCreateContextAttribs failed (OpenGL 3.3 core)");
  make_current();
  GLint viewport_max[2] = {0, 0};
  glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_size);
  glGetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport_max);
  max_size = std::min({max_size, viewport_max[0], viewport_max[1], 4096});
  const Geometry g = build_geometry(scene, lighting.sun_dir_world);
  cells = g.cells;
  box = g.box;
  upload(g);
  setup_programs(appearance);
  render_shadow_map();
}

Renderer::Impl::~Impl() {
  if (!context) return;
  make_current();
  for (auto& [size, t] : targets) {
    glDeleteRenderbuffers(4, t.buffers.data());
    glDeleteFramebuffers(1, &t.fbo);
  }
  glDeleteFramebuffers(1, &shadow_fbo);
  glDeleteTextures(1, &shadow_tex);
  glDeleteTextures(1, &ground_tex);
  for (GLuint p : surface) glDeleteProgram(p);
  for (GLuint p : {label, shadow, sky, ground}) glDeleteProgram(p);
  glDeleteBuffers(1, &vbo);
  glDeleteBuffers(1, &ibo);
  if (moving_vbo != 0) glDeleteBuffers(1, &moving_vbo);
  if (moving_vao != 0) glDeleteVertexArrays(1, &moving_vao);
  glDeleteTextures(1, &noise_tex);
  glDeleteVertexArrays(1, &vao);
  OSMesaDestroyContext(context);
}

// All rendering goes to framebuffer objects, so the context stays bound to its one 8x8 buffer
// (Mesa 22.3 crashes when a context is re-bound to a buffer of another size).
void Renderer::Impl::make_current() {
  if (!OSMesaMakeCurrent(context, context_buffer.data(), GL_UNSIGNED_BYTE, 8, 8)) {
    throw std::runtime_error("Renderer: OSMesaMakeCurrent failed");
  }
}

void Renderer::Impl::upload(const Geometry& g) {
  glGenVertexArrays(1, &vao);
  glBindVertexArray(vao);
  glGenBuffers(1, &vbo);
  glBindBuffer(GL_ARRAY_BUFFER, vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(g.vertices.size() * sizeof(Vertex)),
               g.vertices.data(), GL_STATIC_DRAW);
  glGenBuffers(1, &ibo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, ibo);  // part of the VAO's state
  glBufferData(GL_ELEMENT_ARRAY_BUFFER,
               static_cast<GLsizeiptr>(g.indices.size() * sizeof(std::uint32_t)), g.indices.data(),
               GL_STATIC_DRAW);
  const auto stride = static_cast<GLsizei>(sizeof(Vertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, albedo)));
  glEnableVertexAttribArray(3);
  glVertexAttribIPointer(3, 1, GL_UNSIGNED_INT, stride,
                         reinterpret_cast<const void*>(offsetof(Vertex, semantic_class)));
}

// The surface program of one material: kSurfaceFs with its compile-time constants.
// The scene vertex shader; with the sun's visibility per vertex for SHADOWS == 3.
std::string scene_vs(bool vertex_sun) {
  return std::string("#version 330 core\n#define VERTEX_SUN ") + (vertex_sun ? "1\n" : "0\n") +
         (vertex_sun ? kSunFs : "") + kSceneVs;
}

// shadows: 0 none, 1 the shadow map per pixel, 2 the baked ground visibility, 3 per vertex.
std::string surface_source(int material, const Appearance& appearance, int shadows) {
  std::string names;
  for (int m = 0; m < kNumMaterials; ++m)
    names += "#define " + std::string(kMaterialMacros[static_cast<std::size_t>(m)]) + " " +
             std::to_string(m) + "\n";
  return "#version 330 core\n" + names + "#define MATERIAL " +
         std::to_string(material == kWallAway ? kWall : material) + "\n#define SEASON " +
         std::to_string(static_cast<int>(appearance.season)) + "\n#define SHADOWS " +
         std::to_string(shadows) + "\n#define SEE_THROUGH " +
         (appearance.season == Season::kWinter ? "1" : "0") + "\n" + kSunFs + kSurfaceFs;
}

void Renderer::Impl::setup_programs(const Appearance& appearance) {
  auto variant = [this](std::string source) {
    if (see_through) source.insert(source.find('\n') + 1, "#define SEE_THROUGH 1\n");
    return source;
  };
  std::array<bool, kNumMaterials> present{};
  for (const Cell& c : cells) present[static_cast<std::size_t>(c.material)] = true;
  present[kMisc] = true;  // also what set_moving draws
  for (int m = 0; m < kNumMaterials; ++m) {
    if (!present[static_cast<std::size_t>(m)]) continue;
    GLuint& program = surface[static_cast<std::size_t>(m)];
    const int shadows = is_ground(m)                                         ? 2
                        : lighting.shadow_strength <= 0.0f || m == kWallAway ? 0
                        : m == kVegetation                                   ? 3
                                                                             : 1;
    program = link_program(scene_vs(shadows == 3).c_str(),
                           surface_source(m, appearance, shadows).c_str());
    set_surface_constants(program, appearance);
  }
  const std::string vs = scene_vs(false);
  label = link_program(vs.c_str(), kLabelFs);
  ground =
      link_program(vs.c_str(), (std::string("#version 330 core\n") + kSunFs + kGroundFs).c_str());
  shadow = link_program(vs.c_str(), variant(kShadowFs).c_str());
  sky = link_program(kSkyVs, kSkyFs);
  setup_noise(appearance.texture_seed);
  const Lighting& l = lighting;
  glUseProgram(sky);
  set_vec3(sky, "u_zenith", l.zenith_srgb);
  set_vec3(sky, "u_horizon", l.horizon_srgb);
  set_vec3(sky, "u_sun_dir", l.sun_dir_world);
  glUniform1f(uniform(sky, "u_sun_glow"), 0.6f * l.shadow_strength);
}

void Renderer::Impl::set_surface_constants(GLuint program, const Appearance& appearance) {
  const Lighting& l = lighting;
  glUseProgram(program);
  glUniform1ui(uniform(program, "u_seed"),
               static_cast<GLuint>(splitmix64(appearance.texture_seed) >> 32));
  set_vec3(program, "u_sun_dir", l.sun_dir_world);
  set_vec3(program, "u_sun_colour", l.sun_colour);
  set_vec3(program, "u_sky_ambient", l.sky_ambient);
  set_vec3(program, "u_ground_ambient", l.ground_ambient);
  set_vec3(program, "u_gain", appearance.colour_gain);
  glUniform1f(uniform(program, "u_desaturate"), l.desaturate);
  glUniform1f(uniform(program, "u_shadow_strength"), l.shadow_strength);
  glUniform1i(uniform(program, "u_shadow_map"), 0);
  glUniform1i(uniform(program, "u_noise"), 1);
  glUniform1i(uniform(program, "u_ground"), 2);
}

void Renderer::Impl::setup_noise(std::uint64_t texture_seed) {
  const std::vector<std::uint8_t> texels = noise_texels(texture_seed);
  glGenTextures(1, &noise_tex);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, noise_tex);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, kNoiseSize, kNoiseSize, 0, GL_RGBA, GL_UNSIGNED_BYTE,
               texels.data());
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_REPEAT);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_REPEAT);
  glActiveTexture(GL_TEXTURE0);
}

// The sun's depth pass, once per Renderer (the scene and the sun do not move).
void Renderer::Impl::render_shadow_map() {
  const float extent = std::max(box.sizes().x(), box.sizes().y());
  int size = 512;
  while (size < max_size && extent / static_cast<float>(size) > 0.1f) size *= 2;  // texel <= 0.1 m
  size = std::min(size, max_size);
  glGenTextures(1, &shadow_tex);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, shadow_tex);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, size, size, 0, GL_DEPTH_COMPONENT, GL_FLOAT,
               nullptr);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_MODE, GL_COMPARE_REF_TO_TEXTURE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_COMPARE_FUNC, GL_LEQUAL);
  glGenFramebuffers(1, &shadow_fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, shadow_fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, shadow_tex, 0);
  glDrawBuffer(GL_NONE);
  glReadBuffer(GL_NONE);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("Renderer: incomplete shadow-map framebuffer");
  }
  const Eigen::Matrix4f light_clip = light_clip_from_world(
      lighting.sun_dir_world,
      box.isEmpty() ? Eigen::AlignedBox3f(Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones()) : box);
  glViewport(0, 0, size, size);
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  if (lighting.shadow_strength > 0.0f) {
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.5f, 2.0f);
    glUseProgram(shadow);
    set_mat4(shadow, "u_clip_from_world", light_clip);
    glUniform1i(uniform(shadow, "u_noise"), 1);
    glActiveTexture(GL_TEXTURE1);
    glBindTexture(GL_TEXTURE_2D, noise_tex);
    glActiveTexture(GL_TEXTURE0);
    draw_scene(light_clip);
    glDisable(GL_POLYGON_OFFSET_FILL);
  }
  const float texel_m = (light_clip.block<1, 3>(0, 0).norm() > 0.0f)
                            ? 2.0f / light_clip.block<1, 3>(0, 0).norm() / static_cast<float>(size)
                            : 0.1f;
  for (GLuint program : surface) {
    if (program == 0) continue;
    glUseProgram(program);
    set_mat4(program, "u_light_clip", light_clip);
    glUniform1f(uniform(program, "u_shadow_offset_m"), 1.5f * texel_m);
  }
  bake_ground(light_clip, 1.5f * texel_m);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

// Texels that no ground covers (depth 1) take a covered neighbour's value, so that a bilinear
// lookup beside a wall's foot does not mix in the cleared value under the building.
void extend_into_uncovered(std::vector<std::uint32_t>& value, const std::vector<float>& depth,
                           int w, int h) {
  const std::vector<std::uint32_t> src = value;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (depth[static_cast<std::size_t>(y * w + x)] < 1.0f) continue;
      for (const auto& [dx, dy] :
           {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}}) {
        const int nx = x + dx, ny = y + dy;
        if (nx < 0 || ny < 0 || nx >= w || ny >= h ||
            depth[static_cast<std::size_t>(ny * w + nx)] >= 1.0f)
          continue;
        value[static_cast<std::size_t>(y * w + x)] = src[static_cast<std::size_t>(ny * w + nx)];
        break;
      }
    }
  }
}

// The ground's sun visibility and coarse noise seen from above (kGroundFs), once per Renderer,
// into a world-xy RGBA8 texture of >= 0.2 m texels (at 0.1 m, like the shadow map's, the bake
// took 250 ms per Renderer and the frame was slower from cache misses): the ground programs
// (most of a street frame's pixels) read it with one lookup instead of a depth-compare lookup
// (which costs llvmpipe several times more) and a noise lookup. The ground is a height field, so
// one value per xy is exact at texel scale (curb faces take the value beside them).
void Renderer::Impl::bake_ground(const Eigen::Matrix4f& light_clip, float offset_m) {
  const Eigen::AlignedBox3f b =
      box.isEmpty() ? Eigen::AlignedBox3f(Eigen::Vector3f::Zero(), Eigen::Vector3f::Ones()) : box;
  const float texel_m =
      std::max(0.2f, std::max(b.sizes().x(), b.sizes().y()) / static_cast<float>(max_size));
  const int w = std::clamp(static_cast<int>(std::ceil(b.sizes().x() / texel_m)), 1, max_size);
  const int h = std::clamp(static_cast<int>(std::ceil(b.sizes().y() / texel_m)), 1, max_size);
  glGenTextures(1, &ground_tex);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, ground_tex);
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  for (const GLenum filter : {GL_TEXTURE_MIN_FILTER, GL_TEXTURE_MAG_FILTER})
    glTexParameteri(GL_TEXTURE_2D, filter, GL_LINEAR);
  for (const GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T})
    glTexParameteri(GL_TEXTURE_2D, wrap, GL_CLAMP_TO_EDGE);
  GLuint fbo = 0, depth_rb = 0;
  glGenFramebuffers(1, &fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, ground_tex, 0);
  glGenRenderbuffers(1, &depth_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, depth_rb);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depth_rb);
  const GLenum colour = GL_COLOR_ATTACHMENT0;
  glDrawBuffers(1, &colour);
  // World -> clip: x, y onto the texture (row 0 = south), higher z nearer.
  const float sx = 1.0f / (texel_m * static_cast<float>(w)),
              sy = 1.0f / (texel_m * static_cast<float>(h));
  Eigen::Matrix4f clip = Eigen::Matrix4f::Identity();
  clip(0, 0) = 2.0f * sx;
  clip(0, 3) = -2.0f * sx * b.min().x() - 1.0f;
  clip(1, 1) = 2.0f * sy;
  clip(1, 3) = -2.0f * sy * b.min().y() - 1.0f;
  const float z_lo = b.min().z() - 1.0f, z_hi = b.max().z() + 1.0f;
  clip(2, 2) = -2.0f / (z_hi - z_lo);
  clip(2, 3) = (z_hi + z_lo) / (z_hi - z_lo);
  glViewport(0, 0, w, h);
  const std::array<GLfloat, 4> lit{1.0f, 1.0f, 1.0f, 1.0f};
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, lit.data());
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glUseProgram(ground);
  set_mat4(ground, "u_clip_from_world", clip);
  set_mat4(ground, "u_light_clip", light_clip);
  glUniform1f(uniform(ground, "u_shadow_offset_m"), offset_m);
  glUniform1f(uniform(ground, "u_shadow_strength"), lighting.shadow_strength);
  glUniform1i(uniform(ground, "u_shadow_map"), 0);
  glUniform1i(uniform(ground, "u_noise"), 1);
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, noise_tex);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, shadow_tex);
  for (const int m : {kRoad, kSidewalk, kGrass}) draw_scene(clip, nullptr, m);
  std::vector<std::uint32_t> value(static_cast<std::size_t>(w) *
                                   static_cast<std::size_t>(h));  // RGBA8 texels
  std::vector<float> depth(value.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, value.data());
  glReadPixels(0, 0, w, h, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteFramebuffers(1, &fbo);
  glDeleteRenderbuffers(1, &depth_rb);
  extend_into_uncovered(value, depth, w, h);
  glActiveTexture(GL_TEXTURE2);
  glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, value.data());
  glActiveTexture(GL_TEXTURE0);
  for (const int m : {kRoad, kSidewalk, kGrass}) {
    const GLuint program = surface[static_cast<std::size_t>(m)];
    if (program == 0) continue;
    glUseProgram(program);
    glUniform4f(uniform(program, "u_ground_map"), sx, sy, -sx * b.min().x(), -sy * b.min().y());
  }
}

Target& Renderer::Impl::target(int w, int h) {
  auto it = targets.find({w, h});
  if (it == targets.end()) it = targets.emplace(std::make_pair(w, h), make_target(w, h)).first;
  return it->second;
}

// Draws the cells of `material` (all when -1) inside the view volume in one glMultiDrawElements
// call. A perspective view gives its `eye`: nearest cells first (early depth rejection saves
// shading), vegetation beyond kLodDistance_m at the far level of detail.
void Renderer::Impl::draw_scene(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector3f* eye,
                                int material) {
  visible.clear();
  for (std::size_t k = 0; k < cells.size(); ++k) {
    if (material >= 0 && cells[k].material != material) continue;
    if (!in_frustum(clip_from_world, cells[k].box)) continue;
    visible.emplace_back(eye ? cells[k].box.exteriorDistance(*eye) : 0.0f, k);
  }
  if (eye) std::sort(visible.begin(), visible.end());
  draw_first.clear();
  draw_count.clear();
  std::size_t end = 0;
  for (const auto& [distance, k] : visible) {
    const Cell& c = cells[k];
    const bool far = eye && distance > kLodDistance_m;
    const std::size_t first = far ? c.far_first : c.first;
    const GLsizei count = far ? c.far_count : c.count;
    if (!draw_count.empty() && end == first) {
      draw_count.back() += count;
    } else {
      draw_first.push_back(reinterpret_cast<const void*>(first * sizeof(std::uint32_t)));
      draw_count.push_back(count);
    }
    end = first + static_cast<std::size_t>(count);
  }
  if (draw_first.empty()) return;
  glBindVertexArray(vao);
  glMultiDrawElements(GL_TRIANGLES, draw_count.data(), GL_UNSIGNED_INT, draw_first.data(),
                      static_cast<GLsizei>(draw_first.size()));
}

// Colour, labels and value into the bound target. In winter the labels/value come from a
// separate pass without the see-through discard, so they never depend on the appearance.
void Renderer::Impl::draw_views(const Eigen::Matrix4f& clip_from_world,
                                const Eigen::Vector4f& value_row, bool ortho,
                                const Eigen::Vector3f& eye, bool with_sky) {
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glDisable(GL_BLEND);
  // Closed meshes are counter-clockwise seen from outside and the ground is seen from above, so
  // back faces are hidden: culling them saves their rasterization. The y flip of every view
  // projection mirrors the winding (clockwise on screen).
  glFrontFace(GL_CW);
  glCullFace(GL_BACK);
  glEnable(GL_CULL_FACE);
  if (see_through) {
    select_outputs(false, true);
    glUseProgram(label);
    set_mat4(label, "u_clip_from_world", clip_from_world);
    glUniform4fv(uniform(label, "u_value_row"), 1, value_row.data());
    draw_scene(clip_from_world, ortho ? nullptr : &eye);
    if (!ortho) draw_moving();
    const GLfloat far_depth = 1.0f;
    glClearBufferfv(GL_DEPTH, 0, &far_depth);
    select_outputs(true, false);
  } else {
    select_outputs(true, true);
  }
  glActiveTexture(GL_TEXTURE1);
  glBindTexture(GL_TEXTURE_2D, noise_tex);
  glActiveTexture(GL_TEXTURE2);
  glBindTexture(GL_TEXTURE_2D, ground_tex);
  glActiveTexture(GL_TEXTURE0);
  glBindTexture(GL_TEXTURE_2D, shadow_tex);
  for (int m : kDrawOrder) {
    const GLuint program = surface[static_cast<std::size_t>(m)];
    if (program == 0) continue;
    glUseProgram(program);
    set_mat4(program, "u_clip_from_world", clip_from_world);
    glUniform4fv(uniform(program, "u_value_row"), 1, value_row.data());
    glUniform1i(uniform(program, "u_ortho"), ortho ? 1 : 0);
    set_vec3(program, "u_eye", eye);
    // The inside of a see-through canopy shows through its holes.
    const bool holes = see_through && m == kVegetation;
    if (holes) glDisable(GL_CULL_FACE);
    draw_scene(clip_from_world, ortho ? nullptr : &eye, m);
    if (m == kMisc && !ortho) draw_moving();
    if (holes) glEnable(GL_CULL_FACE);
  }
  glDisable(GL_CULL_FACE);
  if (with_sky) {  // after the scene, only where nothing was drawn (depth still 1); colour only
    select_outputs(true, false);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glUseProgram(sky);
    glBindVertexArray(vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
  }
}

void Renderer::Impl::draw_moving() {
  if (moving_vertices == 0) return;
  glBindVertexArray(moving_vao);
  glDrawArrays(GL_TRIANGLES, 0, moving_vertices);
}

void Renderer::Impl::read_outputs(int w, int h, cv::Mat& rgb, cv::Mat& labels, cv::Mat& value) {
  rgb.create(h, w, CV_8UC3);
  labels.create(h, w, CV_8U);
  value.create(h, w, CV_32F);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_BGR, GL_UNSIGNED_BYTE, rgb.data);
  glReadBuffer(GL_COLOR_ATTACHMENT1);
  glReadPixels(0, 0, w, h, GL_RED_INTEGER, GL_UNSIGNED_BYTE, labels.data);
  glReadBuffer(GL_COLOR_ATTACHMENT2);
  glReadPixels(0, 0, w, h, GL_RED, GL_FLOAT, value.data);
}

Renderer::Renderer(const FlatScene& scene, const Appearance& appearance)
    : impl_(std::make_unique<Impl>(scene, appearance)) {}

Renderer::~Renderer() = default;

CameraImage Renderer::render_camera(const Eigen::Isometry3d& T_world_camera,
                                    const PinholeCamera& cam) {
  if (cam.width_px <= 0 || cam.height_px <= 0 || cam.width_px > impl_->max_size ||
      cam.height_px > impl_->max_size || !(cam.fx_px > 0.0) || !(cam.fy_px > 0.0) ||
      !std::isfinite(cam.cx_px) || !std::isfinite(cam.cy_px)) {
    throw std::invalid_argument("Renderer::render_camera: invalid PinholeCamera");
  }
  if (!T_world_camera.matrix().allFinite())
    throw std::invalid_argument("Renderer::render_camera: non-finite pose");
  impl_->make_current();
  const Eigen::Vector3d eye = T_world_camera.translation();
  double far_m = 1.0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d corner =
        impl_->box.isEmpty()
            ? eye
            : impl_->box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(k)).cast<double>();
    far_m = std::max(far_m, (corner - eye).norm() + 1.0);
  }
  const Eigen::Matrix4d T_camera_world = T_world_camera.inverse().matrix();
  const Eigen::Matrix4f clip = (camera_projection(cam, 0.05, far_m) * T_camera_world).cast<float>();
  Target& t = impl_->target(cam.width_px, cam.height_px);
  glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  glViewport(0, 0, t.width, t.height);
  clear_target(Eigen::Vector3f::Zero());
  glUseProgram(impl_->sky);
  const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
  Eigen::Matrix3f K_inv = Eigen::Matrix3f::Identity();
  K_inv.row(0) << static_cast<float>(1.0 / cam.fx_px), 0.0f,
      static_cast<float>(-cam.cx_px / cam.fx_px);
  K_inv.row(1) << 0.0f, static_cast<float>(1.0 / cam.fy_px),
      static_cast<float>(-cam.cy_px / cam.fy_px);
  const Eigen::Matrix3f world_from_pixel = R * K_inv;
  glUniformMatrix3fv(uniform(impl_->sky, "u_world_from_pixel"), 1, GL_FALSE,
                     world_from_pixel.data());
  glUniform2f(uniform(impl_->sky, "u_viewport_px"), static_cast<float>(cam.width_px),
              static_cast<float>(cam.height_px));
  impl_->draw_views(clip, T_camera_world.row(2).cast<float>(), false, eye.cast<float>(), true);
  CameraImage out;
  impl_->read_outputs(cam.width_px, cam.height_px, out.rgb, out.labels, out.depth_m);
  return out;
}

void Renderer::set_moving(const FlatScene& moving) {
  Impl& im = *impl_;
  im.make_current();
  std::vector<Vertex> vertices;
  vertices.reserve(3 * moving.triangles.size());
  for (std::size_t t = 0; t < moving.triangles.size(); ++t) {
    const Eigen::Vector3f n = triangle_normal(moving, t, true);
    for (int c = 0; c < 3; ++c) {
      vertices.push_back(
          make_vertex(moving.vertices[static_cast<std::size_t>(moving.triangles[t][c])], n,
                      moving.triangle_albedo[t], moving.triangle_class[t]));
    }
  }
  if (im.moving_vao == 0) {
    glGenVertexArrays(1, &im.moving_vao);
    glBindVertexArray(im.moving_vao);
    glGenBuffers(1, &im.moving_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, im.moving_vbo);
    const auto stride = static_cast<GLsizei>(sizeof(Vertex));
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(Vertex, position)));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(Vertex, normal)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<const void*>(offsetof(Vertex, albedo)));
    glEnableVertexAttribArray(3);
    glVertexAttribIPointer(3, 1, GL_UNSIGNED_INT, stride,
                           reinterpret_cast<const void*>(offsetof(Vertex, semantic_class)));
  }
  glBindVertexArray(im.moving_vao);
  glBindBuffer(GL_ARRAY_BUFFER, im.moving_vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices.size() * sizeof(Vertex)),
               vertices.data(), GL_DYNAMIC_DRAW);
  im.moving_vertices = static_cast<GLsizei>(vertices.size());
}

Renderer::Ortho Renderer::render_ortho(const AerialGrid& grid) {
  if (grid.width_px <= 0 || grid.height_px <= 0 || !(grid.resolution_m > 0.0) ||
      !std::isfinite(grid.origin_x_m) || !std::isfinite(grid.origin_y_m)) {
    throw std::invalid_argument("Renderer::render_ortho: invalid AerialGrid");
  }
  impl_->make_current();
  const double z_lo = impl_->box.isEmpty() ? -1.0 : impl_->box.min().z() - 1.0;
  const double z_hi = impl_->box.isEmpty() ? 1.0 : impl_->box.max().z() + 1.0;
  Ortho out;
  out.rgb.create(grid.height_px, grid.width_px, CV_8UC3);
  out.labels.create(grid.height_px, grid.width_px, CV_8U);
  out.height_m.create(grid.height_px, grid.width_px, CV_32F);
  const int tile = impl_->max_size;
  for (int r0 = 0; r0 < grid.height_px; r0 += tile) {
    for (int c0 = 0; c0 < grid.width_px; c0 += tile) {
      const int w = std::min(tile, grid.width_px - c0);
      const int h = std::min(tile, grid.height_px - r0);
      const Eigen::Matrix4f clip = ortho_projection(grid.origin_x_m + c0 * grid.resolution_m,
                                                    grid.origin_y_m - r0 * grid.resolution_m,
                                                    grid.resolution_m, w, h, z_lo, z_hi);
      Target& t = impl_->target(w, h);
      glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
      glViewport(0, 0, w, h);
      clear_target(Eigen::Vector3f::Zero());
      impl_->draw_views(clip, Eigen::Vector4f(0.0f, 0.0f, 1.0f, 0.0f), true,
                        Eigen::Vector3f::Zero(), false);
      cv::Mat rgb, labels, height;
      impl_->read_outputs(w, h, rgb, labels, height);
      const cv::Rect roi(c0, r0, w, h);
      rgb.copyTo(out.rgb(roi));
      labels.copyTo(out.labels(roi));
      height.copyTo(out.height_m(roi));
    }
  }
  return out;
}

}  // namespace sim
