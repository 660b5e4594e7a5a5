#pragma once
// The Velodyne HDL-32E's published specification, written once for the simulator that models
// the sensor (sim/hdl32e.hpp) and the localizer that decodes its packets (localizer/
// velodyne_pcap.hpp): the laser count, the beam table, the ring order and the firing timing
// (HDL-32E user manual, "Laser firing sequence" and "Vertical angles"; the table equals the ROS
// velodyne driver's 32db.yaml). docs/METHOD.md lists the same facts for readers.
//
// The packet layout (12 blocks of 32 returns, 2 mm distance unit, the return-mode byte) stays on
// each side of the file format on purpose: the simulator's pcap writer and the localizer's
// reader are independent implementations of it, checked against each other and against the
// hand-decoded bytes of tests/test_pcap.cpp.

#include <array>
#include <cmath>
#include <cstdint>

namespace ugvreg::hdl32e {

inline constexpr int kNumLasers = 32;
inline constexpr double kFiringCycle_s = 46.080e-6;  // all 32 lasers, one firing
inline constexpr double kLaserSlot_s = 1.152e-6;     // lasers fire in pairs, one slot each

// Vertical corrections, degrees, indexed by laser id (= firing order).
inline constexpr std::array<float, kNumLasers> kElevationsDeg{
    -30.67f, -9.33f, -29.33f, -8.00f, -28.00f, -6.67f, -26.67f, -5.33f,
    -25.33f, -4.00f, -24.00f, -2.67f, -22.67f, -1.33f, -21.33f, 0.00f,
    -20.00f, 1.33f,  -18.67f, 2.67f,  -17.33f, 4.00f,  -16.00f, 5.33f,
    -14.67f, 6.67f,  -13.33f, 8.00f,  -12.00f, 9.33f,  -10.67f, 10.67f};

// The ring of a laser is its elevation rank, 0 = lowest, as the ROS driver numbers them (ties
// cannot occur in this table).
constexpr std::array<std::uint16_t, kNumLasers> make_ring_of_laser() {
  std::array<std::uint16_t, kNumLasers> ring{};
  for (std::size_t l = 0; l < ring.size(); ++l) {
    for (const float e : kElevationsDeg)
      ring[l] = static_cast<std::uint16_t>(ring[l] + (e < kElevationsDeg[l]));
  }
  return ring;
}
inline constexpr std::array<std::uint16_t, kNumLasers> kRingOfLaser = make_ring_of_laser();

constexpr std::array<int, kNumLasers> make_laser_of_ring() {
  std::array<int, kNumLasers> laser{};
  for (int l = 0; l < kNumLasers; ++l) laser[kRingOfLaser[static_cast<std::size_t>(l)]] = l;
  return laser;
}
inline constexpr std::array<int, kNumLasers> kLaserOfRing = make_laser_of_ring();

static_assert(kRingOfLaser[0] == 0 && kRingOfLaser[31] == 31 && kRingOfLaser[1] == 16);
static_assert(kLaserOfRing[kRingOfLaser[7]] == 7);

// Firings per revolution = round(1 / (rotation_hz * 46.08 us)): 2170 at 10 Hz.
inline int firings_per_revolution(double rotation_hz) {
  return static_cast<int>(std::lround(1.0 / (rotation_hz * kFiringCycle_s)));
}

// Time of laser `laser` in firing `firing` since the revolution start:
// 46.08 firing + 1.152 floor(laser / 2) us.
constexpr double laser_time_s(int firing, int laser) {
  return kFiringCycle_s * firing + kLaserSlot_s * (laser / 2);
}

// Azimuth of firing `firing`: uniform in time, 360 deg * firing / firings, rounded to 0.01 deg.
inline std::uint16_t azimuth_centideg(int firing, int firings_per_revolution) {
  const long a = std::lround(36000.0 * firing / firings_per_revolution);
  return static_cast<std::uint16_t>(((a % 36000) + 36000) % 36000);
}

}  // namespace ugvreg::hdl32e
