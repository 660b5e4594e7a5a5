// World -> clip matrices of sim::Renderer's views, the frustum test, and PinholeCamera.
#include "render_projection.hpp"

#include <cmath>

#include "ugvreg/constants.hpp"

namespace sim::render {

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

}  // namespace sim::render

namespace sim {

PinholeCamera PinholeCamera::from_hfov(int width_px, int height_px, double hfov_deg) {
  PinholeCamera c;
  c.width_px = width_px;
  c.height_px = height_px;
  c.fx_px = c.fy_px = 0.5 * width_px / std::tan(ugvreg::deg_to_rad(0.5 * hfov_deg));
  c.cx_px = 0.5 * width_px - 0.5;
  c.cy_px = 0.5 * height_px - 0.5;
  return c;
}

}  // namespace sim
