#include "sim/hdl32e.hpp"

#include <emmintrin.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>

#include "sim/rng.hpp"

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

// ---- Counter-based random numbers ----------------------------------------------------------

// Uniform in the open interval (0, 1) from the top 53 bits.
double uniform01(std::uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53; }

// The standard normal quantile of u = (h + 0.5) 2^-64 for 64 random bits h, by Acklam's rational
// approximation (relative error < 1.2e-9; evaluated in float, ~1e-7), split so that the common
// case vectorises: the central region |u - 0.5| <= 0.47575 (95 % of draws) from the top 32
// bits, the two tails from 53 bits (|z| up to 8.3). Tested for mean, sigma and tail masses.
constexpr std::int32_t kCentralBound = 2043337228;  // floor(0.47575 * 2^32)

// The top 32 bits of h as a signed offset from the median: u - 0.5 ~ (s + 0.5) 2^-32.
std::int32_t centred_bits(std::uint64_t h) {
  return static_cast<std::int32_t>(static_cast<std::uint32_t>(h >> 32) ^ 0x80000000u);
}
bool in_central_region(std::int32_t s) { return s >= -kCentralBound && s < kCentralBound; }

float normal_quantile_central(std::int32_t s) {
  const float q = (static_cast<float>(s) + 0.5f) * 0x1.0p-32f;
  const float r = q * q;
  return (((((-3.969683028665376e+01f * r + 2.209460984245205e+02f) * r - 2.759285104469687e+02f) *
                r +
            1.383577518672690e+02f) *
               r -
           3.066479806614716e+01f) *
              r +
          2.506628277459239e+00f) *
         q /
         (((((-5.447609879822406e+01f * r + 1.615858368580409e+02f) * r - 1.556989798598866e+02f) *
                r +
            6.680131188771972e+01f) *
               r -
           1.328068155288572e+01f) *
              r +
          1.0f);
}

float normal_quantile_tail(std::uint64_t h) {
  const bool upper = (h >> 63) != 0;
  const float p = static_cast<float>(uniform01(upper ? ~h : h));  // min(u, 1 - u), >= 2^-54
  const float q = std::sqrt(-2.0f * std::log(p));
  const float x =
      (((((-7.784894002430293e-03f * q - 3.223964580411365e-01f) * q - 2.400758277161838e+00f) * q -
         2.549732539343734e+00f) *
            q +
        4.374664141464968e+00f) *
           q +
       2.938163982698783e+00f) /
      ((((7.784695709041462e-03f * q + 3.224671290700398e-01f) * q + 2.445134137142996e+00f) * q +
        3.754408661907416e+00f) *
           q +
       1.0f);
  return upper ? -x : x;
}

// ---- Four lanes at a time (SSE2, the x86-64 baseline) ---------------------------------------
// The model's selects are written with SSE2 intrinsics because GCC does not if-convert float
// selects under its default -ftrapping-math, so the plain loops would stay scalar and branchy.

// floor(x) lane-wise for x >= 0, exact: floats >= 2^23 are integers already.
inline __m128 floor_nonnegative(__m128 x) {
  const __m128 big = _mm_set1_ps(0x1.0p23f);
  const __m128 small = _mm_cmplt_ps(x, big);
  const __m128 floored = _mm_cvtepi32_ps(_mm_cvttps_epi32(_mm_min_ps(x, big)));
  return _mm_or_ps(_mm_and_ps(small, floored), _mm_andnot_ps(small, x));
}

// keep[r..r+3] &= mask (keep lanes are 0 or 1, mask lanes all ones or zero).
inline void and_keep(std::int32_t* keep, __m128 mask) {
  auto* k = reinterpret_cast<__m128i*>(keep);
  _mm_store_si128(k, _mm_and_si128(_mm_load_si128(k), _mm_castps_si128(mask)));
}

// ---- Geometry of one revolution ------------------------------------------------------------

struct Beam {
  float cos_el, sin_el;
  std::uint16_t ring;
  double slot_s;  // kHdl32eLaserSlot_s * (laser / 2), as hdl32e_laser_time_s
};

struct Firing {
  Eigen::Matrix3f R_world_lidar;
  Eigen::Vector3f origin_world;
  float cos_az, sin_az;  // of the quantised packet azimuth
  std::uint16_t azimuth_centideg;
  double t_s;  // kHdl32eFiringCycle_s * firing, as hdl32e_laser_time_s
};

struct Revolution {
  const Raycaster* raycaster;
  const MovingRaycaster* moving;  // null when nothing moves
  double duration_s;              // of the revolution: ray time = time since start / duration
  const Hdl32eConfig* config;
  std::uint64_t stream;                                     // hash of (seed, revolution_index)
  float inv_quantum;                                        // 1 / range_quantum_m
  float inv_falloff;                                        // 1 / intensity_falloff_m
  const TriangleSurface* surfaces;                          // raycaster->triangle_surfaces()
  std::array<float, kNumSemanticClasses> gain_reflectance;  // intensity_gain * reflectance
  std::array<Beam, kHdl32eNumLasers> beams;
  std::array<int, kHdl32eNumLasers> laser_of_ring;  // hdl32e_laser(ring)
  std::vector<Firing> firings;
  bool own_surfaces;  // ChunkHits::own may be set (moving geometry or the beam model)
  bool beam_model;    // sub-rays or a return mode other than the strongest
  std::vector<std::array<float, 2>> sub_ray_offsets;  // beam model: (horizontal, vertical) rad
};

std::array<Beam, kHdl32eNumLasers> make_beams() {
  std::array<Beam, kHdl32eNumLasers> beams{};
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    const double el = static_cast<double>(kElevationsDeg[l]) * kPi / 180.0;
    beams[l] = {static_cast<float>(std::cos(el)), static_cast<float>(std::sin(el)), hdl32e_ring(l),
                kHdl32eLaserSlot_s * (l / 2)};
  }
  return beams;
}

std::array<int, kHdl32eNumLasers> make_laser_of_ring() {
  std::array<int, kHdl32eNumLasers> laser{};
  for (int l = 0; l < kHdl32eNumLasers; ++l) laser[hdl32e_ring(l)] = l;
  return laser;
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
    table[static_cast<std::size_t>(k)] =
        intensity_gain * class_info(static_cast<SemanticClass>(k)).reflectance;
  }
  return table;
}

// ---- One chunk of up to 16 firings, structure of arrays --------------------------------------
// Every per-ray array is laser-major, [laser][firing - b0], so that the loops over the 16
// firings of one laser vectorise; lanes past the chunk's count carry no hit.

// The chunk's poses and azimuths; lanes past `count` repeat firing b0.
struct ChunkFirings {
  alignas(64) float R[9][kPacket];  // R_world_lidar(row, col) at R[3 * row + col]
  alignas(64) float origin[3][kPacket];
  alignas(64) float cos_az[kPacket], sin_az[kPacket];
  alignas(64) double t_s[kPacket];  // firing time since the revolution's start
};

ChunkFirings gather_firings(const Revolution& rev, int b0, int count) {
  ChunkFirings cf;
  for (int i = 0; i < kPacket; ++i) {
    const Firing& f = rev.firings[static_cast<std::size_t>(b0 + (i < count ? i : 0))];
    for (int k = 0; k < 9; ++k) cf.R[k][i] = f.R_world_lidar(k / 3, k % 3);
    for (int k = 0; k < 3; ++k) cf.origin[k][i] = f.origin_world[k];
    cf.cos_az[i] = f.cos_az;
    cf.sin_az[i] = f.sin_az;
    cf.t_s[i] = f.t_s;
  }
  return cf;
}

// The beam direction of laser `beam` in firing lane i (see hdl32e.hpp for the convention):
// d_lidar = (cos el cos a, -cos el sin a, sin el), d_world = R_world_lidar d_lidar.
struct Direction {
  float x, y, z;
};
inline Direction direction_lidar(const Beam& beam, float cos_az, float sin_az) {
  return {beam.cos_el * cos_az, -beam.cos_el * sin_az, beam.sin_el};
}
inline Direction direction_world(const ChunkFirings& cf, const Beam& beam, int i) {
  const Direction d = direction_lidar(beam, cf.cos_az[i], cf.sin_az[i]);
  return {cf.R[0][i] * d.x + cf.R[1][i] * d.y + cf.R[2][i] * d.z,
          cf.R[3][i] * d.x + cf.R[4][i] * d.y + cf.R[5][i] * d.z,
          cf.R[6][i] * d.x + cf.R[7][i] * d.y + cf.R[8][i] * d.z};
}

// The traced rays: range_m < 0 for no hit (sky, beyond max_range_m, or a lane past the chunk).
struct ChunkHits {
  alignas(64) float range_m[kHdl32eNumLasers][kPacket];
  alignas(64) std::uint32_t triangle[kHdl32eNumLasers][kPacket];
  // Where `own` is set (moving geometry, the beam model) the surface is `surface`, not the
  // static triangle's; read only when Revolution::own_surfaces.
  alignas(64) std::uint8_t own[kHdl32eNumLasers][kPacket];
  TriangleSurface surface[kHdl32eNumLasers][kPacket];
  alignas(64) float fraction[kHdl32eNumLasers][kPacket];  // the beam model's share of the energy
  alignas(64) float dir_x[kHdl32eNumLasers][kPacket];     // unit, world frame
  alignas(64) float dir_y[kHdl32eNumLasers][kPacket];
  alignas(64) float dir_z[kHdl32eNumLasers][kPacket];
};

// Ray time in [0, 1] of laser l in each firing lane (MovingTriangles' window: the revolution).
void ray_times(const Revolution& rev, const ChunkFirings& cf, int l, float* time01) {
  for (int i = 0; i < kPacket; ++i)
    time01[i] = static_cast<float>((cf.t_s[i] + rev.beams[l].slot_s) / rev.duration_s);
}

// The moving geometry in front of the static hits of packet `p` (laser l): where it is nearer,
// its range and surface replace the static ones.
void trace_moving(const Revolution& rev, const ChunkFirings& cf, int l, RayPacket16& p,
                  float* range_m, std::uint8_t* own, TriangleSurface* surface) {
  alignas(64) float time01[kPacket];
  ray_times(rev, cf, l, time01);
  float tmax[kPacket];
  std::copy(p.tmax_m, p.tmax_m + kPacket, tmax);
  for (int i = 0; i < kPacket; ++i) p.tmax_m[i] = range_m[i] >= 0.0f ? range_m[i] : tmax[i];
  MovingHit moving[kPacket];
  rev.moving->intersect(p, time01, moving);
  std::copy(tmax, tmax + kPacket, p.tmax_m);
  for (int i = 0; i < kPacket; ++i) {
    const bool nearer =
        moving[i].range_m >= 0.0f && (range_m[i] < 0.0f || moving[i].range_m < range_m[i]);
    own[i] = nearer ? 1 : 0;
    if (nearer) {
      range_m[i] = moving[i].range_m;
      surface[i] = moving[i].surface;
    }
  }
}

void trace_packets(const Revolution& rev, const ChunkFirings& cf, int count, ChunkHits& hits) {
  RayPacket16 p;
  for (int i = 0; i < kPacket; ++i) {
    p.tmax_m[i] = rev.config->max_range_m;
    p.active[i] = i < count ? -1 : 0;
  }
  std::copy(cf.origin[0], cf.origin[0] + kPacket, p.origin_x);
  std::copy(cf.origin[1], cf.origin[1] + kPacket, p.origin_y);
  std::copy(cf.origin[2], cf.origin[2] + kPacket, p.origin_z);
  for (int ring = 0; ring < kHdl32eNumLasers; ++ring) {
    const int l = rev.laser_of_ring[ring];
    for (int i = 0; i < kPacket; ++i) {
      const Direction d = direction_world(cf, rev.beams[l], i);
      p.dir_x[i] = hits.dir_x[l][i] = d.x;
      p.dir_y[i] = hits.dir_y[l][i] = d.y;
      p.dir_z[i] = hits.dir_z[l][i] = d.z;
    }
    rev.raycaster->intersect(p);
    std::copy(p.range_m, p.range_m + kPacket, hits.range_m[l]);
    std::copy(p.triangle, p.triangle + kPacket, hits.triangle[l]);
    if (rev.moving != nullptr)
      trace_moving(rev, cf, l, p, hits.range_m[l], hits.own[l], hits.surface[l]);
  }
}

void trace_single_rays(const Revolution& rev, const ChunkFirings& cf, int count, ChunkHits& hits) {
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < kPacket; ++i) {
      const Direction d = direction_world(cf, rev.beams[l], i);
      hits.dir_x[l][i] = d.x;
      hits.dir_y[l][i] = d.y;
      hits.dir_z[l][i] = d.z;
      const auto hit = i < count
                           ? rev.raycaster->intersect(
                                 Eigen::Vector3f(cf.origin[0][i], cf.origin[1][i], cf.origin[2][i]),
                                 Eigen::Vector3f(d.x, d.y, d.z), rev.config->max_range_m)
                           : std::nullopt;
      hits.range_m[l][i] = hit ? hit->range_m : -1.0f;
      hits.triangle[l][i] = hit ? hit->triangle : 0u;
      hits.own[l][i] = 0;
      if (rev.moving != nullptr && i < count) {
        const float time01 = static_cast<float>((cf.t_s[i] + rev.beams[l].slot_s) / rev.duration_s);
        const MovingHit m = rev.moving->intersect(
            Eigen::Vector3f(cf.origin[0][i], cf.origin[1][i], cf.origin[2][i]),
            Eigen::Vector3f(d.x, d.y, d.z), hit ? hit->range_m : rev.config->max_range_m, time01);
        if (m.range_m >= 0.0f && (!hit || m.range_m < hit->range_m)) {
          hits.range_m[l][i] = m.range_m;
          hits.own[l][i] = 1;
          hits.surface[l][i] = m.surface;
        }
      }
    }
  }
}

// ---- The sensor model, one chunk at a time ---------------------------------------------------

// The per-ray results of the model; keep = 1 for a return.
struct ChunkReturns {
  alignas(64) float range_m[kHdl32eNumLasers][kPacket];  // measured: noisy, quantised
  alignas(64) float intensity[kHdl32eNumLasers][kPacket];
  alignas(64) std::uint32_t label[kHdl32eNumLasers][kPacket];
  alignas(64) std::int32_t keep[kHdl32eNumLasers][kPacket];
};

constexpr int kChunkLanes = kHdl32eNumLasers * kPacket;

// Standard normal draws z and drop-out decisions (keep = 0) of every ray of the chunk, from the
// hash key of ray index 32 b + l.
void draw_noise(const Revolution& rev, int b0, float (&z)[kHdl32eNumLasers][kPacket],
                ChunkReturns& out, std::uint64_t salt = 0) {
  alignas(64) std::uint64_t key[kHdl32eNumLasers][kPacket];
  alignas(64) std::int32_t bits[kHdl32eNumLasers][kPacket];
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < kPacket; ++i) {
      key[l][i] = splitmix64((rev.stream ^ salt) ^
                             static_cast<std::uint64_t>(kHdl32eNumLasers * (b0 + i) + l));
      bits[l][i] = centred_bits(key[l][i]);
    }
  }
  const std::int32_t* s = &bits[0][0];
  float* zf = &z[0][0];
  for (int r = 0; r < kChunkLanes; ++r) zf[r] = normal_quantile_central(s[r]);
  // The tails (5 % of draws) from a compacted list of lanes: no unpredictable branch.
  const std::uint64_t* k = &key[0][0];
  std::int16_t tail[kChunkLanes];
  int num_tail = 0;
  for (int r = 0; r < kChunkLanes; ++r) {
    tail[num_tail] = static_cast<std::int16_t>(r);
    num_tail += static_cast<int>(!in_central_region(s[r]));
  }
  for (int t = 0; t < num_tail; ++t) zf[tail[t]] = normal_quantile_tail(k[tail[t]]);
  std::int32_t* keep = &out.keep[0][0];
  const double dropout = static_cast<double>(rev.config->dropout_probability);
  for (int r = 0; r < kChunkLanes; ++r) {
    keep[r] = dropout > 0.0 ? uniform01(splitmix64(k[r] ^ 0xD50Bull)) >= dropout : 1;
  }
}

// The measured range: Gaussian noise along the beam, then quantisation (round half up); no
// return when nothing was hit or the result is out of [min_range_m, max_range_m].
void measure_ranges(const Revolution& rev, const ChunkHits& hits,
                    const float (&z)[kHdl32eNumLasers][kPacket], ChunkReturns& out) {
  const float sigma_m = rev.config->range_noise_sigma_m, quantum_m = rev.config->range_quantum_m;
  const float min_m = rev.config->min_range_m, max_m = rev.config->max_range_m,
              inv_quantum = rev.inv_quantum;
  const float* truth = &hits.range_m[0][0];
  const float* zf = &z[0][0];
  float* range = &out.range_m[0][0];
  std::int32_t* keep = &out.keep[0][0];
  const __m128 sigma = _mm_set1_ps(sigma_m), quantum = _mm_set1_ps(quantum_m),
               inv_q = _mm_set1_ps(inv_quantum);
  const __m128 zero = _mm_setzero_ps(), half = _mm_set1_ps(0.5f), lo = _mm_set1_ps(min_m),
               hi = _mm_set1_ps(max_m);
  for (int r = 0; r < kChunkLanes; r += 4) {
    const __m128 true_m = _mm_load_ps(truth + r);
    const __m128 noisy_m = _mm_add_ps(true_m, _mm_mul_ps(sigma, _mm_load_ps(zf + r)));
    const __m128 quantised_m =
        _mm_mul_ps(quantum, floor_nonnegative(_mm_add_ps(_mm_mul_ps(noisy_m, inv_q), half)));
    _mm_store_ps(range + r, quantised_m);
    and_keep(keep + r,
             _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(true_m, zero), _mm_cmpgt_ps(noisy_m, zero)),
                        _mm_and_ps(_mm_cmpge_ps(quantised_m, lo), _mm_cmple_ps(quantised_m, hi))));
  }
}

// Lambertian intensity I = gain * reflectance * |cos incidence| / (1 + range / falloff), rounded
// and clamped to 255; no return below min_intensity. Also the truth label of each return.
void model_intensity(const Revolution& rev, const ChunkHits& hits, ChunkReturns& out,
                     bool use_fraction = false) {
  // Gather what each kept ray's triangle contributes (scattered loads, overlapped), ...
  static constexpr TriangleSurface kNoSurface{0.0f, 0.0f, 1.0f, 0, 0};
  alignas(64) float nx[kChunkLanes], ny[kChunkLanes], nz[kChunkLanes], gain[kChunkLanes];
  const std::uint32_t* triangle = &hits.triangle[0][0];
  std::int32_t* keep = &out.keep[0][0];
  std::uint32_t* label = &out.label[0][0];
  const std::uint8_t* own = &hits.own[0][0];
  const TriangleSurface* own_surface = &hits.surface[0][0];
  const bool own_surfaces = rev.own_surfaces;
  for (int r = 0; r < kChunkLanes; ++r) {
    const TriangleSurface* s = keep[r] == 0                  ? &kNoSurface
                               : own_surfaces && own[r] != 0 ? own_surface + r
                                                             : rev.surfaces + triangle[r];
    nx[r] = s->normal_x;
    ny[r] = s->normal_y;
    nz[r] = s->normal_z;
    gain[r] = rev.gain_reflectance[s->semantic_class];
    label[r] = static_cast<std::uint32_t>(s->semantic_class) |
               (static_cast<std::uint32_t>(s->instance) << 16);
  }
  if (use_fraction) {
    const float* fraction = &hits.fraction[0][0];
    for (int r = 0; r < kChunkLanes; ++r) gain[r] *= fraction[r];
  }
  // ... then the model itself, vectorised.
  const float inv_falloff = rev.inv_falloff, min_intensity = rev.config->min_intensity;
  const float* dx = &hits.dir_x[0][0];
  const float* dy = &hits.dir_y[0][0];
  const float* dz = &hits.dir_z[0][0];
  const float* range = &out.range_m[0][0];
  float* intensity = &out.intensity[0][0];
  const __m128 one = _mm_set1_ps(1.0f), inv_f = _mm_set1_ps(inv_falloff),
               min_i = _mm_set1_ps(min_intensity);
  const __m128 zero = _mm_setzero_ps(), half = _mm_set1_ps(0.5f), max_i = _mm_set1_ps(255.0f);
  const __m128 sign = _mm_set1_ps(-0.0f);
  for (int r = 0; r < kChunkLanes; r += 4) {
    const __m128 dot = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_load_ps(nx + r), _mm_load_ps(dx + r)),
                                             _mm_mul_ps(_mm_load_ps(ny + r), _mm_load_ps(dy + r))),
                                  _mm_mul_ps(_mm_load_ps(nz + r), _mm_load_ps(dz + r)));
    const __m128 cos_incidence = _mm_andnot_ps(sign, dot);  // |n . d|
    const __m128 value = _mm_div_ps(_mm_mul_ps(_mm_load_ps(gain + r), cos_incidence),
                                    _mm_add_ps(one, _mm_mul_ps(_mm_load_ps(range + r), inv_f)));
    and_keep(keep + r, _mm_and_ps(_mm_cmpge_ps(value, min_i), _mm_cmpgt_ps(value, zero)));
    _mm_store_ps(intensity + r, _mm_min_ps(floor_nonnegative(_mm_add_ps(value, half)), max_i));
  }
}

// The returns of firings b0 .. b0 + count - 1 into out[0 .. size), size = their number:
// firing-major, lasers in firing order. Every ray is written and kept by advancing `next`
// (no unpredictable branch); once `size` points are written the rest go to a scratch point,
// so nothing is written outside out[0 .. size).
void write_points(const Revolution& rev, int b0, int count, const ChunkReturns& ret,
                  LidarPoint* out, std::size_t size) {
  LidarPoint scratch;
  LidarPoint* next = out;
  LidarPoint* const end = out + size;
  for (int i = 0; i < count; ++i) {
    const Firing& f = rev.firings[static_cast<std::size_t>(b0 + i)];
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      const Beam& beam = rev.beams[l];
      const Direction d = direction_lidar(beam, f.cos_az, f.sin_az);
      const float range_m = ret.range_m[l][i];
      LidarPoint& p = next != end ? *next : scratch;
      p.x = range_m * d.x;
      p.y = range_m * d.y;
      p.z = range_m * d.z;
      p.intensity = ret.intensity[l][i];
      p.ring = beam.ring;
      p.time_s = static_cast<float>(f.t_s + beam.slot_s);
      p.azimuth_centideg = f.azimuth_centideg;
      p.range_m = range_m;
      p.label = ret.label[l][i];
      p.returns = LidarPoint::kReturnStrongest | LidarPoint::kReturnLast;
      next += ret.keep[l][i];
    }
  }
}

// Traces firings b0 .. b0 + count - 1 and runs the sensor model on every ray; returns the
// number of returns (the keep flags set).
std::size_t simulate_chunk(const Revolution& rev, int b0, int count, Hdl32eTracing tracing,
                           ChunkReturns& ret) {
  const ChunkFirings cf = gather_firings(rev, b0, count);
  ChunkHits hits;
  if (tracing == Hdl32eTracing::kPacket16) {
    trace_packets(rev, cf, count, hits);
  } else {
    trace_single_rays(rev, cf, count, hits);
  }
  alignas(64) float z[kHdl32eNumLasers][kPacket];
  draw_noise(rev, b0, z, ret);
  measure_ranges(rev, hits, z, ret);
  model_intensity(rev, hits, ret);
  std::size_t kept = 0;
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < count; ++i) kept += static_cast<std::size_t>(ret.keep[l][i]);
  }
  return kept;
}

// ---- The beam model: sub-rays and return modes ----------------------------------------------

// The returns of one chunk under the beam model: `first` is the reported return (the strongest,
// or the last in kLast mode), `second` the other one in kDual mode (keep = 0 where none).
struct BeamChunk {
  ChunkReturns first, second;
  alignas(64) std::uint8_t first_flags[kHdl32eNumLasers][kPacket];
  alignas(64) std::uint8_t second_flags[kHdl32eNumLasers][kPacket];
};

// Sub-ray j of n: a sunflower pattern over the disc of the beam's half-angle (equal areas).
std::vector<std::array<float, 2>> make_sub_ray_offsets(const Hdl32eConfig& config) {
  std::vector<std::array<float, 2>> offsets;
  if (config.sub_rays <= 1) {
    offsets.push_back({0.0f, 0.0f});
    return offsets;
  }
  const double half_angle = 0.5e-3 * config.divergence_mrad;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int j = 0; j < config.sub_rays; ++j) {
    const double rho = half_angle * std::sqrt((j + 0.5) / config.sub_rays), theta = golden * j;
    offsets.push_back(
        {static_cast<float>(rho * std::cos(theta)), static_cast<float>(rho * std::sin(theta))});
  }
  return offsets;
}

struct SubHit {
  float range_m;  // < 0: no hit
  TriangleSurface surface;
  Direction dir;  // world, unit
};

// One ray's return candidates: sub-ray hits within kHdl32eReturnSeparation_m of the previous
// (in range order) form one return.
struct Candidate {
  float range_sum_m = 0.0f, near_m = 0.0f, far_m = 0.0f;
  int count = 0, representative = -1;  // the member of the lowest sub-ray index
  float strength = 0.0f;
};

void simulate_chunk_beam(const Revolution& rev, int b0, int count, Hdl32eTracing tracing,
                         BeamChunk& out) {
  const ChunkFirings cf = gather_firings(rev, b0, count);
  const int n = static_cast<int>(rev.sub_ray_offsets.size());
  std::vector<SubHit> sub(static_cast<std::size_t>(n) * kChunkLanes);
  auto at = [&](int j, int l, int i) -> SubHit& {
    return sub[(static_cast<std::size_t>(j) * kHdl32eNumLasers + static_cast<std::size_t>(l)) *
                   kPacket +
               static_cast<std::size_t>(i)];
  };
  RayPacket16 p;
  for (int i = 0; i < kPacket; ++i) {
    p.tmax_m[i] = rev.config->max_range_m;
    p.active[i] = i < count ? -1 : 0;
  }
  std::copy(cf.origin[0], cf.origin[0] + kPacket, p.origin_x);
  std::copy(cf.origin[1], cf.origin[1] + kPacket, p.origin_y);
  std::copy(cf.origin[2], cf.origin[2] + kPacket, p.origin_z);
  for (int j = 0; j < n; ++j) {
    const float h = rev.sub_ray_offsets[static_cast<std::size_t>(j)][0],
                v = rev.sub_ray_offsets[static_cast<std::size_t>(j)][1];
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      const Beam& beam = rev.beams[static_cast<std::size_t>(l)];
      for (int i = 0; i < kPacket; ++i) {
        // Axis d, horizontal tangent u (azimuth grows clockwise), vertical tangent w.
        const float ca = cf.cos_az[i], sa = cf.sin_az[i];
        float dx = beam.cos_el * ca + h * -sa + v * -beam.sin_el * ca;
        float dy = -beam.cos_el * sa + h * -ca + v * beam.sin_el * sa;
        float dz = beam.sin_el + v * beam.cos_el;
        if (h != 0.0f || v != 0.0f) {  // the axis itself stays the single-ray model's direction
          const float norm = std::sqrt(dx * dx + dy * dy + dz * dz);
          dx /= norm, dy /= norm, dz /= norm;
        }
        p.dir_x[i] = cf.R[0][i] * dx + cf.R[1][i] * dy + cf.R[2][i] * dz;
        p.dir_y[i] = cf.R[3][i] * dx + cf.R[4][i] * dy + cf.R[5][i] * dz;
        p.dir_z[i] = cf.R[6][i] * dx + cf.R[7][i] * dy + cf.R[8][i] * dz;
      }
      if (tracing == Hdl32eTracing::kPacket16) {
        rev.raycaster->intersect(p);
      } else {
        for (int i = 0; i < kPacket; ++i) {
          const auto hit = i < count
                               ? rev.raycaster->intersect(
                                     Eigen::Vector3f(p.origin_x[i], p.origin_y[i], p.origin_z[i]),
                                     Eigen::Vector3f(p.dir_x[i], p.dir_y[i], p.dir_z[i]),
                                     rev.config->max_range_m)
                               : std::nullopt;
          p.range_m[i] = hit ? hit->range_m : -1.0f;
          p.triangle[i] = hit ? hit->triangle : 0u;
        }
      }
      float range[kPacket];
      std::uint8_t own[kPacket] = {};
      TriangleSurface surface[kPacket];
      std::copy(p.range_m, p.range_m + kPacket, range);
      if (rev.moving != nullptr) trace_moving(rev, cf, l, p, range, own, surface);
      for (int i = 0; i < kPacket; ++i) {
        SubHit& s = at(j, l, i);
        s.range_m = i < count ? range[i] : -1.0f;
        s.surface = own[i] != 0         ? surface[i]
                    : s.range_m >= 0.0f ? rev.surfaces[p.triangle[i]]
                                        : TriangleSurface{0, 0, 1, 0, 0};
        s.dir = {p.dir_x[i], p.dir_y[i], p.dir_z[i]};
      }
    }
  }

  // Per ray: the candidates, then the reported returns into two ChunkHits.
  ChunkHits a, b;
  const Hdl32eReturnMode mode = rev.config->return_mode;
  alignas(64) std::uint8_t a_flags[kHdl32eNumLasers][kPacket] = {},
                           b_flags[kHdl32eNumLasers][kPacket] = {};
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < kPacket; ++i) {
      a.range_m[l][i] = b.range_m[l][i] = -1.0f;
      a.triangle[l][i] = b.triangle[l][i] = 0;
      a.own[l][i] = b.own[l][i] = 1;
      a.surface[l][i] = b.surface[l][i] = TriangleSurface{0, 0, 1, 0, 0};
      a.fraction[l][i] = b.fraction[l][i] = 0.0f;
      a.dir_x[l][i] = b.dir_x[l][i] = 0.0f;
      a.dir_y[l][i] = b.dir_y[l][i] = 0.0f;
      a.dir_z[l][i] = b.dir_z[l][i] = 1.0f;
      int order[kHdl32eMaxSubRays];
      int hits = 0;
      for (int j = 0; j < n; ++j) {
        if (at(j, l, i).range_m >= 0.0f) order[hits++] = j;
      }
      if (hits == 0) continue;
      std::sort(order, order + hits, [&](int x, int y) {
        const float rx = at(x, l, i).range_m, ry = at(y, l, i).range_m;
        return rx < ry || (rx == ry && x < y);
      });
      Candidate cand[kHdl32eMaxSubRays];
      int num = 0;
      for (int k = 0; k < hits; ++k) {
        const SubHit& s = at(order[k], l, i);
        if (num == 0 || s.range_m - cand[num - 1].far_m > kHdl32eReturnSeparation_m) {
          cand[num++] = Candidate{0.0f, s.range_m, s.range_m, 0, order[k], 0.0f};
        }
        Candidate& c = cand[num - 1];
        c.range_sum_m += s.range_m;
        c.far_m = s.range_m;
        c.representative = std::min(c.representative, order[k]);
        ++c.count;
      }
      for (int k = 0; k < num; ++k) {
        Candidate& c = cand[k];
        const SubHit& s = at(c.representative, l, i);
        const float range_m = c.range_sum_m / static_cast<float>(c.count);
        const float cos_inc = std::abs(s.surface.normal_x * s.dir.x + s.surface.normal_y * s.dir.y +
                                       s.surface.normal_z * s.dir.z);
        c.strength = static_cast<float>(c.count) / static_cast<float>(n) *
                     rev.gain_reflectance[s.surface.semantic_class] * cos_inc /
                     (1.0f + range_m * rev.inv_falloff);
      }
      int strongest = 0;
      for (int k = 1; k < num; ++k) {
        if (cand[k].strength > cand[strongest].strength) strongest = k;
      }
      const int last = num - 1;
      int second = -1;  // the strongest of the others
      for (int k = 0; k < num; ++k) {
        if (k != strongest && (second < 0 || cand[k].strength > cand[second].strength)) second = k;
      }
      auto flags = [&](int k) {
        return static_cast<std::uint8_t>((k == strongest ? LidarPoint::kReturnStrongest : 0) |
                                         (k == last ? LidarPoint::kReturnLast : 0));
      };
      auto put = [&](ChunkHits& hitset, int k) {
        const Candidate& c = cand[k];
        const SubHit& s = at(c.representative, l, i);
        hitset.range_m[l][i] = c.range_sum_m / static_cast<float>(c.count);
        hitset.surface[l][i] = s.surface;
        hitset.fraction[l][i] = static_cast<float>(c.count) / static_cast<float>(n);
        hitset.dir_x[l][i] = s.dir.x;
        hitset.dir_y[l][i] = s.dir.y;
        hitset.dir_z[l][i] = s.dir.z;
      };
      const int first = mode == Hdl32eReturnMode::kLast ? last : strongest;
      put(a, first);
      a_flags[l][i] = flags(first);
      if (mode == Hdl32eReturnMode::kDual && num > 1) {
        const int other = strongest != last ? last : second;  // the sensor's rule
        put(b, other);
        b_flags[l][i] = flags(other);
      }
    }
  }
  alignas(64) float z[kHdl32eNumLasers][kPacket];
  draw_noise(rev, b0, z, out.first);
  measure_ranges(rev, a, z, out.first);
  model_intensity(rev, a, out.first, true);
  draw_noise(rev, b0, z, out.second, 0x5EC0DD0ull);
  measure_ranges(rev, b, z, out.second);
  model_intensity(rev, b, out.second, true);
  std::copy(&a_flags[0][0], &a_flags[0][0] + kChunkLanes, &out.first_flags[0][0]);
  std::copy(&b_flags[0][0], &b_flags[0][0] + kChunkLanes, &out.second_flags[0][0]);
}

std::size_t count_beam_returns(const BeamChunk& c, int count) {
  std::size_t kept = 0;
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    for (int i = 0; i < count; ++i)
      kept += static_cast<std::size_t>(c.first.keep[l][i] + c.second.keep[l][i]);
  }
  return kept;
}

void write_beam_points(const Revolution& rev, int b0, int count, const BeamChunk& c,
                       LidarPoint* out) {
  for (int i = 0; i < count; ++i) {
    const Firing& f = rev.firings[static_cast<std::size_t>(b0 + i)];
    for (int l = 0; l < kHdl32eNumLasers; ++l) {
      const Beam& beam = rev.beams[static_cast<std::size_t>(l)];
      const Direction d = direction_lidar(beam, f.cos_az, f.sin_az);
      for (const auto& [ret, flags] :
           {std::pair{&c.first, &c.first_flags}, {&c.second, &c.second_flags}}) {
        if (ret->keep[l][i] == 0) continue;
        LidarPoint& p = *out++;
        const float range_m = ret->range_m[l][i];
        p.x = range_m * d.x;
        p.y = range_m * d.y;
        p.z = range_m * d.z;
        p.intensity = ret->intensity[l][i];
        p.ring = beam.ring;
        p.time_s = static_cast<float>(f.t_s + beam.slot_s);
        p.azimuth_centideg = f.azimuth_centideg;
        p.range_m = range_m;
        p.label = ret->label[l][i];
        p.returns = (*flags)[l][i];
      }
    }
  }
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
  if (!(range_quantum_m > 0.0f) || !std::isfinite(range_quantum_m))
    return fail("range_quantum_m must be > 0");
  if (!(dropout_probability >= 0.0f && dropout_probability < 1.0f)) {
    return fail("dropout_probability must be in [0, 1)");
  }
  if (!(intensity_gain > 0.0f) || !std::isfinite(intensity_gain))
    return fail("intensity_gain must be > 0");
  if (!(intensity_falloff_m > 0.0f)) return fail("intensity_falloff_m must be > 0");
  if (!(min_intensity >= 0.0f && min_intensity <= 255.0f))
    return fail("min_intensity must be in [0, 255]");
  if (!(sub_rays >= 1 && sub_rays <= kHdl32eMaxSubRays)) return fail("sub_rays must be in [1, 64]");
  if (!(divergence_mrad > 0.0f && divergence_mrad <= 20.0f))
    return fail("divergence_mrad must be in (0, 20]");
  return true;
}

const std::array<float, kHdl32eNumLasers>& hdl32e_elevations_deg() { return kElevationsDeg; }

std::uint16_t hdl32e_ring(int laser) {
  // Rank by elevation, as the ROS driver's calibration does (ties cannot occur here).
  const float el = kElevationsDeg.at(static_cast<std::size_t>(laser));
  return static_cast<std::uint16_t>(std::count_if(kElevationsDeg.begin(), kElevationsDeg.end(),
                                                  [el](float e) { return e < el; }));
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

const char* hdl32e_return_mode_name(Hdl32eReturnMode mode) {
  return mode == Hdl32eReturnMode::kStrongest ? "strongest"
         : mode == Hdl32eReturnMode::kLast    ? "last"
                                              : "dual";
}

LidarScan simulate_revolution(const Raycaster& raycaster,
                              const std::function<Eigen::Isometry3f(double t_s)>& T_world_lidar,
                              double t_start_s, const Hdl32eConfig& config, std::uint64_t seed,
                              std::uint64_t revolution_index, Hdl32eTracing tracing,
                              const MovingRaycaster* moving) {
  std::string why;
  if (!config.IsValid(&why)) throw std::runtime_error("Hdl32eConfig: " + why);
  const int num_firings = hdl32e_firings_per_revolution(config.rotation_hz);
  if (moving != nullptr && moving->empty()) moving = nullptr;
  const bool beam_model = config.sub_rays > 1 || config.return_mode != Hdl32eReturnMode::kStrongest;
  const Revolution rev{&raycaster,
                       moving,
                       num_firings * kHdl32eFiringCycle_s,
                       &config,
                       splitmix64(seed ^ splitmix64(revolution_index)),
                       1.0f / config.range_quantum_m,
                       1.0f / config.intensity_falloff_m,
                       raycaster.triangle_surfaces(),
                       make_gain_reflectance(config.intensity_gain),
                       make_beams(),
                       make_laser_of_ring(),
                       make_firings(T_world_lidar, t_start_s, num_firings),
                       moving != nullptr || beam_model,
                       beam_model,
                       make_sub_ray_offsets(config)};
  const int num_chunks = (num_firings + kPacket - 1) / kPacket;
  auto chunk_count = [num_firings](int k) { return std::min(kPacket, num_firings - k * kPacket); };
  LidarScan scan;
  scan.t_start_s = t_start_s;
  scan.return_mode = config.return_mode;
  if (beam_model) {
    const std::unique_ptr<BeamChunk[]> chunks(new BeamChunk[static_cast<std::size_t>(num_chunks)]);
    std::vector<std::size_t> offset(static_cast<std::size_t>(num_chunks) + 1, 0);
    tbb::parallel_for(
        tbb::blocked_range<int>(0, num_chunks), [&](const tbb::blocked_range<int>& r) {
          const ScopedFlushDenormals ftz_daz;
          for (int k = r.begin(); k < r.end(); ++k) {
            simulate_chunk_beam(rev, k * kPacket, chunk_count(k), tracing, chunks[k]);
            offset[static_cast<std::size_t>(k) + 1] = count_beam_returns(chunks[k], chunk_count(k));
          }
        });
    for (std::size_t k = 1; k < offset.size(); ++k) offset[k] += offset[k - 1];
    scan.points.resize(offset.back());
    tbb::parallel_for(
        tbb::blocked_range<int>(0, num_chunks), [&](const tbb::blocked_range<int>& r) {
          for (int k = r.begin(); k < r.end(); ++k) {
            write_beam_points(rev, k * kPacket, chunk_count(k), chunks[k],
                              scan.points.data() + offset[static_cast<std::size_t>(k)]);
          }
        });
    return scan;
  }

  // Pass 1: trace and model every chunk; pass 2: write each chunk's returns at its offset.
  const std::unique_ptr<ChunkReturns[]> returns(
      new ChunkReturns[static_cast<std::size_t>(num_chunks)]);
  std::vector<std::size_t> offset(static_cast<std::size_t>(num_chunks) + 1, 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, num_chunks), [&](const tbb::blocked_range<int>& r) {
    const ScopedFlushDenormals ftz_daz;
    for (int k = r.begin(); k < r.end(); ++k) {
      offset[static_cast<std::size_t>(k) + 1] =
          simulate_chunk(rev, k * kPacket, chunk_count(k), tracing, returns[k]);
    }
  });
  for (std::size_t k = 1; k < offset.size(); ++k) offset[k] += offset[k - 1];

  scan.points.resize(offset.back());
  tbb::parallel_for(tbb::blocked_range<int>(0, num_chunks), [&](const tbb::blocked_range<int>& r) {
    for (int k = r.begin(); k < r.end(); ++k) {
      const std::size_t begin = offset[static_cast<std::size_t>(k)],
                        end = offset[static_cast<std::size_t>(k) + 1];
      write_points(rev, k * kPacket, chunk_count(k), returns[k], scan.points.data() + begin,
                   end - begin);
    }
  });
  return scan;
}

}  // namespace sim
