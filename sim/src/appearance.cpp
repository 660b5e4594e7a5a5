// Appearance::IsValid: the documented ranges of sim::Appearance (sim/appearance.hpp).
#include "sim/appearance.hpp"

#include <cmath>
#include <string>

namespace sim {

bool Appearance::IsValid(std::string* why) const {
  auto fail = [why](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (season != Season::kSummer && season != Season::kAutumn && season != Season::kWinter)
    return fail("unknown season");
  if (!std::isfinite(sun_azimuth_deg) || sun_azimuth_deg < 0.0f || sun_azimuth_deg >= 360.0f) {
    return fail("sun_azimuth_deg must be in [0, 360)");
  }
  if (!std::isfinite(sun_elevation_deg) || sun_elevation_deg <= 0.0f || sun_elevation_deg > 90.0f) {
    return fail("sun_elevation_deg must be in (0, 90]");
  }
  if (!std::isfinite(overcast) || overcast < 0.0f || overcast > 1.0f)
    return fail("overcast must be in [0, 1]");
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(colour_gain[i]) || colour_gain[i] <= 0.0f || colour_gain[i] > 4.0f) {
      return fail("colour_gain components must be in (0, 4]");
    }
  }
  return true;
}

}  // namespace sim
