#pragma once
// World -> clip matrices of sim::Renderer's views (internal to sim/src/render*.cpp): the camera,
// the north-up aerial tiles, the sun's shadow map and the ground bake; and the frustum test.
// Pixel rows: every projection flips y so that framebuffer row r (from the bottom, which
// glReadPixels returns first) is image row r (from the top).

#include <Eigen/Geometry>

#include "sim/renderer.hpp"

namespace sim::render {

// True when the box is at least partly inside the clip volume of `clip_from_world`
// (planes after Gribb & Hartmann).
bool in_frustum(const Eigen::Matrix4f& clip_from_world, const Eigen::AlignedBox3f& box);

// World -> light clip space: an orthographic view along the sun direction fitted to `box`.
Eigen::Matrix4f light_clip_from_world(const Eigen::Vector3f& sun_dir,
                                      const Eigen::AlignedBox3f& box);

// Camera (OpenCV) -> clip, with image row v on framebuffer row v.
Eigen::Matrix4d camera_projection(const PinholeCamera& cam, double near_m, double far_m);

// World -> clip for a north-up tile whose north-west corner is (west_m, north_m); higher z is
// nearer.
Eigen::Matrix4f ortho_projection(double west_m, double north_m, double res_m, int w, int h,
                                 double z_lo, double z_hi);

}  // namespace sim::render
