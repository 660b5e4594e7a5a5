#pragma once
// The Velodyne HDL-32E simulator: one revolution of 32 lasers traced against a Raycaster,
// with the real sensor's beam table, firing timing, 2 mm range quantisation, Gaussian range
// noise, drop-outs and a Lambertian intensity model. The sensor's facts: docs/METHOD.md.
//
// Frame (the ROS velodyne driver's, REP 103): x forward, y left, z up, origin at the optical
// centre. Packet azimuth `a` (0.01 deg units, 0..35999) is measured CLOCKWISE seen from above,
// from +x: the head spins clockwise, like the real sensor, so `a` grows with time. A return of
// range r from the laser of elevation w at azimuth a lies at
//     x = r cos(w) cos(a),   y = -r cos(w) sin(a),   z = r sin(w)
// (rawdata.cc: x = xy cos a, y = -xy sin a, all HDL-32E corrections being 0). The simulator
// traces each ray along exactly that direction, with a = the point's azimuth_centideg, so a
// packet written from (range_m, azimuth_centideg, intensity) decodes to the same point.
//
// Motion: each point is expressed in the LiDAR frame at ITS OWN firing time, as a real sensor
// reports it; a moving sensor therefore yields a motion-distorted scan. All 32 lasers of one
// firing share the firing's pose and azimuth (the 17 us spread within a firing, 0.06 deg at
// 10 Hz, is ignored for geometry as the driver ignores it for the HDL-32E), while time_s keeps
// each laser's own slot.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/raycaster.hpp"
#include "ugvreg/hdl32e.hpp"

namespace sim {

// The sensor's published facts (ugvreg/hdl32e.hpp), under the simulator's names.
inline constexpr int kHdl32eNumLasers = ugvreg::hdl32e::kNumLasers;
inline constexpr double kHdl32eFiringCycle_s = ugvreg::hdl32e::kFiringCycle_s;  // one firing
inline constexpr double kHdl32eLaserSlot_s = ugvreg::hdl32e::kLaserSlot_s;  // lasers fire in pairs

// Which returns a beam reports (the packet's return-mode byte: docs/INTEROP.md).
enum class Hdl32eReturnMode : std::uint8_t {
  kStrongest,  // 0x37: the return of the most energy (the sensor's default)
  kLast,       // 0x38: the farthest return
  kDual,       // 0x39: both; two blocks per firing in the packets
};
const char* hdl32e_return_mode_name(Hdl32eReturnMode mode);  // "strongest", "last", "dual"

// Two surfaces along one beam give separate returns when their ranges differ by more than this
// (nearer ones merge into one return at their mean range).
inline constexpr float kHdl32eReturnSeparation_m = 1.0f;
inline constexpr int kHdl32eMaxSubRays = 64;

struct Hdl32eConfig {
  // Spin.
  double rotation_hz = 10.0;  // 5..20 (driver default 600 RPM)
  // Range.
  float max_range_m = 100.0f;         // measured ranges beyond: no return
  float min_range_m = 0.05f;          // measured ranges below: no return (blocked beam)
  float range_noise_sigma_m = 0.01f;  // Gaussian, along the beam, before quantisation
  float range_quantum_m = 0.002f;     // round to the nearest multiple (packet unit: 2 mm)
  // Drop-outs.
  float dropout_probability = 0.0f;  // per ray, independent of the scene, in [0, 1)
  // Intensity (0..255): I = intensity_gain * reflectance * |cos(incidence)|
  //                         / (1 + range_m / intensity_falloff_m), rounded, clamped to 255;
  // reflectance = class_info(class).reflectance. I < min_intensity (dark, grazing): no return.
  float intensity_gain = 400.0f;
  float intensity_falloff_m = 100.0f;  // the intensity halves at this range
  float min_intensity = 1.0f;
  // Beam footprint. sub_rays = 1: one ray along the beam axis. N > 1: N rays spread over the
  // beam's cone of full angle divergence_mrad (a sunflower pattern of equal areas), each carrying
  // 1/N of the energy; those hitting within kHdl32eReturnSeparation_m of each other form one
  // return (mean range; intensity scaled by the share of rays), and return_mode picks which
  // returns are reported (docs/SCENARIOS.md "The LiDAR's stream and beam").
  int sub_rays = 1;              // 1..kHdl32eMaxSubRays
  float divergence_mrad = 2.0f;  // full angle, (0, 20]; assumed (the VLS-128 manual: 3.0 x 1.5)
  Hdl32eReturnMode return_mode = Hdl32eReturnMode::kStrongest;

  // False (and the reason in *why, if given) when a value is out of range or not finite.
  bool IsValid(std::string* why = nullptr) const;
};

struct LidarPoint {
  float x, y, z;                   // metres, LiDAR frame at this point's firing time
  float intensity;                 // 0..255, integer-valued
  std::uint16_t ring;              // elevation rank, 0 = lowest (-30.67 deg), as the ROS driver
  float time_s;                    // since LidarScan::t_start_s (firing + laser slot)
  std::uint16_t azimuth_centideg;  // packet azimuth of the firing, 0..35999
  float range_m;                   // measured: noisy, quantised
  std::uint32_t label;             // truth: SemanticClass | (instance << 16), SemanticKITTI style
  std::uint8_t returns = kReturnStrongest | kReturnLast;  // which of its beam's returns this is

  static constexpr std::uint8_t kReturnStrongest = 1;  // the strongest return of its beam
  static constexpr std::uint8_t kReturnLast = 2;       // the farthest return of its beam
  // Neither flag (dual mode only): the second strongest, reported when the strongest is the last.
};

struct LidarScan {
  double t_start_s = 0.0;          // time of firing 0
  std::vector<LidarPoint> points;  // firing-major, lasers in firing order; no-returns omitted
  // kDual: up to two points per beam (the strongest first; `returns` says which is which); the
  // frame's PCD holds those flagged kReturnStrongest, the pcap both (dataset_writer.hpp).
  Hdl32eReturnMode return_mode = Hdl32eReturnMode::kStrongest;
};

// The beam table (ugvreg::hdl32e's). Elevations in degrees, indexed by laser id (= firing order),
// as docs/METHOD.md lists them.
const std::array<float, kHdl32eNumLasers>& hdl32e_elevations_deg();
std::uint16_t hdl32e_ring(int laser);  // laser id -> ring (elevation rank)
int hdl32e_laser(std::uint16_t ring);  // ring -> laser id

// Firings per revolution = round(1 / (rotation_hz * 46.08 us)): 2170 at 10 Hz.
int hdl32e_firings_per_revolution(double rotation_hz);
// One revolution lasts firings * 46.08 us (99.994 ms at 10 Hz); step t_start_s by it.
double hdl32e_revolution_duration_s(double rotation_hz);
// Time of laser `laser` in firing `firing` since the revolution start: 46.08 b + 1.152 floor(l/2)
// us.
double hdl32e_laser_time_s(int firing, int laser);
// Azimuth of firing b: uniform in time, 360 deg * b / firings, rounded to 0.01 deg.
std::uint16_t hdl32e_azimuth_centideg(int firing, int firings_per_revolution);

enum class Hdl32eTracing {
  kPacket16,   // packets of 16 consecutive firings of one laser, two rtcIntersect8 each (fast)
  kSingleRay,  // rtcIntersect1, one ray at a time (reference; same scan bit for bit)
};

// Simulates one revolution starting at t_start_s. `moving` (may be null or empty): geometry
// committed for the window [t_start_s, t_start_s + hdl32e_revolution_duration_s] whose ray
// time of a laser's shot is its time since t_start_s over that duration, so each firing sees
// the actors where they are at its own time. T_world_lidar is called once per firing,
// from the calling thread only, in firing order (2170 calls at 10 Hz). Firings are traced in
// parallel with TBB; noise and drop-outs come from a counter-based hash of
// (seed, revolution_index, ray index = 32 * firing + laser), so the scan is identical for any
// thread count. Throws std::runtime_error if !config.IsValid().
LidarScan simulate_revolution(const Raycaster& raycaster,
                              const std::function<Eigen::Isometry3f(double t_s)>& T_world_lidar,
                              double t_start_s, const Hdl32eConfig& config, std::uint64_t seed,
                              std::uint64_t revolution_index,
                              Hdl32eTracing tracing = Hdl32eTracing::kPacket16,
                              const MovingRaycaster* moving = nullptr);

}  // namespace sim
