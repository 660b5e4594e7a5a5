// The HDL-32E simulator's sensor model, one chunk of rays at a time: Gaussian range noise and
// drop-outs from counter-based hashes of the ray index, quantised ranges, Lambertian intensity.

#include <emmintrin.h>

#include <cmath>
#include <cstdint>

#include "hdl32e_internal.hpp"
#include "sim/rng.hpp"

namespace sim::hdl32e_detail {
namespace {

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

}  // namespace

// Standard normal draws z and drop-out decisions (keep = 0) of every ray of the chunk, from the
// hash key of ray index 32 b + l.
void draw_noise(const Revolution& rev, int b0, float (&z)[kHdl32eNumLasers][kPacket],
                ChunkReturns& out, std::uint64_t salt) {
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
                     bool use_fraction) {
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

}  // namespace sim::hdl32e_detail
