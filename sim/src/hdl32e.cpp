#include "sim/hdl32e.hpp"

#include "sim/rng.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sim {
namespace {

// Vertical corrections of the 32db calibration, laser id (firing) order, degrees.
constexpr std::array<float, kHdl32eNumLasers> kElevationsDeg{
    -30.67f, -9.33f, -29.33f, -8.00f, -28.00f, -6.67f, -26.67f, -5.33f,
    -25.33f, -4.00f, -24.00f, -2.67f, -22.67f, -1.33f, -21.33f, 0.00f,
    -20.00f, 1.33f,  -18.67f, 2.67f,  -17.33f, 4.00f,  -16.00f, 5.33f,
    -14.67f, 6.67f,  -13.33f, 8.00f,  -12.00f, 9.33f,  -10.67f, 10.67f};

constexpr double kPi = 3.14159265358979323846;
constexpr int kPacket = RayPacket16::kSize;
constexpr int kChunkRays = kPacket * kHdl32eNumLasers;

// ---- Counter-based random numbers ----------------------------------------------------------

// Uniform in the open interval (0, 1) from the top 53 bits.
double uniform01(std::uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53; }

// Standard normal quantile, Acklam's rational approximation (relative error < 1.2e-9).
double normal_quantile(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                                 1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                                 6.680131188771972e+01,  -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                 -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                                 3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  if (p < kLow || p > 1.0 - kLow) {
    const double q = std::sqrt(-2.0 * std::log(p < kLow ? p : 1.0 - p));
    const double x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
                     ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    return p < kLow ? x : -x;
  }
  const double q = p - 0.5;
  const double r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
}

// Round half up for x >= 0, without a libm call (std::round is not inlined before SSE4.1).
double round_positive(double x) { return static_cast<double>(static_cast<std::int64_t>(x + 0.5)); }

// ---- Geometry of one revolution ------------------------------------------------------------

struct Beam {
  float cos_el, sin_el;
  std::uint16_t ring;
  double slot_s;                  // kHdl32eLaserSlot_s * (laser / 2), as hdl32e_laser_time_s
};

struct Firing {
  Eigen::Matrix3f R_world_lidar;
  Eigen::Vector3f origin_world;
  float cos_az, sin_az;           // of the quantised packet azimuth
  std::uint16_t azimuth_centideg;
  double t_s;                     // kHdl32eFiringCycle_s * firing, as hdl32e_laser_time_s
};

struct Revolution {
  const Raycaster* raycaster;
  const Hdl32eConfig* config;
  std::uint64_t stream;           // hash of (seed, revolution_index)
  double inv_quantum;             // 1 / range_quantum_m
  float inv_falloff;              // 1 / intensity_falloff_m
  const TriangleSurface* surfaces;  // raycaster->triangle_surfaces()
  std::array<float, kNumSemanticClasses> gain_reflectance;  // intensity_gain * reflectance
  std::array<Beam, kHdl32eNumLasers> beams;
  std::vector<Firing> firings;
};

// The beam direction in the LiDAR frame (see hdl32e.hpp for the convention).
Eigen::Vector3f direction_lidar(const Beam& beam, const Firing& f) {
  return {beam.cos_el * f.cos_az, -beam.cos_el * f.sin_az, beam.sin_el};
}

Eigen::Vector3f direction_world(const Beam& beam, const Firing& f) {
  return f.R_world_lidar * direction_lidar(beam, f);
}

std::array<Beam, kHdl32eNumLasers> make_beams() {
  std::array<Beam, kHdl32eNumLasers> beams{};
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    const double el = static_cast<double>(kElevationsDeg[l]) * kPi / 180.0;
    beams[l] = {static_cast<float>(std::cos(el)), static_cast<float>(std::sin(el)), hdl32e_ring(l),
                kHdl32eLaserSlot_s * (l / 2)};
  }
  return beams;
}

// Evaluates the pose once per firing, sequentially (the callback need not be thread-safe).
std::vector<Firing> make_firings(const std::function<Eigen::Isometry3f(double)>& T_world_lidar,
                                 double t_start_s, int num_firings) {
  std::vector<Firing> firings(static_cast<std::size_t>(num_firings));
  for (int b = 0; b < num_firings; ++b) {
    const Eigen::Isometry3f T = T_world_lidar(t_start_s + kHdl32eFiringCycle_s * b);
    Firing& f = firings[static_cast<std::size_t>(b)];
    f.R_world_lidar = T.linear();
    f.origin_world = T.translation();
    f.azimuth_centideg = hdl32e_azimuth_centideg(b, num_firings);
    const double az = f.azimuth_centideg * (kPi / 18000.0);
    f.cos_az = static_cast<float>(std::cos(az));
    f.sin_az = static_cast<float>(std::sin(az));
    f.t_s = kHdl32eFiringCycle_s * b;
  }
  return firings;
}

std::array<float, kNumSemanticClasses> make_gain_reflectance(float intensity_gain) {
  std::array<float, kNumSemanticClasses> table{};
  for (int k = 0; k < kNumSemanticClasses; ++k) {
    table[static_cast<std::size_t>(k)] = intensity_gain * class_info(static_cast<SemanticClass>(k)).reflectance;
  }
  return table;
}

// ---- Tracing one chunk of up to 16 firings -------------------------------------------------

// range[l][i] (< 0: no hit), triangle[l][i] and the traced unit direction (world frame) for
// laser l, firing b0 + i.
struct ChunkHits {
  float range_m[kHdl32eNumLasers][kPacket];
  std::uint32_t triangle[kHdl32eNumLasers][kPacket];
  float dir_x[kHdl32eNumLasers][kPacket], dir_y[kHdl32eNumLasers][kPacket], dir_z[kHdl32eNumLasers][kPacket];
};

void store_direction(ChunkHits& hits, int l, int i, const Eigen::Vector3f& d) {
  hits.dir_x[l][i] = d.x();
  hits.dir_y[l][i] = d.y();
  hits.dir_z[l][i] = d.z();
}

void trace_packets(const Revolution& rev, int b0, int count, ChunkHits& hits) {
  RayPacket16 p;
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < kPacket; ++i) {
      const bool on = i < count;
      const Firing& f = rev.firings[static_cast<std::size_t>(b0 + (on ? i : 0))];
      const Eigen::Vector3f d = direction_world(rev.beams[l], f);
      p.origin_x[i] = f.origin_world.x();
      p.origin_y[i] = f.origin_world.y();
      p.origin_z[i] = f.origin_world.z();
      p.dir_x[i] = d.x();
      p.dir_y[i] = d.y();
      p.dir_z[i] = d.z();
      p.tmax_m[i] = rev.config->max_range_m;
      p.active[i] = on ? -1 : 0;
    }
    rev.raycaster->intersect(p);
    std::copy(p.range_m, p.range_m + kPacket, hits.range_m[l]);
    std::copy(p.triangle, p.triangle + kPacket, hits.triangle[l]);
    std::copy(p.dir_x, p.dir_x + kPacket, hits.dir_x[l]);
    std::copy(p.dir_y, p.dir_y + kPacket, hits.dir_y[l]);
    std::copy(p.dir_z, p.dir_z + kPacket, hits.dir_z[l]);
  }
}

void trace_single_rays(const Revolution& rev, int b0, int count, ChunkHits& hits) {
  for (int i = 0; i < count; ++i) {
    const Firing& f = rev.firings[static_cast<std::size_t>(b0 + i)];
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      const Eigen::Vector3f d = direction_world(rev.beams[l], f);
      const auto hit = rev.raycaster->intersect(f.origin_world, d, rev.config->max_range_m);
      store_direction(hits, l, i, d);
      hits.range_m[l][i] = hit ? hit->range_m : -1.0f;
      hits.triangle[l][i] = hit ? hit->triangle : 0u;
    }
  }
}

// ---- The sensor model of one return --------------------------------------------------------

// The measured range of ray (b, l) with true range `true_range_m`: Gaussian noise, then
// quantisation; false for no return (drop-out, or out of [min, max] after both).
bool measure_range(const Revolution& rev, int b, int l, float true_range_m, float& range_m) {
  const Hdl32eConfig& c = *rev.config;
  const std::uint64_t key = splitmix64(rev.stream ^ static_cast<std::uint64_t>(kHdl32eNumLasers * b + l));
  if (c.dropout_probability > 0.0f &&
      uniform01(splitmix64(key ^ 0xD50Bull)) < static_cast<double>(c.dropout_probability)) {
    return false;
  }
  const double sigma_m = static_cast<double>(c.range_noise_sigma_m);
  const double noisy_m = static_cast<double>(true_range_m) + sigma_m * normal_quantile(uniform01(key));
  if (!(noisy_m > 0.0)) return false;
  range_m = static_cast<float>(static_cast<double>(c.range_quantum_m) * round_positive(noisy_m * rev.inv_quantum));
  return range_m >= c.min_range_m && range_m <= c.max_range_m;
}

// The measured point of ray (l, i) of the chunk at firing b = b0 + i, written to `out`, or
// false for no return: drop-out, range out of [min, max] after noise and quantisation, too dark.
bool make_return(const Revolution& rev, const ChunkHits& hits, int b0, int i, int l, LidarPoint& out) {
  const int b = b0 + i;
  float range_m = 0.0f;
  if (!measure_range(rev, b, l, hits.range_m[l][i], range_m)) return false;

  // Lambertian intensity: the traced world direction is R_world_lidar * direction_lidar.
  const TriangleSurface& s = rev.surfaces[hits.triangle[l][i]];
  const Eigen::Vector3f n(s.normal_x, s.normal_y, s.normal_z);
  const Eigen::Vector3f d_world(hits.dir_x[l][i], hits.dir_y[l][i], hits.dir_z[l][i]);
  const float cos_incidence = std::abs(n.dot(d_world));
  const float intensity = rev.gain_reflectance[s.semantic_class] * cos_incidence / (1.0f + range_m * rev.inv_falloff);
  if (intensity < rev.config->min_intensity || !(intensity > 0.0f)) return false;

  const Beam& beam = rev.beams[l];
  const Firing& f = rev.firings[static_cast<std::size_t>(b)];
  const Eigen::Vector3f p_lidar = range_m * direction_lidar(beam, f);
  out.x = p_lidar.x();
  out.y = p_lidar.y();
  out.z = p_lidar.z();
  out.intensity = static_cast<float>(std::min(255.0, round_positive(static_cast<double>(intensity))));
  out.ring = beam.ring;
  out.time_s = static_cast<float>(f.t_s + beam.slot_s);
  out.azimuth_centideg = f.azimuth_centideg;
  out.range_m = range_m;
  out.label = static_cast<std::uint32_t>(s.semantic_class) | (static_cast<std::uint32_t>(s.instance) << 16);
  return true;
}

// Firings b0 .. b0 + count - 1, firing-major, lasers in firing order, written straight into
// `out` (sized for every ray, then cut to the returns).
void simulate_chunk(const Revolution& rev, int b0, int count, Hdl32eTracing tracing,
                    std::vector<LidarPoint>& out) {
  ChunkHits hits;
  if (tracing == Hdl32eTracing::kPacket16) {
    trace_packets(rev, b0, count, hits);
  } else {
    trace_single_rays(rev, b0, count, hits);
  }
  out.resize(static_cast<std::size_t>(count * kHdl32eNumLasers));
  LidarPoint* next = out.data();
  for (int i = 0; i < count; ++i) {
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      if (hits.range_m[l][i] < 0.0f) continue;  // sky or beyond max_range_m
      if (make_return(rev, hits, b0, i, l, *next)) ++next;
    }
  }
  out.resize(static_cast<std::size_t>(next - out.data()));
}

}  // namespace

bool Hdl32eConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* reason) {
    if (why != nullptr) *why = reason;
    return false;
  };
  if (!(rotation_hz >= 5.0 && rotation_hz <= 20.0)) return fail("rotation_hz must be in [5, 20]");
  if (!(min_range_m > 0.0f)) return fail("min_range_m must be > 0");
  if (!(max_range_m > min_range_m) || !std::isfinite(max_range_m)) {
    return fail("max_range_m must be finite and > min_range_m");
  }
  if (!(range_noise_sigma_m >= 0.0f) || !std::isfinite(range_noise_sigma_m)) {
    return fail("range_noise_sigma_m must be finite and >= 0");
  }
  if (!(range_quantum_m > 0.0f) || !std::isfinite(range_quantum_m)) return fail("range_quantum_m must be > 0");
  if (!(dropout_probability >= 0.0f && dropout_probability < 1.0f)) {
    return fail("dropout_probability must be in [0, 1)");
  }
  if (!(intensity_gain > 0.0f) || !std::isfinite(intensity_gain)) return fail("intensity_gain must be > 0");
  if (!(intensity_falloff_m > 0.0f)) return fail("intensity_falloff_m must be > 0");
  if (!(min_intensity >= 0.0f && min_intensity <= 255.0f)) return fail("min_intensity must be in [0, 255]");
  return true;
}

const std::array<float, kHdl32eNumLasers>& hdl32e_elevations_deg() { return kElevationsDeg; }

std::uint16_t hdl32e_ring(int laser) {
  // Rank by elevation, as the ROS driver's calibration does (ties cannot occur here).
  const float el = kElevationsDeg.at(static_cast<std::size_t>(laser));
  return static_cast<std::uint16_t>(
      std::count_if(kElevationsDeg.begin(), kElevationsDeg.end(), [el](float e) { return e < el; }));
}

int hdl32e_laser(std::uint16_t ring) {
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    if (hdl32e_ring(l) == ring) return l;
  }
  throw std::out_of_range("hdl32e_laser: ring " + std::to_string(ring) + " is not in 0..31");
}

int hdl32e_firings_per_revolution(double rotation_hz) {
  return static_cast<int>(std::lround(1.0 / (rotation_hz * kHdl32eFiringCycle_s)));
}

double hdl32e_revolution_duration_s(double rotation_hz) {
  return hdl32e_firings_per_revolution(rotation_hz) * kHdl32eFiringCycle_s;
}

double hdl32e_laser_time_s(int firing, int laser) {
  return kHdl32eFiringCycle_s * firing + kHdl32eLaserSlot_s * (laser / 2);
}

std::uint16_t hdl32e_azimuth_centideg(int firing, int firings_per_revolution) {
  const long a = std::lround(36000.0 * firing / firings_per_revolution);
  return static_cast<std::uint16_t>(((a % 36000) + 36000) % 36000);
}

LidarScan simulate_revolution(const Raycaster& raycaster,
                              const std::function<Eigen::Isometry3f(double t_s)>& T_world_lidar,
                              double t_start_s, const Hdl32eConfig& config, std::uint64_t seed,
                              std::uint64_t revolution_index, Hdl32eTracing tracing) {
  std::string why;
  if (!config.IsValid(&why)) throw std::runtime_error("Hdl32eConfig: " + why);
  const int num_firings = hdl32e_firings_per_revolution(config.rotation_hz);
  const Revolution rev{&raycaster,
                       &config,
                       splitmix64(seed ^ splitmix64(revolution_index)),
                       1.0 / static_cast<double>(config.range_quantum_m),
                       1.0f / config.intensity_falloff_m,
                       raycaster.triangle_surfaces(),
                       make_gain_reflectance(config.intensity_gain),
                       make_beams(),
                       make_firings(T_world_lidar, t_start_s, num_firings)};

  const int num_chunks = (num_firings + kPacket - 1) / kPacket;
  std::vector<std::vector<LidarPoint>> chunks(static_cast<std::size_t>(num_chunks));
  tbb::parallel_for(tbb::blocked_range<int>(0, num_chunks), [&](const tbb::blocked_range<int>& r) {
    const ScopedFlushDenormals ftz_daz;
    for (int k = r.begin(); k < r.end(); ++k) {
      const int b0 = k * kPacket;
      simulate_chunk(rev, b0, std::min(kPacket, num_firings - b0), tracing, chunks[static_cast<std::size_t>(k)]);
    }
  });

  LidarScan scan;
  scan.t_start_s = t_start_s;
  std::size_t total = 0;
  for (const auto& c : chunks) total += c.size();
  scan.points.reserve(total);
  for (const auto& c : chunks) scan.points.insert(scan.points.end(), c.begin(), c.end());
  return scan;
}

}  // namespace sim
