#pragma once
// Internal to the HDL-32E simulator (hdl32e.cpp and its parts): one revolution's geometry, the
// structure-of-arrays chunk of up to 16 firings that the tracing (hdl32e_trace.cpp), the sensor
// model (hdl32e_model.cpp) and the beam model (hdl32e_beam.cpp) pass along, and their entry
// points. simulate_revolution in hdl32e.cpp runs them.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/hdl32e.hpp"
#include "sim/raycaster.hpp"
#include "sim/semantic_class.hpp"

namespace sim::hdl32e_detail {

constexpr int kPacket = RayPacket16::kSize;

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

// ---- The sensor model, one chunk at a time ---------------------------------------------------

// The per-ray results of the model; keep = 1 for a return.
struct ChunkReturns {
  alignas(64) float range_m[kHdl32eNumLasers][kPacket];  // measured: noisy, quantised
  alignas(64) float intensity[kHdl32eNumLasers][kPacket];
  alignas(64) std::uint32_t label[kHdl32eNumLasers][kPacket];
  alignas(64) std::int32_t keep[kHdl32eNumLasers][kPacket];
};

constexpr int kChunkLanes = kHdl32eNumLasers * kPacket;

// ---- The beam model: sub-rays and return modes ----------------------------------------------

// The returns of one chunk under the beam model: `first` is the reported return (the strongest,
// or the last in kLast mode), `second` the other one in kDual mode (keep = 0 where none).
struct BeamChunk {
  ChunkReturns first, second;
  alignas(64) std::uint8_t first_flags[kHdl32eNumLasers][kPacket];
  alignas(64) std::uint8_t second_flags[kHdl32eNumLasers][kPacket];
};

// ---- hdl32e_trace.cpp: the rays of one chunk -------------------------------------------------

ChunkFirings gather_firings(const Revolution& rev, int b0, int count);
// A packet of the chunk's origins, lanes past `count` inactive, every ray reaching max_range_m.
RayPacket16 chunk_packet(const Revolution& rev, const ChunkFirings& cf, int count);
void trace_moving(const Revolution& rev, const ChunkFirings& cf, int l, RayPacket16& p,
                  float* range_m, std::uint8_t* own, TriangleSurface* surface);
void trace_packets(const Revolution& rev, const ChunkFirings& cf, int count, ChunkHits& hits);
void trace_single_rays(const Revolution& rev, const ChunkFirings& cf, int count, ChunkHits& hits);

// ---- hdl32e_model.cpp: the sensor model --------------------------------------------------------

void draw_noise(const Revolution& rev, int b0, float (&z)[kHdl32eNumLasers][kPacket],
                ChunkReturns& out, std::uint64_t salt = 0);
void measure_ranges(const Revolution& rev, const ChunkHits& hits,
                    const float (&z)[kHdl32eNumLasers][kPacket], ChunkReturns& out);
void model_intensity(const Revolution& rev, const ChunkHits& hits, ChunkReturns& out,
                     bool use_fraction = false);

// ---- hdl32e_beam.cpp: the beam model -----------------------------------------------------------

std::vector<std::array<float, 2>> make_sub_ray_offsets(const Hdl32eConfig& config);
void simulate_chunk_beam(const Revolution& rev, int b0, int count, Hdl32eTracing tracing,
                         BeamChunk& out);
std::size_t count_beam_returns(const BeamChunk& c, int count);
void write_beam_points(const Revolution& rev, int b0, int count, const BeamChunk& c,
                       LidarPoint* out);

}  // namespace sim::hdl32e_detail
