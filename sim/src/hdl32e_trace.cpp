// The HDL-32E simulator's tracing: the rays of one chunk of up to 16 firings against the static
// scene (packets of 16 or one ray at a time) and the moving geometry in front of it.

#include <algorithm>
#include <optional>

#include "hdl32e_internal.hpp"

namespace sim::hdl32e_detail {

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

RayPacket16 chunk_packet(const Revolution& rev, const ChunkFirings& cf, int count) {
  RayPacket16 p;
  for (int i = 0; i < kPacket; ++i) {
    p.tmax_m[i] = rev.config->max_range_m;
    p.active[i] = i < count ? -1 : 0;
  }
  std::copy(cf.origin[0], cf.origin[0] + kPacket, p.origin_x);
  std::copy(cf.origin[1], cf.origin[1] + kPacket, p.origin_y);
  std::copy(cf.origin[2], cf.origin[2] + kPacket, p.origin_z);
  return p;
}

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
  RayPacket16 p = chunk_packet(rev, cf, count);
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

}  // namespace sim::hdl32e_detail
