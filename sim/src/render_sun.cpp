// The sun's light, computed once per sim::Renderer (the scene and the sun do not move): the
// shadow map, and the ground's sun visibility baked into a world-xy texture.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <utility>
#include <vector>

#include "render_impl.hpp"
#include "render_projection.hpp"

namespace sim {
using namespace render;  // NOLINT(build/namespaces): the renderer's internals, in this file only
namespace {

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

// World -> clip of the ground bake: x, y onto the texture (row 0 = south; sx, sy: its size in
// texture coordinates per metre) from the south-west corner of `b`, higher z nearer.
Eigen::Matrix4f ground_clip_from_world(const Eigen::AlignedBox3f& b, float sx, float sy) {
  Eigen::Matrix4f clip = Eigen::Matrix4f::Identity();
  clip(0, 0) = 2.0f * sx;
  clip(0, 3) = -2.0f * sx * b.min().x() - 1.0f;
  clip(1, 1) = 2.0f * sy;
  clip(1, 3) = -2.0f * sy * b.min().y() - 1.0f;
  const float z_lo = b.min().z() - 1.0f, z_hi = b.max().z() + 1.0f;
  clip(2, 2) = -2.0f / (z_hi - z_lo);
  clip(2, 3) = (z_hi + z_lo) / (z_hi - z_lo);
  return clip;
}

// A framebuffer, bound, that draws into `colour_tex` (w x h) with a depth renderbuffer of its own.
struct BakeTarget {
  GLuint fbo = 0, depth_rb = 0;
};
BakeTarget bind_bake_target(GLuint colour_tex, int w, int h) {
  BakeTarget t;
  glGenFramebuffers(1, &t.fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, colour_tex, 0);
  glGenRenderbuffers(1, &t.depth_rb);
  glBindRenderbuffer(GL_RENDERBUFFER, t.depth_rb);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT32F, w, h);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, t.depth_rb);
  const GLenum colour = GL_COLOR_ATTACHMENT0;
  glDrawBuffers(1, &colour);
  return t;
}

// The bound w x h bake's RGBA8 texels, extended into the texels no ground covers.
std::vector<std::uint32_t> read_ground_texels(int w, int h) {
  std::vector<std::uint32_t> value(static_cast<std::size_t>(w) *
                                   static_cast<std::size_t>(h));  // RGBA8 texels
  std::vector<float> depth(value.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_COLOR_ATTACHMENT0);
  glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, value.data());
  glReadPixels(0, 0, w, h, GL_DEPTH_COMPONENT, GL_FLOAT, depth.data());
  extend_into_uncovered(value, depth, w, h);
  return value;
}

}  // namespace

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
  set_sampling(GL_LINEAR, GL_CLAMP_TO_EDGE);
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

// The ground's sun visibility and coarse noise seen from above (kGroundFs, render_shaders.cpp),
// once per Renderer, into a world-xy RGBA8 texture of >= 0.2 m texels (at 0.1 m, like the shadow
// map's, the bake took 250 ms per Renderer and the frame was slower from cache misses): the
// ground programs (most of a street frame's pixels) read it with one lookup instead of a
// depth-compare lookup (which costs llvmpipe several times more) and a noise lookup. The ground
// is a height field, so one value per xy is exact at texel scale (curb faces take the value
// beside them).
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
  set_sampling(GL_LINEAR, GL_CLAMP_TO_EDGE);
  const BakeTarget bake = bind_bake_target(ground_tex, w, h);
  const float sx = 1.0f / (texel_m * static_cast<float>(w)),
              sy = 1.0f / (texel_m * static_cast<float>(h));
  const Eigen::Matrix4f clip = ground_clip_from_world(b, sx, sy);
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
  const std::vector<std::uint32_t> value = read_ground_texels(w, h);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glDeleteFramebuffers(1, &bake.fbo);
  glDeleteRenderbuffers(1, &bake.depth_rb);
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

}  // namespace sim
