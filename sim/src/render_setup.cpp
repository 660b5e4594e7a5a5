// What a sim::Renderer makes once: the OSMesa context, the scene's vertex and index buffers, one
// program per material with its constant uniforms, and the noise texture.
#include <algorithm>
#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "render_impl.hpp"
#include "render_shaders.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/rng.hpp"

namespace sim {
using namespace render;  // NOLINT(build/namespaces): the renderer's internals, in this file only

Renderer::Impl::Impl(const FlatScene& scene, const Appearance& appearance) {
  ugvreg::validate(appearance, "Renderer: invalid Appearance");
  lighting = make_lighting(appearance);
  see_through = appearance.season == Season::kWinter;
  context = create_context();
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
  set_vertex_layout();
}

void Renderer::Impl::setup_programs(const Appearance& appearance) {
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
    program =
        link_program(scene_vs(shadows == 3).c_str(), surface_fs(m, appearance, shadows).c_str());
    set_surface_constants(program, appearance);
  }
  const std::string vs = scene_vs(false);
  label = link_program(vs.c_str(), label_fs().c_str());
  ground = link_program(vs.c_str(), ground_fs().c_str());
  shadow = link_program(vs.c_str(), shadow_fs(see_through).c_str());
  sky = link_program(sky_vs().c_str(), sky_fs().c_str());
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
               static_cast<GLuint>(ugvreg::splitmix64(appearance.texture_seed) >> 32));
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
  set_sampling(GL_LINEAR, GL_REPEAT);
  glActiveTexture(GL_TEXTURE0);
}

}  // namespace sim
