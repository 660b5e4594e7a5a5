#pragma once
// Mathematical constants and angle conversions, written once for both libraries (M_PI is POSIX,
// not standard C++, and float code needs its own rounding of pi).

namespace ugvreg {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kTwoPi = 6.28318530717958647692;  // == 2.0 * kPi exactly
inline constexpr float kPiF = 3.14159265f;                // == static_cast<float>(kPi)

inline constexpr double kRadPerDegree = kPi / 180.0;
// An azimuth in hundredths of a degree (the Velodyne packet unit) times this is in radians.
inline constexpr double kRadPerCentidegree = kPi / 18000.0;

// deg * kPi / 180 and rad * 180 / kPi, in that order of operations (multiplying by a
// precomputed kPi / 180 can differ in the last bit, so call sites keep the form they have).
constexpr double deg_to_rad(double deg) { return deg * kPi / 180.0; }
constexpr double rad_to_deg(double rad) { return rad * 180.0 / kPi; }

static_assert(kTwoPi == 2.0 * kPi);
static_assert(kPiF == static_cast<float>(kPi));

}  // namespace ugvreg
