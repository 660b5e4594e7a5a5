#pragma once
// The site's terrain: a smooth height field under the whole site (roads, sidewalks, lawns and
// building bases follow it; parked objects stand on it). A sum of a few long plane waves, so its
// height and gradient are exact and cheap everywhere. Flat (no waves) by default: z = 0.
// docs/SCENES.md, "Terrain".

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace sim {

struct TerrainWave {
  double amplitude_m = 0.0;
  Eigen::Vector2d wavenumber_per_m{0.0, 0.0};  // 2 pi / wavelength along the wave's direction
  double phase_rad = 0.0;
};

struct Terrain {
  std::vector<TerrainWave> waves;  // empty: flat at z = 0

  bool flat() const { return waves.empty(); }
  // height(p) = sum of amplitude * sin(k . p + phase).
  double height(const Eigen::Vector2d& p_m) const;
  float height(const Eigen::Vector2f& p_m) const {
    return static_cast<float>(height(Eigen::Vector2d(p_m.cast<double>())));
  }
  Eigen::Vector2d gradient(const Eigen::Vector2d& p_m) const;  // dz/dx, dz/dy
  // The largest grade |gradient| can reach anywhere: sum of amplitude * |k| (an upper bound).
  double max_grade() const;
  // A frame on the surface at xy: origin on the terrain, z along its normal, x along the
  // heading `yaw_rad` projected onto the surface. For flat terrain exactly the yaw rotation.
  Eigen::Isometry3d frame_on_surface(const Eigen::Vector2d& p_m, double yaw_rad,
                                     double z_offset_m = 0.0) const;
};

// Three waves of wavelength 0.5 to 1.2 site sizes in seeded directions, scaled so that the grade
// never exceeds max_grade (0.1 = 10 %). max_grade 0 gives flat terrain.
Terrain make_terrain(std::uint64_t seed, double max_grade, double size_m);

// The rotation of a body frame standing on a plane of gradient g (dz/dx, dz/dy) facing
// `yaw_rad`: z along the plane's normal, x along the heading projected onto the plane. Its
// ZYX Euler angles are yaw, pitch = -atan(g . u), roll = atan((g . v) cos(pitch)) with u the
// heading and v its left normal.
Eigen::Matrix3d rotation_on_slope(const Eigen::Vector2d& gradient, double yaw_rad);

}  // namespace sim
