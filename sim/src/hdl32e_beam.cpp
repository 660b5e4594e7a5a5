// The HDL-32E simulator's beam model: a beam of sub-rays spread over its divergence cone, whose
// hits form return candidates, and the return mode that picks which are reported
// (docs/SCENARIOS.md "The LiDAR's stream and beam").

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "hdl32e_internal.hpp"
#include "ugvreg/constants.hpp"

namespace sim::hdl32e_detail {

// Sub-ray j of n: a sunflower pattern over the disc of the beam's half-angle (equal areas).
std::vector<std::array<float, 2>> make_sub_ray_offsets(const Hdl32eConfig& config) {
  std::vector<std::array<float, 2>> offsets;
  if (config.sub_rays <= 1) {
    offsets.push_back({0.0f, 0.0f});
    return offsets;
  }
  const double half_angle = 0.5e-3 * config.divergence_mrad;
  const double golden = ugvreg::kPi * (3.0 - std::sqrt(5.0));
  for (int j = 0; j < config.sub_rays; ++j) {
    const double rho = half_angle * std::sqrt((j + 0.5) / config.sub_rays), theta = golden * j;
    offsets.push_back(
        {static_cast<float>(rho * std::cos(theta)), static_cast<float>(rho * std::sin(theta))});
  }
  return offsets;
}

namespace {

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

// The chunk's sub-ray hits are sub-ray-major: sub-ray j of laser l in firing lane i is at
// sub[sub_index(j, l, i)].
std::size_t sub_index(int j, int l, int i) {
  return (static_cast<std::size_t>(j) * kHdl32eNumLasers + static_cast<std::size_t>(l)) * kPacket +
         static_cast<std::size_t>(i);
}

// Traces every sub-ray of every beam of the chunk (packets of 16, or one ray at a time), with the
// moving geometry in front of the static hits.
std::vector<SubHit> trace_sub_rays(const Revolution& rev, const ChunkFirings& cf, int count,
                                   Hdl32eTracing tracing) {
  const int n = static_cast<int>(rev.sub_ray_offsets.size());
  std::vector<SubHit> sub(static_cast<std::size_t>(n) * kChunkLanes);
  auto at = [&](int j, int l, int i) -> SubHit& { return sub[sub_index(j, l, i)]; };
  RayPacket16 p = chunk_packet(rev, cf, count);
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
  return sub;
}

// Per ray: the candidates, then the reported returns into two ChunkHits: `a` the first (the
// strongest, or the last in kLast mode), `b` in kDual mode the other one.
void pick_returns(const Revolution& rev, const std::vector<SubHit>& sub, ChunkHits& a, ChunkHits& b,
                  std::uint8_t (&a_flags)[kHdl32eNumLasers][kPacket],
                  std::uint8_t (&b_flags)[kHdl32eNumLasers][kPacket]) {
  const int n = static_cast<int>(rev.sub_ray_offsets.size());
  auto at = [&](int j, int l, int i) -> const SubHit& { return sub[sub_index(j, l, i)]; };
  const Hdl32eReturnMode mode = rev.config->return_mode;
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
}

}  // namespace

void simulate_chunk_beam(const Revolution& rev, int b0, int count, Hdl32eTracing tracing,
                         BeamChunk& out) {
  const ChunkFirings cf = gather_firings(rev, b0, count);
  const std::vector<SubHit> sub = trace_sub_rays(rev, cf, count, tracing);
  ChunkHits a, b;
  alignas(64) std::uint8_t a_flags[kHdl32eNumLasers][kPacket] = {},
                           b_flags[kHdl32eNumLasers][kPacket] = {};
  pick_returns(rev, sub, a, b, a_flags, b_flags);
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

}  // namespace sim::hdl32e_detail
