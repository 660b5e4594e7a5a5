#pragma once
// The state behind sim::Renderer (internal to sim/src/render*.cpp): the OSMesa context, the
// scene's buffers, one program per material, the shadow map and the baked ground. Its member
// functions are defined in three files: render_setup.cpp (what is made once per Renderer),
// render_sun.cpp (the shadow map and the ground bake) and renderer.cpp (drawing each view).

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

#include "render_appearance.hpp"
#include "render_geometry.hpp"
#include "render_gl.hpp"
#include "sim/renderer.hpp"

namespace sim {

struct Renderer::Impl {
  OSMesaContext context = nullptr;
  std::array<unsigned char, 4 * 8 * 8>
      context_buffer{};  // the context's own (unused) colour buffer
  render::Lighting lighting;
  bool see_through = false;
  std::vector<render::Cell> cells;
  Eigen::AlignedBox3f box;
  GLuint vao = 0, vbo = 0, ibo = 0, noise_tex = 0;
  GLuint moving_vao = 0, moving_vbo = 0;  // set_moving: flat triangles, 3 vertices each
  GLsizei moving_vertices = 0;
  std::array<GLuint, render::kNumMaterials> surface{};  // per material; 0 where the scene has none
  GLuint label = 0, shadow = 0, sky = 0, ground = 0;
  GLuint shadow_fbo = 0, shadow_tex = 0, ground_tex = 0;
  GLint max_size = 0;
  std::map<std::pair<int, int>, render::Target> targets;  // one framebuffer per size, reused
  std::vector<std::pair<float, std::size_t>> visible;     // (distance, cell), per frame
  std::vector<const void*> draw_first;                    // byte offsets into the index buffer
  std::vector<GLsizei> draw_count;

  // Once per Renderer (render_setup.cpp): the context, the buffers, the programs, the noise.
  Impl(const FlatScene& scene, const Appearance& appearance);
  ~Impl();
  void make_current();
  void upload(const render::Geometry& g);
  void setup_programs(const Appearance& appearance);
  void set_surface_constants(GLuint program, const Appearance& appearance);
  void setup_noise(std::uint64_t texture_seed);
  // Once per Renderer (render_sun.cpp): the shadow map and the ground's baked sun visibility.
  void render_shadow_map();
  void bake_ground(const Eigen::Matrix4f& light_clip, float offset_m);
  // Per view (renderer.cpp).
  render::Target& target(int w, int h);
  void draw_scene(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector3f* eye = nullptr,
                  int material = -1);
  void draw_views(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector4f& value_row,
                  bool ortho, const Eigen::Vector3f& eye, bool with_sky);
  void draw_truth(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector4f& value_row,
                  bool ortho, const Eigen::Vector3f& eye);
  void draw_surfaces(const Eigen::Matrix4f& clip_from_world, const Eigen::Vector4f& value_row,
                     bool ortho, const Eigen::Vector3f& eye);
  void draw_sky();
  void read_outputs(int w, int h, cv::Mat& rgb, cv::Mat& labels, cv::Mat& value);
  void draw_moving();
};

}  // namespace sim
