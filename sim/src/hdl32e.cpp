// The HDL-32E simulator: the configuration's rules, the beam table and timing (the common
// ugvreg/hdl32e.hpp), and simulate_revolution, which sets up one revolution and runs its chunks of
// firings in parallel through the tracing (hdl32e_trace.cpp), the sensor model (hdl32e_model.cpp)
// and the beam model (hdl32e_beam.cpp), then writes their returns in order.

#include "sim/hdl32e.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "hdl32e_internal.hpp"
#include "sim/rng.hpp"
#include "ugvreg/constants.hpp"
#include "ugvreg/hdl32e.hpp"

namespace sim {
namespace {

using namespace hdl32e_detail;

std::array<Beam, kHdl32eNumLasers> make_beams() {
  std::array<Beam, kHdl32eNumLasers> beams{};
  for (int l = 0; l < kHdl32eNumLasers; ++l) {
    const double el = ugvreg::deg_to_rad(static_cast<double>(ugvreg::hdl32e::kElevationsDeg[l]));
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
    const double az = f.azimuth_centideg * ugvreg::kRadPerCentidegree;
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

const std::array<float, kHdl32eNumLasers>& hdl32e_elevations_deg() {
  return ugvreg::hdl32e::kElevationsDeg;
}

std::uint16_t hdl32e_ring(int laser) {
  return ugvreg::hdl32e::kRingOfLaser.at(static_cast<std::size_t>(laser));
}

int hdl32e_laser(std::uint16_t ring) {
  if (ring >= kHdl32eNumLasers) {
    throw std::out_of_range("hdl32e_laser: ring " + std::to_string(ring) + " is not in 0..31");
  }
  return ugvreg::hdl32e::kLaserOfRing[ring];
}

int hdl32e_firings_per_revolution(double rotation_hz) {
  return ugvreg::hdl32e::firings_per_revolution(rotation_hz);
}

double hdl32e_revolution_duration_s(double rotation_hz) {
  return hdl32e_firings_per_revolution(rotation_hz) * kHdl32eFiringCycle_s;
}

double hdl32e_laser_time_s(int firing, int laser) {
  return ugvreg::hdl32e::laser_time_s(firing, laser);
}

std::uint16_t hdl32e_azimuth_centideg(int firing, int firings_per_revolution) {
  return ugvreg::hdl32e::azimuth_centideg(firing, firings_per_revolution);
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
                       ugvreg::hdl32e::kLaserOfRing,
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
