// The GLSL 330 core sources of sim::Renderer and the #defines that specialise them per material,
// season and shadow mode (render_shaders.hpp returns each program's complete text).
#include "render_shaders.hpp"

#include <array>
#include <string>

#include "render_geometry.hpp"

namespace sim::render {
namespace {

// Pixel rows: every projection flips y so that framebuffer row r (from the bottom, which
// glReadPixels returns first) is image row r (from the top). Triangle winding is therefore
// mirrored: camera and ortho views cull back faces with glFrontFace(GL_CW) (see draw_views in
// renderer.cpp).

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
// (see Material in render_geometry.hpp): MATERIAL, SEASON (0 summer, 1 autumn, 2 winter), SHADOWS
// and SEE_THROUGH are compile-time constants (see surface_fs), because llvmpipe runs every branch
// of an if for every 8-pixel SIMD block: per-class branches made each pixel pay for all materials,
// and a shader that may discard loses the early depth test (only the winter vegetation may
// discard). Classes that cover few pixels share the M_MISC program and its branches (each program
// costs ~50 ms of LLVM compilation per Renderer when the Mesa shader cache is cold). All materials
// share one tileable noise texture (R 0.125 m, G 0.5 m, B 2 m, A 0.0625 m lattices at the fine
// scale; ×25 at the coarse scale); a material that does not read the coarse scale gets no second
// lookup (dead code).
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

constexpr std::array<const char*, kNumMaterials> kMaterialMacros{
    "M_MISC", "M_ROAD", "M_SIDEWALK", "M_GRASS", "M_WALL", "M_WALL_AWAY", "M_ROOF", "M_VEGETATION"};

}  // namespace

std::string scene_vs(bool vertex_sun) {
  return std::string("#version 330 core\n#define VERTEX_SUN ") + (vertex_sun ? "1\n" : "0\n") +
         (vertex_sun ? kSunFs : "") + kSceneVs;
}

std::string surface_fs(int material, const Appearance& appearance, int shadows) {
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

std::string label_fs() { return kLabelFs; }

std::string shadow_fs(bool see_through) {
  std::string source = kShadowFs;
  if (see_through) source.insert(source.find('\n') + 1, "#define SEE_THROUGH 1\n");
  return source;
}

std::string ground_fs() { return std::string("#version 330 core\n") + kSunFs + kGroundFs; }

std::string sky_vs() { return kSkyVs; }

std::string sky_fs() { return kSkyFs; }

}  // namespace sim::render
