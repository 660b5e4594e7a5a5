// Ground: square tiles of ground_cell_m cut along the kerb line (road() = 0) and the sidewalks'
// inner edge (paved() = 0); each piece's material from its centroid; the road pieces on the
// terrain, the rest a kerb higher, vertical kerb faces along the cut.

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>
#include <utility>

#include "organic_site.hpp"

namespace sim::gen::organic {
namespace {

struct Vert {
  Vector2f p;
  float f;      // the field clipped by
  bool on_cut;  // made by the cut (f = 0)
};

// The part of polygon `poly` where field < 0 (keep_negative) or >= 0. A cut point on an edge is
// computed from the edge's endpoints in a fixed order, so neighbouring tiles share it exactly.
std::vector<Vert> clip(const std::vector<Vert>& poly, bool keep_negative) {
  std::vector<Vert> out;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vert& a = poly[i];
    const Vert& b = poly[(i + 1) % poly.size()];
    const bool ia = (a.f < 0.0f) == keep_negative, ib = (b.f < 0.0f) == keep_negative;
    if (ia) out.push_back(a);
    if (ia != ib) {
      const bool ordered = a.p.x() < b.p.x() || (a.p.x() == b.p.x() && a.p.y() < b.p.y());
      const Vert& lo = ordered ? a : b;
      const Vert& hi = ordered ? b : a;
      const float t = lo.f / (lo.f - hi.f);
      out.push_back({lo.p + (hi.p - lo.p) * t, 0.0f, true});
    }
  }
  return out;
}

std::string_view raised_material(const Plan& plan, const Vector2f& c, bool sidewalk) {
  const int b = plan.block_at(c);
  const int variant = b < 0 ? 0 : plan.block_variant[static_cast<std::size_t>(b)];
  if (sidewalk) return variant == 0 ? "sidewalk_concrete" : "sidewalk_paving";
  if (b < 0) return kGrassMaterials[0];
  const SiteBlock::Kind kind = plan.blocks[static_cast<std::size_t>(b)].kind;
  if (kind == SiteBlock::Kind::kPark && plan.footpath_distance(c) < 1.0f) return "sidewalk_paving";
  if (kind == SiteBlock::Kind::kPlaza) return "sidewalk_plaza";
  if (kind == SiteBlock::Kind::kPark || plan.block_lawn[static_cast<std::size_t>(b)])
    return kGrassMaterials[static_cast<std::size_t>(variant)];
  return "sidewalk_plaza";
}

}  // namespace

void build_ground(Builder& mb, const Plan& plan) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  const int n = std::max(1, static_cast<int>(std::ceil(cfg.size_m / cfg.ground_cell_m - 1e-4f)));
  const float cell = cfg.size_m / static_cast<float>(n);
  auto coord = [&](int i) { return i == n ? cfg.size_m : cell * static_cast<float>(i); };
  std::vector<float> road_f(static_cast<std::size_t>((n + 1) * (n + 1))), paved_f(road_f.size());
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const Vector2f p(coord(i), coord(j));
      road_f[static_cast<std::size_t>(j * (n + 1) + i)] = plan.road(p);
      paved_f[static_cast<std::size_t>(j * (n + 1) + i)] = plan.paved(p);
    }
  }
  const std::uint16_t kerb = mb.material("sidewalk_kerb");
  auto z_at = [&](const Vector2f& p, bool raised) {
    return plan.terrain.height(p) + (raised ? cfg.kerb_height_m : 0.0f);
  };
  auto emit = [&](const std::vector<Vert>& poly, bool raised, std::uint16_t m) {
    if (poly.size() < 3) return;
    std::vector<int> ids;
    for (const Vert& v : poly)
      ids.push_back(mb.vertex(Vector3f(v.p.x(), v.p.y(), z_at(v.p, raised))));
    for (std::size_t k = 1; k + 1 < ids.size(); ++k) mb.tri(ids[0], ids[k], ids[k + 1], m);
  };
  auto centroid = [](const std::vector<Vert>& poly) {
    Vector2f c = Vector2f::Zero();
    for (const Vert& v : poly) c += v.p;
    return Vector2f(c / static_cast<float>(std::max<std::size_t>(1, poly.size())));
  };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      std::vector<Vert> square;
      for (const auto& [di, dj] :
           std::array<std::pair<int, int>, 4>{{{0, 0}, {1, 0}, {1, 1}, {0, 1}}}) {
        const std::size_t k = static_cast<std::size_t>((j + dj) * (n + 1) + i + di);
        square.push_back({Vector2f(coord(i + di), coord(j + dj)), road_f[k], false});
      }
      // Road (and parking lot) part.
      const std::vector<Vert> road = clip(square, true);
      if (road.size() >= 3) {
        const Vector2f c = centroid(road);
        std::string_view name = kRoadMaterials[0];
        if (std::none_of(plan.lots.begin(), plan.lots.end(),
                         [&](const Rect& r) { return r.sdf(c) < 0.0f; })) {
          name = road_material(cfg.seed, 1000000u + static_cast<std::uint64_t>(
                                                        plan.net.street[plan.nearest_piece(c)]));
        }
        emit(road, false, mb.material(name));
        // Kerb faces along the cut, facing the road (the road polygon runs counter-clockwise).
        for (std::size_t k = 0; k < road.size(); ++k) {
          const Vert& a = road[k];
          const Vert& b = road[(k + 1) % road.size()];
          if (!a.on_cut || !b.on_cut || (a.p - b.p).norm() < 1e-5f) continue;
          mb.quad(Vector3f(b.p.x(), b.p.y(), z_at(b.p, false)),
                  Vector3f(a.p.x(), a.p.y(), z_at(a.p, false)),
                  Vector3f(a.p.x(), a.p.y(), z_at(a.p, true)),
                  Vector3f(b.p.x(), b.p.y(), z_at(b.p, true)), kerb);
        }
      }
      // The raised part, split into sidewalk and the blocks' open ground.
      std::vector<Vert> raised = clip(square, false);
      if (raised.size() < 3) continue;
      for (Vert& v : raised) {
        v.f = v.on_cut ? plan.paved(v.p)
                       : paved_f[static_cast<std::size_t>(std::lround(v.p.y() / cell) * (n + 1) +
                                                          std::lround(v.p.x() / cell))];
        v.on_cut = false;
      }
      for (const bool sidewalk : {true, false}) {
        const std::vector<Vert> part = clip(raised, sidewalk);
        if (part.size() >= 3)
          emit(part, true, mb.material(raised_material(plan, centroid(part), sidewalk)));
      }
    }
  }
  // Painted bays: 12 cm lines, 5 mm above the lot.
  const std::uint16_t paint = mb.material("road_marking_white");
  for (const Rect& r : plan.lots) {
    auto line = [&](const Vector2f& a, const Vector2f& b) {
      const Vector2f side = left_of((b - a).normalized()) * 0.06f;
      const std::array<Vector2f, 4> q{a - side, b - side, b + side, a + side};
      std::array<int, 4> ids{};
      for (std::size_t k = 0; k < 4; ++k)
        ids[k] = mb.vertex(Vector3f(q[k].x(), q[k].y(), plan.terrain.height(q[k]) + 0.005f));
      mb.quad(ids[0], ids[1], ids[2], ids[3], paint);
    };
    const int bays = static_cast<int>(std::lround(r.length / 2.5f));
    const bool two_rows = r.depth > 12.0f;
    for (int k = 0; k <= bays; ++k) {
      const Vector2f a = r.origin + r.u * (2.5f * static_cast<float>(k) + (k == 0      ? 0.1f
                                                                           : k == bays ? -0.1f
                                                                                       : 0.0f));
      line(a + r.v * 0.1f, a + r.v * 5.0f);
      if (two_rows) line(a + r.v * (r.depth - 5.0f), a + r.v * (r.depth - 0.1f));
    }
    line(r.origin + r.v * 5.0f, r.origin + r.v * 5.0f + r.u * r.length);
    if (two_rows)
      line(r.origin + r.v * (r.depth - 5.0f), r.origin + r.v * (r.depth - 5.0f) + r.u * r.length);
  }
}

}  // namespace sim::gen::organic
