#include "sim/terrain.hpp"

#include <cmath>

#include "sim/rng.hpp"
#include "ugvreg/constants.hpp"

namespace sim {

double Terrain::height(const Eigen::Vector2d& p_m) const {
  double z = 0.0;
  for (const TerrainWave& w : waves)
    z += w.amplitude_m * std::sin(w.wavenumber_per_m.dot(p_m) + w.phase_rad);
  return z;
}

Eigen::Vector2d Terrain::gradient(const Eigen::Vector2d& p_m) const {
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  for (const TerrainWave& w : waves)
    g += w.amplitude_m * std::cos(w.wavenumber_per_m.dot(p_m) + w.phase_rad) * w.wavenumber_per_m;
  return g;
}

double Terrain::max_grade() const {
  double g = 0.0;
  for (const TerrainWave& w : waves) g += std::abs(w.amplitude_m) * w.wavenumber_per_m.norm();
  return g;
}

Eigen::Matrix3d rotation_on_slope(const Eigen::Vector2d& gradient, double yaw_rad) {
  const Eigen::Vector2d u(std::cos(yaw_rad), std::sin(yaw_rad));
  const Eigen::Vector3d z = Eigen::Vector3d(-gradient.x(), -gradient.y(), 1.0).normalized();
  const Eigen::Vector3d x =
      Eigen::Vector3d(u.x(), u.y(), gradient.dot(u)).normalized();  // in the plane
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return R;
}

Eigen::Isometry3d Terrain::frame_on_surface(const Eigen::Vector2d& p_m, double yaw_rad,
                                            double z_offset_m) const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = flat() ? Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix()
                      : rotation_on_slope(gradient(p_m), yaw_rad);
  T.translation() << p_m.x(), p_m.y(), height(p_m) + z_offset_m;
  return T;
}

Terrain make_terrain(std::uint64_t seed, double max_grade, double size_m) {
  Terrain t;
  if (!(max_grade > 0.0)) return t;
  Rng rng(hash_combine(seed, 0x7E22A1));
  double bound = 0.0;
  for (int k = 0; k < 3; ++k) {
    TerrainWave w;
    const double wavelength = size_m * rng.uniform(0.5, 1.2);
    const double direction = rng.uniform(0.0, ugvreg::kTwoPi);
    w.wavenumber_per_m =
        (ugvreg::kTwoPi / wavelength) * Eigen::Vector2d(std::cos(direction), std::sin(direction));
    w.phase_rad = rng.uniform(0.0, ugvreg::kTwoPi);
    w.amplitude_m = rng.uniform(0.5, 1.0);
    bound += w.amplitude_m * w.wavenumber_per_m.norm();
    t.waves.push_back(w);
  }
  for (TerrainWave& w : t.waves) w.amplitude_m *= max_grade / bound;
  return t;
}

}  // namespace sim
