// The lighting of an Appearance (sun direction and colour, ambient, sky colours, shadow strength,
// desaturation) and the procedural noise texture its texture_seed selects.
#include "render_appearance.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "ugvreg/constants.hpp"
#include "ugvreg/rng.hpp"

namespace sim::render {
namespace {

// Channel k of the noise texture has kNoiseCells[k] lattice cells per side.
constexpr std::array<int, 4> kNoiseCells{64, 16, 4, 128};

}  // namespace

Lighting make_lighting(const Appearance& a) {
  Lighting l;
  const double az = ugvreg::deg_to_rad(a.sun_azimuth_deg);
  const double el = ugvreg::deg_to_rad(a.sun_elevation_deg);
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

std::vector<std::uint8_t> noise_texels(std::uint64_t seed) {
  std::vector<std::uint8_t> texels(4 * kNoiseSize * kNoiseSize);
  for (int k = 0; k < 4; ++k) {
    const int cells = kNoiseCells[static_cast<std::size_t>(k)];
    auto lattice = [&](int i, int j) {
      const std::uint64_t key = (static_cast<std::uint64_t>(k) << 40) ^
                                (static_cast<std::uint64_t>((i + cells) % cells) << 20) ^
                                static_cast<std::uint64_t>((j + cells) % cells);
      return static_cast<float>(ugvreg::splitmix64(ugvreg::splitmix64(seed) ^ key) >> 40) *
             0x1.0p-24f;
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

}  // namespace sim::render
