// sim::Renderer: drawing a camera or an ortho view of the uploaded scene (the cells in the view
// volume, one program per material, the moving actors, the sky) and reading its outputs back.
// What is made once per Renderer is in render_setup.cpp and render_sun.cpp.
#include "sim/renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "render_impl.hpp"
#include "render_projection.hpp"
#include "ugvreg/check.hpp"

namespace sim {
using namespace render;  // NOLINT(build/namespaces): the renderer's internals, in this file only
namespace {

// Colour-pass order: what stands on the ground first (it hides the ground far more often than the
// ground hides it), so the early depth test skips most shading of hidden surfaces.
constexpr std::array<int, kNumMaterials> kDrawOrder{kMisc, kVegetation, kWall, kWallAway,
                                                    kRoof, kSidewalk,   kRoad, kGrass};

}  // namespace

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
    draw_truth(clip_from_world, value_row, ortho, eye);
    select_outputs(true, false);
  } else {
    select_outputs(true, true);
  }
  draw_surfaces(clip_from_world, value_row, ortho, eye);
  glDisable(GL_CULL_FACE);
  if (with_sky) draw_sky();
}

// Labels and value only (the label program), then the depth cleared for the colour pass.
void Renderer::Impl::draw_truth(const Eigen::Matrix4f& clip_from_world,
                                const Eigen::Vector4f& value_row, bool ortho,
                                const Eigen::Vector3f& eye) {
  select_outputs(false, true);
  glUseProgram(label);
  set_mat4(label, "u_clip_from_world", clip_from_world);
  glUniform4fv(uniform(label, "u_value_row"), 1, value_row.data());
  draw_scene(clip_from_world, ortho ? nullptr : &eye);
  if (!ortho) draw_moving();
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
}

// Every material's cells with its surface program, in kDrawOrder; the moving actors with kMisc.
void Renderer::Impl::draw_surfaces(const Eigen::Matrix4f& clip_from_world,
                                   const Eigen::Vector4f& value_row, bool ortho,
                                   const Eigen::Vector3f& eye) {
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
}

// After the scene, only where nothing was drawn (depth still 1); colour only.
void Renderer::Impl::draw_sky() {
  select_outputs(true, false);
  glDepthFunc(GL_LEQUAL);
  glDepthMask(GL_FALSE);
  glUseProgram(sky);
  glBindVertexArray(vao);
  glDrawArrays(GL_TRIANGLES, 0, 3);
  glDepthMask(GL_TRUE);
  glDepthFunc(GL_LESS);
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
    throw ugvreg::ConfigError("Renderer::render_camera: invalid PinholeCamera");
  }
  if (!T_world_camera.matrix().allFinite())
    throw ugvreg::ConfigError("Renderer::render_camera: non-finite pose");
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
    set_vertex_layout();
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
    throw ugvreg::ConfigError("Renderer::render_ortho: invalid AerialGrid");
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
