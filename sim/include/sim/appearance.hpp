#pragma once
// What differs between the UAV flight (T0) and the UGV mission (T1): season, sun, cloud cover,
// camera colour response and the seed of the procedural textures. Appearance changes only
// colours; label maps and depth never depend on it.

#include <Eigen/Core>
#include <cstdint>
#include <string>

namespace sim {

enum class Season { kSummer, kAutumn, kWinter };

struct Appearance {
  Season season = Season::kSummer;  // autumn: orange/brown canopy; winter: leafless see-through
                                    // canopy, brown grass, greyer light
  float sun_azimuth_deg = 135.0f;   // direction towards the sun, clockwise from north, [0, 360)
  float sun_elevation_deg = 45.0f;  // above the horizon, (0, 90]
  float overcast = 0.0f;            // 0 clear sky .. 1 fully diffuse light, no shadows
  Eigen::Vector3f colour_gain{1.0f, 1.0f, 1.0f};  // per-channel RGB camera gain, (0, 4]
  std::uint64_t texture_seed = 1;                 // shifts the procedural textures

  // False (with the reason in *why when given) for out-of-range or non-finite values.
  bool IsValid(std::string* why = nullptr) const;
};

}  // namespace sim
