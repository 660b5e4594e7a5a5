#pragma once
// What an Appearance becomes in sim::Renderer (internal to sim/src/render*.cpp): the lighting
// constants of the shaders and the procedural noise texture all materials sample.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sim/appearance.hpp"

namespace sim::render {

// Lighting derived once from the Appearance (linear RGB; sky colours in sRGB).
struct Lighting {
  Eigen::Vector3f sun_dir_world;
  Eigen::Vector3f sun_colour, sky_ambient, ground_ambient;
  Eigen::Vector3f zenith_srgb, horizon_srgb;
  float shadow_strength = 1.0f;
  float desaturate = 0.0f;
};

Lighting make_lighting(const Appearance& a);

// A tileable RGBA value-noise texture of kNoiseSize² texels (RGBA8, row-major); channel k has
// 64, 16, 4 and 128 lattice cells per side (R, G, B, A).
constexpr int kNoiseSize = 256;
std::vector<std::uint8_t> noise_texels(std::uint64_t seed);

}  // namespace sim::render
