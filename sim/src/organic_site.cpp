// The organic layout (docs/SCENES.md "Organic layout"): a rotated, jittered lattice of streets
// with some links removed (T-junctions), diagonals added (Y-junctions), curved links, several
// widths and cul-de-sacs; the faces of that network are the blocks (parks with footpaths,
// plazas, parking lots, built blocks whose buildings follow the street edges). The ground is a
// regular tile grid cut along the kerb and sidewalk lines (the zero sets of distance fields), on
// the terrain.

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "generator_parts.hpp"

namespace sim::gen {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

Vector2f left_of(const Vector2f& u) { return {-u.y(), u.x()}; }

float segment_distance(const Vector2f& p, const Vector2f& a, const Vector2f& b) {
  const Vector2f d = b - a;
  const float len2 = d.squaredNorm();
  const float t = len2 > 0.0f ? std::clamp((p - a).dot(d) / len2, 0.0f, 1.0f) : 0.0f;
  return (p - (a + t * d)).norm();
}

float polygon_area(const std::vector<Vector2f>& poly) {
  float a = 0.0f;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vector2f& p = poly[i];
    const Vector2f& q = poly[(i + 1) % poly.size()];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5f * a;
}

bool inside_polygon(const std::vector<Vector2f>& poly, const Vector2f& p) {
  bool in = false;
  for (std::size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vector2f& a = poly[i];
    const Vector2f& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}

// Sutherland–Hodgman against the square [0, size]².
std::vector<Vector2f> clip_to_square(std::vector<Vector2f> poly, float size) {
  for (int side = 0; side < 4; ++side) {
    auto value = [&](const Vector2f& p) {  // >= 0 inside
      switch (side) {
        case 0:
          return p.x();
        case 1:
          return size - p.x();
        case 2:
          return p.y();
        default:
          return size - p.y();
      }
    };
    std::vector<Vector2f> out;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vector2f& a = poly[i];
      const Vector2f& b = poly[(i + 1) % poly.size()];
      const float va = value(a), vb = value(b);
      if (va >= 0.0f) out.push_back(a);
      if ((va >= 0.0f) != (vb >= 0.0f)) out.push_back(a + (b - a) * (va / (va - vb)));
    }
    poly = std::move(out);
    if (poly.empty()) break;
  }
  return poly;
}

// An oriented rectangle: corner c0 and its two sides (c0 + s*u*len + t*v*wid, s, t in [0, 1]).
struct Rect {
  Vector2f origin, u, v;  // u, v unit, v = left of u
  float length = 0.0f, depth = 0.0f;
  std::array<Vector2f, 4> corners() const {
    return {origin, origin + u * length, origin + u * length + v * depth,
            origin + v * depth};  // counter-clockwise
  }
  Vector2f centre() const { return origin + 0.5f * (u * length + v * depth); }
  float sdf(const Vector2f& p) const {  // signed distance, negative inside
    const Vector2f q = p - centre();
    const Vector2f d(std::abs(q.dot(u)) - 0.5f * length, std::abs(q.dot(v)) - 0.5f * depth);
    return d.cwiseMax(0.0f).norm() + std::min(std::max(d.x(), d.y()), 0.0f);
  }
};

bool rects_overlap(const Rect& a, const Rect& b, float margin) {
  for (const Rect* r : {&a, &b}) {
    for (const Vector2f& axis : {r->u, r->v}) {
      float amin = kInf, amax = -kInf, bmin = kInf, bmax = -kInf;
      for (const Vector2f& c : a.corners()) {
        amin = std::min(amin, c.dot(axis));
        amax = std::max(amax, c.dot(axis));
      }
      for (const Vector2f& c : b.corners()) {
        bmin = std::min(bmin, c.dot(axis));
        bmax = std::max(bmax, c.dot(axis));
      }
      if (amax + margin <= bmin || bmax + margin <= amin) return false;
    }
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// The street network: nodes and straight pieces (a curved street is a chain of pieces).

struct Net {
  std::vector<Vector2f> nodes;
  std::vector<std::array<int, 2>> pieces;
  std::vector<float> width;
  std::vector<int> street;        // the lattice line or link it belongs to (material variant)
  std::vector<Vector2f> circles;  // cul-de-sac turning circles (centres)
  std::vector<float> circle_radius;
  int add_node(const Vector2f& p) {
    nodes.push_back(p);
    return static_cast<int>(nodes.size()) - 1;
  }
  void add_piece(int a, int b, float w, int s) {
    pieces.push_back({a, b});
    width.push_back(w);
    street.push_back(s);
  }
  Vector2f a(std::size_t k) const { return nodes[static_cast<std::size_t>(pieces[k][0])]; }
  Vector2f b(std::size_t k) const { return nodes[static_cast<std::size_t>(pieces[k][1])]; }
};

bool segments_cross(const Vector2f& a, const Vector2f& b, const Vector2f& c, const Vector2f& d) {
  auto orient = [](const Vector2f& p, const Vector2f& q, const Vector2f& r) {
    return (q.x() - p.x()) * (r.y() - p.y()) - (q.y() - p.y()) * (r.x() - p.x());
  };
  const float d1 = orient(c, d, a), d2 = orient(c, d, b), d3 = orient(a, b, c),
              d4 = orient(a, b, d);
  return ((d1 > 0.0f) != (d2 > 0.0f)) && ((d3 > 0.0f) != (d4 > 0.0f)) && d1 != 0.0f && d2 != 0.0f &&
         d3 != 0.0f && d4 != 0.0f;
}

struct Link {  // a lattice link before it is cut into pieces
  int a, b;
  float width;
  int street;
  bool diagonal = false;
  float sagitta = 0.0f;  // signed bend, m
};

// A rotated, jittered lattice covering the site, with links removed, diagonals and bends.
Net make_network(const SceneGeneratorConfig& cfg) {
  const float w = cfg.road_width_m;
  const float spacing = 0.5f * (cfg.block_min_m + cfg.block_max_m) + w;
  Rng rng(cfg.seed, kOrganicLattice);
  const float angle = (rng.chance(0.5f) ? 1.0f : -1.0f) * rng.uniform(0.15f, 0.6f);
  const Eigen::Rotation2Df rot(angle);
  const Vector2f centre = Vector2f::Constant(0.5f * cfg.size_m) +
                          Vector2f(rng.uniform(-0.5f, 0.5f), rng.uniform(-0.5f, 0.5f)) * spacing;
  const int n = static_cast<int>(std::ceil(0.75f * cfg.size_m / spacing)) + 1;
  const int side = 2 * n + 1;
  Net net;
  auto id = [side, n](int i, int j) { return (j + n) * side + (i + n); };
  for (int j = -n; j <= n; ++j) {
    for (int i = -n; i <= n; ++i) {
      const Vector2f jitter(rng.uniform(-0.2f, 0.2f), rng.uniform(-0.2f, 0.2f));
      net.add_node(
          centre +
          rot * ((Vector2f(static_cast<float>(i), static_cast<float>(j)) + jitter) * spacing));
    }
  }
  // Street widths per lattice line: avenues, streets, lanes.
  // The middle row is always an avenue.
  auto line_width = [&](std::uint64_t line) {
    Rng r(cfg.seed, kOrganicEdges, line);
    const float u = r.uniform();
    if (line == static_cast<std::uint64_t>(n)) return 1.35f * w;
    return u < 0.15f ? 1.35f * w : u < 0.7f ? w : std::max(5.5f, 0.75f * w);
  };
  std::vector<Link> links;
  for (int j = -n; j <= n; ++j) {
    for (int i = -n; i <= n; ++i) {
      if (i < n)
        links.push_back(
            {id(i, j), id(i + 1, j), line_width(static_cast<std::uint64_t>(j + n)), j + n});
      if (j < n)
        links.push_back({id(i, j), id(i, j + 1),
                         line_width(1000u + static_cast<std::uint64_t>(i + n)), 1000 + i + n});
    }
  }
  // Removals (T-junctions and merged blocks), never leaving a node with fewer than 3 links.
  std::vector<int> degree(net.nodes.size(), 0);
  for (const Link& l : links) {
    ++degree[static_cast<std::size_t>(l.a)];
    ++degree[static_cast<std::size_t>(l.b)];
  }
  std::vector<char> removed(links.size(), 0);
  for (std::size_t k = 0; k < links.size(); ++k) {
    Rng r(cfg.seed, kOrganicEdges, 100000 + k);
    if (!r.chance(0.14f) || degree[static_cast<std::size_t>(links[k].a)] < 4 ||
        degree[static_cast<std::size_t>(links[k].b)] < 4)
      continue;
    removed[k] = 1;
    --degree[static_cast<std::size_t>(links[k].a)];
    --degree[static_cast<std::size_t>(links[k].b)];
  }
  auto has = [&](int a, int b) {
    for (std::size_t k = 0; k < links.size(); ++k) {
      if (!removed[k] &&
          ((links[k].a == a && links[k].b == b) || (links[k].a == b && links[k].b == a)))
        return true;
    }
    return false;
  };
  // Diagonals across whole cells (Y-junctions, triangular blocks); their cells' sides stay
  // straight.
  std::vector<char> straight(net.nodes.size(), 0);
  std::vector<Link> kept;
  for (std::size_t k = 0; k < links.size(); ++k) {
    if (!removed[k]) kept.push_back(links[k]);
  }
  for (int j = -n; j < n; ++j) {
    for (int i = -n; i < n; ++i) {
      Rng r(cfg.seed, kOrganicEdges, 200000 + static_cast<std::uint64_t>(id(i, j)));
      if (!r.chance(0.16f)) continue;
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (!has(a, b) || !has(b, c) || !has(c, d) || !has(d, a)) continue;
      const bool rising = r.chance(0.5f);
      kept.push_back({rising ? a : b, rising ? c : d,
                      std::max(5.5f, r.chance(0.5f) ? w : 0.75f * w), 2000 + id(i, j), true});
      for (const int q : {a, b, c, d}) straight[static_cast<std::size_t>(q)] = 1;
    }
  }
  // Bends: a quadratic arc through the link's midpoint offset by the sagitta.
  for (std::size_t k = 0; k < kept.size(); ++k) {
    Link& l = kept[k];
    Rng r(cfg.seed, kOrganicEdges, 300000 + k);
    if (l.diagonal || straight[static_cast<std::size_t>(l.a)] ||
        straight[static_cast<std::size_t>(l.b)] || !r.chance(0.5f))
      continue;
    const float len =
        (net.nodes[static_cast<std::size_t>(l.b)] - net.nodes[static_cast<std::size_t>(l.a)])
            .norm();
    l.sagitta = (r.chance(0.5f) ? 1.0f : -1.0f) * r.uniform(0.05f, 0.1f) * len;
  }
  // Cut into pieces; a bend that would cross another link is straightened.
  auto shape = [&](const Link& l) {
    const Vector2f pa = net.nodes[static_cast<std::size_t>(l.a)],
                   pb = net.nodes[static_cast<std::size_t>(l.b)];
    std::vector<Vector2f> pts{pa};
    if (l.sagitta != 0.0f) {
      const Vector2f ctrl = 0.5f * (pa + pb) + left_of((pb - pa).normalized()) * (2.0f * l.sagitta);
      for (int s = 1; s < 6; ++s) {
        const float t = static_cast<float>(s) / 6.0f;
        pts.push_back((1 - t) * (1 - t) * pa + 2 * t * (1 - t) * ctrl + t * t * pb);
      }
    }
    pts.push_back(pb);
    return pts;
  };
  std::vector<std::vector<Vector2f>> shapes;
  for (const Link& l : kept) shapes.push_back(shape(l));
  for (std::size_t k = 0; k < kept.size(); ++k) {
    if (kept[k].sagitta == 0.0f) continue;
    bool crosses = false;
    for (std::size_t m = 0; m < kept.size() && !crosses; ++m) {
      if (m == k) continue;
      for (std::size_t i = 0; i + 1 < shapes[k].size() && !crosses; ++i) {
        for (std::size_t j = 0; j + 1 < shapes[m].size() && !crosses; ++j) {
          crosses = segments_cross(shapes[k][i], shapes[k][i + 1], shapes[m][j], shapes[m][j + 1]);
        }
      }
    }
    if (crosses) {
      kept[k].sagitta = 0.0f;
      shapes[k] = shape(kept[k]);
    }
  }
  for (std::size_t k = 0; k < kept.size(); ++k) {
    int prev = kept[k].a;
    for (std::size_t i = 1; i + 1 < shapes[k].size(); ++i) {
      const int next = net.add_node(shapes[k][i]);
      net.add_piece(prev, next, kept[k].width, kept[k].street);
      prev = next;
    }
    net.add_piece(prev, kept[k].b, kept[k].width, kept[k].street);
  }
  return net;
}

// Faces of the planar network, counter-clockwise (the unbounded face, clockwise, is dropped).
std::vector<std::vector<Vector2f>> network_faces(const Net& net) {
  const std::size_t n = net.nodes.size();
  std::vector<std::vector<int>> out(n);  // half-edge ids 2k (a->b), 2k+1 (b->a), sorted by angle
  auto from = [&](int h) {
    return net.pieces[static_cast<std::size_t>(h / 2)][static_cast<std::size_t>(h % 2)];
  };
  auto to = [&](int h) {
    return net.pieces[static_cast<std::size_t>(h / 2)][static_cast<std::size_t>(1 - h % 2)];
  };
  for (std::size_t k = 0; k < net.pieces.size(); ++k) {
    out[static_cast<std::size_t>(net.pieces[k][0])].push_back(static_cast<int>(2 * k));
    out[static_cast<std::size_t>(net.pieces[k][1])].push_back(static_cast<int>(2 * k + 1));
  }
  auto angle = [&](int h) {
    const Vector2f d =
        net.nodes[static_cast<std::size_t>(to(h))] - net.nodes[static_cast<std::size_t>(from(h))];
    return std::atan2(d.y(), d.x());
  };
  for (auto& hs : out)
    std::sort(hs.begin(), hs.end(), [&](int x, int y) { return angle(x) < angle(y); });
  std::vector<char> used(2 * net.pieces.size(), 0);
  std::vector<std::vector<Vector2f>> faces;
  for (std::size_t h0 = 0; h0 < used.size(); ++h0) {
    if (used[h0]) continue;
    std::vector<Vector2f> face;
    int h = static_cast<int>(h0);
    for (std::size_t guard = 0; !used[static_cast<std::size_t>(h)] && guard < used.size();
         ++guard) {
      used[static_cast<std::size_t>(h)] = 1;
      face.push_back(net.nodes[static_cast<std::size_t>(from(h))]);
      const std::vector<int>& around = out[static_cast<std::size_t>(to(h))];
      const int twin = h ^ 1;
      const std::size_t at =
          static_cast<std::size_t>(std::find(around.begin(), around.end(), twin) - around.begin());
      h = around[(at + around.size() - 1) %
                 around.size()];  // the next edge clockwise from the twin
    }
    if (face.size() >= 3 && polygon_area(face) > 0.0f) faces.push_back(std::move(face));
  }
  return faces;
}

// ---------------------------------------------------------------------------------------------
// The site plan

struct Plan {
  const SceneGeneratorConfig& cfg;
  const Terrain& terrain;
  Net net;
  std::vector<SiteBlock> blocks;
  std::vector<int> block_variant;
  std::vector<char> block_lawn;
  std::vector<Rect> lots;                                // parking lots, at road level
  std::vector<std::pair<Vector2f, Vector2f>> footpaths;  // over park lawns, 2 m wide
  struct Building {
    Rect r;
    float base_z, top_z;
    int style, roof;
  };
  std::vector<Building> buildings;
  std::vector<Vector2f> junctions;  // nodes where three or more streets meet
  // The pieces within kReach (plus their half width and sidewalk) of each cell of a kCell grid
  // over the site, in increasing order, so that a field costs the same whatever the site's size.
  // Fields are clamped at kReach (every decision below compares them with a few metres).
  static constexpr float kCell = 16.0f, kReach = 25.0f;
  int index_n = 0;
  std::vector<std::vector<int>> index;  // empty until build_index(): every piece is a candidate

  void build_index() {
    index_n = static_cast<int>(std::ceil(cfg.size_m / kCell)) + 2;  // cells from -kCell
    index.assign(static_cast<std::size_t>(index_n * index_n), {});
    for (std::size_t k = 0; k < net.pieces.size(); ++k) {
      const float grow = kReach + 0.5f * net.width[k] + cfg.sidewalk_width_m;
      const Vector2f lo = net.a(k).cwiseMin(net.b(k)) - Vector2f::Constant(grow),
                     hi = net.a(k).cwiseMax(net.b(k)) + Vector2f::Constant(grow);
      const int i0 = std::max(0, static_cast<int>(std::floor(lo.x() / kCell)) + 1),
                i1 = std::min(index_n - 1, static_cast<int>(std::floor(hi.x() / kCell)) + 1);
      const int j0 = std::max(0, static_cast<int>(std::floor(lo.y() / kCell)) + 1),
                j1 = std::min(index_n - 1, static_cast<int>(std::floor(hi.y() / kCell)) + 1);
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i)
          index[static_cast<std::size_t>(j * index_n + i)].push_back(static_cast<int>(k));
      }
    }
  }
  template <typename F>
  void for_pieces_near(const Vector2f& p, F&& f) const {
    if (index.empty()) {
      for (std::size_t k = 0; k < net.pieces.size(); ++k) f(k);
      return;
    }
    const int i = std::clamp(static_cast<int>(std::floor(p.x() / kCell)) + 1, 0, index_n - 1);
    const int j = std::clamp(static_cast<int>(std::floor(p.y() / kCell)) + 1, 0, index_n - 1);
    for (const int k : index[static_cast<std::size_t>(j * index_n + i)])
      f(static_cast<std::size_t>(k));
  }

  // Signed distance to the road surface (streets, turning circles, parking lots): < 0 on it.
  float road(const Vector2f& p) const {
    float f = kReach;
    for_pieces_near(p, [&](std::size_t k) {
      f = std::min(f, segment_distance(p, net.a(k), net.b(k)) - 0.5f * net.width[k]);
    });
    for (std::size_t k = 0; k < net.circles.size(); ++k)
      f = std::min(f, (p - net.circles[k]).norm() - net.circle_radius[k]);
    for (const Rect& r : lots) f = std::min(f, r.sdf(p));
    return f;
  }
  // ... to the outer edge of the sidewalks (streets and turning circles): < 0 on road or sidewalk.
  float paved(const Vector2f& p) const {
    const float sw = cfg.sidewalk_width_m;
    float f = kReach;
    for_pieces_near(p, [&](std::size_t k) {
      f = std::min(f, segment_distance(p, net.a(k), net.b(k)) - 0.5f * net.width[k] - sw);
    });
    for (std::size_t k = 0; k < net.circles.size(); ++k)
      f = std::min(f, (p - net.circles[k]).norm() - net.circle_radius[k] - sw);
    return f;
  }
  // The piece whose road is nearest (the first of equals); for points near a road.
  std::size_t nearest_piece(const Vector2f& p) const {
    std::size_t best = 0;
    float d = kInf;
    for_pieces_near(p, [&](std::size_t k) {
      const float e = segment_distance(p, net.a(k), net.b(k)) - 0.5f * net.width[k];
      if (e < d) {
        d = e;
        best = k;
      }
    });
    return best;
  }
  int block_at(const Vector2f& p) const {
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      if (inside_polygon(blocks[k].polygon_m, p)) return static_cast<int>(k);
    }
    return -1;
  }
  float building_clearance(const Vector2f& p) const {
    float d = std::min(cfg.size_m - p.maxCoeff(), p.minCoeff());
    for (const Building& b : buildings) d = std::min(d, b.r.sdf(p));
    return d;
  }
  float footpath_distance(const Vector2f& p) const {
    float d = kInf;
    for (const auto& [a, b] : footpaths) d = std::min(d, segment_distance(p, a, b));
    return d;
  }
  // A rectangle for a building or lot: inside its block, off every road and sidewalk.
  bool fits(const Rect& r, int block, float paved_margin) const {
    const auto c = r.corners();
    std::vector<Vector2f> probes(c.begin(), c.end());
    for (int k = 0; k < 4; ++k)
      probes.push_back(0.5f *
                       (c[static_cast<std::size_t>(k)] + c[static_cast<std::size_t>((k + 1) % 4)]));
    probes.push_back(r.centre());
    for (const Vector2f& p : probes) {
      if (!inside_polygon(blocks[static_cast<std::size_t>(block)].polygon_m, p) ||
          paved(p) < paved_margin)
        return false;
      if (p.minCoeff() < 1.0f || p.maxCoeff() > cfg.size_m - 1.0f) return false;
    }
    for (const Rect& l : lots) {
      if (rects_overlap(r, l, 1.0f)) return false;
    }
    for (const Building& b : buildings) {
      if (rects_overlap(r, b.r, 1.5f)) return false;
    }
    return true;
  }
  // The block's sides that run along a street: (start, end, street width).
  std::vector<std::array<float, 5>> street_sides(int block) const {
    std::vector<std::array<float, 5>> sides;
    const std::vector<Vector2f>& poly = blocks[static_cast<std::size_t>(block)].polygon_m;
    for (std::size_t i = 0; i < poly.size(); ++i) {
      const Vector2f a = poly[i], b = poly[(i + 1) % poly.size()];
      if ((b - a).norm() < 4.0f) continue;
      const std::size_t k = nearest_piece(0.5f * (a + b));
      if (segment_distance(0.5f * (a + b), net.a(k), net.b(k)) > 0.5f) continue;  // the site's edge
      sides.push_back({a.x(), a.y(), b.x(), b.y(), net.width[k]});
    }
    return sides;
  }
};

void add_cul_de_sacs(Plan& plan) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  std::vector<std::size_t> order(plan.blocks.size());
  std::iota(order.begin(), order.end(), 0);
  Rng rng(cfg.seed, kOrganicCulDeSac);
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(i)))]);
  int made = 0;
  for (const std::size_t k : order) {
    if (made >= cfg.num_cul_de_sacs) break;
    if (plan.blocks[k].kind != SiteBlock::Kind::kBuilt ||
        polygon_area(plan.blocks[k].polygon_m) < 1800.0f)
      continue;
    const auto sides = plan.street_sides(static_cast<int>(k));
    if (sides.empty()) continue;
    const auto& s = *std::max_element(sides.begin(), sides.end(), [](const auto& x, const auto& y) {
      return Vector2f(x[2] - x[0], x[3] - x[1]).norm() < Vector2f(y[2] - y[0], y[3] - y[1]).norm();
    });
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    if ((b - a).norm() < 20.0f) continue;
    const Vector2f m = 0.5f * (a + b), inward = left_of((b - a).normalized());
    const float w = std::max(5.5f, 0.75f * cfg.road_width_m), radius = std::max(6.0f, w);
    // As deep as the block allows: the circle and its sidewalk clear of every other street.
    float depth = 0.0f;
    for (float d = 12.0f; d < 60.0f; d += 1.0f) {
      const Vector2f e = m + inward * d;
      if (!inside_polygon(plan.blocks[k].polygon_m, e)) break;
      float other = kInf;
      for (std::size_t q = 0; q < plan.net.pieces.size(); ++q) {
        if (segment_distance(m, plan.net.a(q), plan.net.b(q)) < 0.5f)
          continue;  // the street it leaves
        other = std::min(
            other, segment_distance(e, plan.net.a(q), plan.net.b(q)) - 0.5f * plan.net.width[q]);
      }
      if (other < radius + 2.0f * cfg.sidewalk_width_m + 14.0f) break;
      depth = d;
    }
    depth = std::min(depth, 40.0f);
    if (depth < 14.0f) continue;
    const int start = plan.net.add_node(m), end = plan.net.add_node(m + inward * depth);
    plan.net.add_piece(start, end, w, 5000 + made);
    plan.net.circles.push_back(m + inward * depth);
    plan.net.circle_radius.push_back(radius);
    // The street it leaves is split at its mouth, so the mouth is a node of the graph.
    const std::size_t q = plan.nearest_piece(m);
    const std::array<int, 2> old = plan.net.pieces[q];
    plan.net.pieces[q] = {old[0], start};
    plan.net.add_piece(start, old[1], plan.net.width[q], plan.net.street[q]);
    ++made;
  }
}

void plan_parking(Plan& plan, int block) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  auto sides = plan.street_sides(block);
  std::sort(sides.begin(), sides.end(), [](const auto& x, const auto& y) {
    return Vector2f(x[2] - x[0], x[3] - x[1]).norm() > Vector2f(y[2] - y[0], y[3] - y[1]).norm();
  });
  for (const auto& s : sides) {
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const float len = (b - a).norm();
    const int bays = std::min(18, static_cast<int>(std::floor((len - 2.0f * s[4] - 8.0f) / 2.5f)));
    if (bays < 6) continue;
    const Vector2f u = (b - a) / len;
    for (const float depth : {16.0f, 11.0f}) {  // two rows of bays and the aisle, or one
      Rect r;
      r.u = u;
      r.v = left_of(u);
      r.length = 2.5f * static_cast<float>(bays);
      r.depth = depth;
      r.origin = a + u * (0.5f * (len - r.length)) + r.v * (0.5f * s[4] + cfg.sidewalk_width_m);
      // The lot touches its own sidewalk; the rest of it must be clear.
      Rect inner = r;
      inner.origin += r.v * 1.0f;
      inner.depth -= 1.0f;
      if (!plan.fits(inner, block, 0.3f)) continue;
      plan.lots.push_back(r);
      return;
    }
  }
}

void plan_footpaths(Plan& plan, int block) {
  const std::vector<Vector2f>& poly = plan.blocks[static_cast<std::size_t>(block)].polygon_m;
  Vector2f c = Vector2f::Zero();
  for (const Vector2f& p : poly) c += p;
  c /= static_cast<float>(poly.size());
  if (!inside_polygon(poly, c)) return;
  const auto sides = plan.street_sides(block);
  Rng rng(plan.cfg.seed, kOrganicBlock, 500000 + static_cast<std::uint64_t>(block));
  for (const auto& s : sides) {
    if (!rng.chance(0.7f)) continue;
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const Vector2f m = a + (b - a) * rng.uniform(0.3f, 0.7f);
    // From the block's centre to the sidewalk's inner edge.
    const Vector2f towards = (m - c).normalized();
    const float d = (m - c).norm() - 0.5f * s[4] - plan.cfg.sidewalk_width_m + 0.5f;
    if (d > 5.0f) plan.footpaths.emplace_back(c, c + towards * d);
  }
}

void plan_buildings(Plan& plan, int block) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  Rng rng(cfg.seed, kOrganicBuilding, static_cast<std::uint64_t>(block));
  for (const auto& s : plan.street_sides(block)) {
    const Vector2f a(s[0], s[1]), b(s[2], s[3]);
    const float len = (b - a).norm();
    const Vector2f u = (b - a) / len;
    for (float t = rng.uniform(0.0f, 3.0f); t < len - 4.0f;) {
      Plan::Building bd;
      bd.r.u = u;
      bd.r.v = left_of(u);
      bd.r.length = snap(std::min(rng.uniform(9.0f, 22.0f), std::max(8.0f, len - t + 2.0f)));
      bd.r.depth = snap(rng.uniform(8.0f, 15.0f));
      bd.r.origin =
          a + u * t + bd.r.v * (0.5f * s[4] + cfg.sidewalk_width_m + rng.uniform(1.0f, 3.0f));
      const float hu = rng.uniform();
      bd.style = rng.below(3);
      bd.roof = rng.below(3);
      if (plan.fits(bd.r, block, 0.8f)) {
        float lo = kInf, hi = -kInf;
        for (int j = 0; j <= 2; ++j) {
          for (int i = 0; i <= 2; ++i) {
            const float z = plan.terrain.height(
                Vector2f(bd.r.origin + bd.r.u * (0.5f * static_cast<float>(i) * bd.r.length) +
                         bd.r.v * (0.5f * static_cast<float>(j) * bd.r.depth)));
            lo = std::min(lo, z);
            hi = std::max(hi, z);
          }
        }
        bd.base_z = cfg.kerb_height_m + lo;
        bd.top_z = cfg.kerb_height_m + hi +
                   snap(cfg.building_min_height_m +
                        (cfg.building_max_height_m - cfg.building_min_height_m) * hu * hu);
        plan.buildings.push_back(bd);
        t += bd.r.length + rng.uniform(2.0f, 6.0f);
      } else {
        t += 3.0f;
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Ground: square tiles of ground_cell_m cut along the kerb line (road() = 0) and the sidewalks'
// inner edge (paved() = 0); each piece's material from its centroid; the road pieces on the
// terrain, the rest a kerb higher, vertical kerb faces along the cut.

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
  static constexpr std::array<std::string_view, 3> kGrass{"grass_lawn", "grass_meadow",
                                                          "grass_dry"};
  const int b = plan.block_at(c);
  const int variant = b < 0 ? 0 : plan.block_variant[static_cast<std::size_t>(b)];
  if (sidewalk) return variant == 0 ? "sidewalk_concrete" : "sidewalk_paving";
  if (b < 0) return kGrass[0];
  const SiteBlock::Kind kind = plan.blocks[static_cast<std::size_t>(b)].kind;
  if (kind == SiteBlock::Kind::kPark && plan.footpath_distance(c) < 1.0f) return "sidewalk_paving";
  if (kind == SiteBlock::Kind::kPlaza) return "sidewalk_plaza";
  if (kind == SiteBlock::Kind::kPark || plan.block_lawn[static_cast<std::size_t>(b)])
    return kGrass[static_cast<std::size_t>(variant)];
  return "sidewalk_plaza";
}

void build_ground(Builder& mb, const Plan& plan) {
  static constexpr std::array<std::string_view, 3> kRoads{"road_asphalt", "road_worn",
                                                          "road_patched"};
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
        std::string_view name = kRoads[0];
        if (std::none_of(plan.lots.begin(), plan.lots.end(),
                         [&](const Rect& r) { return r.sdf(c) < 0.0f; })) {
          Rng rng(cfg.seed, kRoadVariant,
                  1000000u + static_cast<std::uint64_t>(plan.net.street[plan.nearest_piece(c)]));
          name = kRoads[static_cast<std::size_t>(rng.chance(0.5f) ? 0 : 1 + rng.below(2))];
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

void facade(Builder& mb, const Plan::Building& b, const Vector2f& p, const Vector2f& q) {
  static constexpr std::array<std::string_view, 3> kWalls{"building_brick", "building_plaster",
                                                          "building_concrete"};
  const std::uint16_t wall = mb.material(kWalls[static_cast<std::size_t>(b.style)]);
  if (b.style != 2) {
    mb.wall(p, q, b.base_z, b.top_z, wall);
    return;
  }
  const std::uint16_t glass = mb.material("building_glass");
  for (float s = b.base_z; s < b.top_z; s += 3.0f) {
    mb.wall(p, q, s, std::min(b.top_z, s + 1.1f), wall);
    mb.wall(p, q, std::min(b.top_z, s + 1.1f), std::min(b.top_z, s + 3.0f), glass);
  }
}

void build_buildings(Builder& mb, const Plan& plan) {
  static constexpr std::array<std::string_view, 3> kRoofs{
      "building_roof_tar", "building_roof_gravel", "building_roof_tile"};
  for (const Plan::Building& b : plan.buildings) {
    const auto c = b.r.corners();
    for (std::size_t k = 0; k < 4; ++k)
      facade(mb, b, c[k], c[(k + 1) % 4]);  // counter-clockwise: outside to the right
    std::array<Vector3f, 4> top;
    for (std::size_t k = 0; k < 4; ++k) top[k] = Vector3f(c[k].x(), c[k].y(), b.top_z);
    mb.quad(top[0], top[1], top[2], top[3], mb.material(kRoofs[static_cast<std::size_t>(b.roof)]));
  }
}

// ---------------------------------------------------------------------------------------------
// Vegetation and objects

void plan_vegetation(const Plan& plan, std::vector<Tree>& trees, std::vector<Shrub>& shrubs) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  const float sw = cfg.sidewalk_width_m;
  auto near_junction = [&](const Vector2f& p, float r) {
    return std::any_of(plan.junctions.begin(), plan.junctions.end(),
                       [&](const Vector2f& j) { return (j - p).norm() < r; });
  };
  // Street trees: both sides of every piece, in its sidewalk.
  for (std::size_t k = 0; k < plan.net.pieces.size(); ++k) {
    const Vector2f a = plan.net.a(k), b = plan.net.b(k);
    const float len = (b - a).norm();
    if (len < 1.0f) continue;
    const Vector2f u = (b - a) / len;
    const float off = 0.5f * plan.net.width[k] + std::min(1.2f, 0.5f * sw);
    for (const float side : {-1.0f, 1.0f}) {
      Rng rng(cfg.seed, kOrganicTree, 2 * k + (side > 0 ? 1 : 0));
      for (float t = rng.uniform(0.3f, 1.0f) * cfg.street_tree_spacing_m; t < len;
           t += cfg.street_tree_spacing_m * rng.uniform(0.85f, 1.15f)) {
        const Vector2f p = a + u * t + left_of(u) * (side * off);
        if (rng.chance(0.15f) || p.minCoeff() < 1.5f || p.maxCoeff() > cfg.size_m - 1.5f) continue;
        if (plan.road(p) < 0.6f || plan.paved(p) > -0.3f ||
            near_junction(p, 0.5f * cfg.road_width_m + sw + 6.0f))
          continue;
        const float room = plan.building_clearance(p) - 0.3f;
        if (room < 1.5f || !std::none_of(trees.begin(), trees.end(),
                                         [&](const Tree& q) { return (q.p - p).norm() < 6.0f; }))
          continue;
        trees.push_back(make_tree(cfg, p, trees.size(), room));
      }
    }
  }
  // Lawns (parks, lawn blocks) and plazas.
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock& blk = plan.blocks[k];
    const bool plaza = blk.kind == SiteBlock::Kind::kPlaza;
    if (!plaza && blk.kind != SiteBlock::Kind::kPark && !plan.block_lawn[k]) continue;
    Box2 box;
    for (const Vector2f& p : blk.polygon_m) box.extend(p);
    const float ha = polygon_area(blk.polygon_m) / 10000.0f;
    Rng rng(cfg.seed, kOrganicTree, 1000000 + k);
    const int num_trees =
        static_cast<int>(std::round(ha * cfg.lawn_tree_density_per_ha * (plaza ? 0.5f : 1.0f)));
    for (int n = 0, tries = 0; n < num_trees && tries < 30 * num_trees; ++tries) {
      const Vector2f p(rng.uniform(box.min().x(), box.max().x()),
                       rng.uniform(box.min().y(), box.max().y()));
      Tree t = make_tree(cfg, p, 100000 + trees.size(), 3.5f);
      if (!inside_polygon(blk.polygon_m, p) || plan.paved(p) < 1.5f || plan.road(p) < 2.0f ||
          plan.footpath_distance(p) < 2.0f)
        continue;
      if (plan.building_clearance(p) < t.canopy_radius_m + 0.5f ||
          std::any_of(trees.begin(), trees.end(), [&](const Tree& q) {
            return (q.p - p).norm() < 0.8f * (t.canopy_radius_m + q.canopy_radius_m);
          })) {
        continue;
      }
      trees.push_back(t);
      ++n;
    }
    if (plaza) continue;
    const int num_shrubs = static_cast<int>(std::round(ha * cfg.shrub_density_per_ha));
    for (int n = 0, tries = 0; n < num_shrubs && tries < 30 * num_shrubs; ++tries) {
      const Vector2f p(rng.uniform(box.min().x(), box.max().x()),
                       rng.uniform(box.min().y(), box.max().y()));
      const float r = rng.uniform(0.6f, 1.3f);
      const Shrub s{p, Vector3f(r, r * rng.uniform(0.7f, 1.3f), rng.uniform(0.5f, 1.0f)),
                    rng.below(2)};
      if (!inside_polygon(blk.polygon_m, p) || plan.paved(p) < r + 0.5f ||
          plan.road(p) < r + 1.0f || plan.footpath_distance(p) < r + 1.0f)
        continue;
      if (plan.building_clearance(p) < r + 0.3f ||
          std::any_of(trees.begin(), trees.end(),
                      [&](const Tree& q) { return (q.p - p).norm() < r + 0.6f; }))
        continue;
      shrubs.push_back(s);
      ++n;
    }
  }
}

SceneObject vehicle(const SceneGeneratorConfig& cfg, std::uint64_t index, const Vector2f& p,
                    const Vector2f& dir, int& cars, int& vans, bool allow_van) {
  static constexpr std::array<std::string_view, 4> kCars{"car_red", "car_blue", "car_silver",
                                                         "car_black"};
  Rng type(cfg.seed, kVehicleType, index);
  const bool van = allow_van && type.chance(0.2f);
  SceneObject o;
  o.id = van ? "van_" + std::to_string(vans++) : "car_" + std::to_string(cars++);
  o.mesh = van ? "van_white" : std::string(kCars[static_cast<std::size_t>(type.below(4))]);
  o.position_m = p;
  o.yaw_rad = std::atan2(dir.y(), dir.x());
  return o;
}

void place_objects(const Plan& plan, const std::vector<Tree>& trees,
                   const std::vector<Shrub>& shrubs, Scene& scene) {
  const SceneGeneratorConfig& cfg = plan.cfg;
  int cars = 0, vans = 0;
  // At the right-hand road edge of the streets (not lanes), clear of junctions, wholly on the road.
  struct Slot {
    Vector2f p, dir;
  };
  std::vector<Slot> slots;
  for (std::size_t k = 0; k < plan.net.pieces.size(); ++k) {
    if (plan.net.width[k] < cfg.road_width_m - 0.01f) continue;
    const Vector2f a = plan.net.a(k), b = plan.net.b(k);
    const float len = (b - a).norm();
    const Vector2f u = (b - a) / len;
    for (const float dir : {1.0f, -1.0f}) {
      const Vector2f right = left_of(u) * -dir;
      for (float t = 3.5f; t + 3.5f <= len; t += 7.0f) {
        const Vector2f p = a + u * t + right * (0.5f * plan.net.width[k] - 1.0f - 0.25f);
        bool ok = p.minCoeff() > 4.0f && p.maxCoeff() < cfg.size_m - 4.0f;
        for (const float s : {-2.7f, 2.7f}) {
          for (const float l : {-1.0f, 1.0f}) ok = ok && plan.road(p + u * s + right * l) < -0.1f;
        }
        ok = ok &&
             std::none_of(plan.junctions.begin(), plan.junctions.end(), [&](const Vector2f& j) {
               return (j - p).norm() <
                      0.5f * plan.net.width[k] + cfg.road_width_m + cfg.sidewalk_width_m + 1.0f;
             });
        ok = ok && std::none_of(plan.lots.begin(), plan.lots.end(),
                                [&](const Rect& r) { return r.sdf(p) < 3.0f; });
        ok = ok && std::none_of(plan.net.circles.begin(), plan.net.circles.end(),
                                [&](const Vector2f& c) { return (c - p).norm() < 10.0f; });
        if (ok) slots.push_back({p, u * dir});
      }
    }
  }
  std::vector<std::size_t> order(slots.size());
  std::iota(order.begin(), order.end(), 0);
  Rng rng(cfg.seed, kVehicleSlot);
  for (std::size_t i = order.size(); i > 1; --i)
    std::swap(order[i - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(i)))]);
  std::vector<Vector2f> taken;
  for (const std::size_t i : order) {
    if (static_cast<int>(taken.size()) >= cfg.num_vehicles) break;
    if (std::any_of(taken.begin(), taken.end(),
                    [&](const Vector2f& q) { return (q - slots[i].p).norm() < 6.5f; }))
      continue;
    taken.push_back(slots[i].p);
    scene.objects.push_back(vehicle(cfg, taken.size(), slots[i].p, slots[i].dir, cars, vans, true));
  }
  // In the parking lots' bays, nose in.
  for (std::size_t k = 0; k < plan.lots.size(); ++k) {
    const Rect& r = plan.lots[k];
    Rng bay(cfg.seed, kOrganicParking, k);
    const int bays = static_cast<int>(std::lround(r.length / 2.5f));
    for (const float row : {2.5f, r.depth - 2.5f}) {
      if (row > 3.0f && r.depth < 12.0f) continue;
      for (int b = 0; b < bays; ++b) {
        if (!bay.chance(0.6f)) continue;
        const Vector2f p = r.origin + r.u * (2.5f * (static_cast<float>(b) + 0.5f)) + r.v * row;
        scene.objects.push_back(
            vehicle(cfg, 100000 + 64 * k + static_cast<std::uint64_t>(b) + (row > 3.0f ? 32u : 0u),
                    p, row > 3.0f ? r.v : Vector2f(-r.v), cars, vans, false));
      }
    }
  }
  // Containers on the open ground of built blocks, clear of everything.
  static constexpr std::array<std::string_view, 3> kContainers{"container_rust", "container_blue",
                                                               "container_green"};
  Rng crng(cfg.seed, kContainer);
  std::vector<Vector2f> placed;
  const float radius = 3.3f;
  for (int tries = 0; static_cast<int>(placed.size()) < cfg.num_containers &&
                      tries < 400 * std::max(1, cfg.num_containers);
       ++tries) {
    const Vector2f p(crng.uniform(radius, cfg.size_m - radius),
                     crng.uniform(radius, cfg.size_m - radius));
    const float yaw = crng.uniform(0.0f, kPi);
    const int paint = crng.below(3);
    const int b = plan.block_at(p);
    if (b < 0 || plan.blocks[static_cast<std::size_t>(b)].kind != SiteBlock::Kind::kBuilt) continue;
    if (plan.paved(p) < radius + 0.5f || plan.road(p) < radius + 1.0f ||
        plan.building_clearance(p) < radius + 0.5f)
      continue;
    if (std::any_of(
            trees.begin(), trees.end(),
            [&](const Tree& t) { return (t.p - p).norm() < radius + t.canopy_radius_m + 0.3f; }) ||
        std::any_of(shrubs.begin(), shrubs.end(),
                    [&](const Shrub& s) { return (s.p - p).norm() < radius + s.radii.x(); }) ||
        std::any_of(placed.begin(), placed.end(),
                    [&](const Vector2f& q) { return (q - p).norm() < 2.0f * radius + 1.0f; })) {
      continue;
    }
    placed.push_back(p);
    SceneObject o;
    o.id = "container_" + std::to_string(placed.size() - 1);
    o.mesh = std::string(kContainers[static_cast<std::size_t>(paint)]);
    o.position_m = p;
    o.yaw_rad = yaw;
    scene.objects.push_back(o);
  }
}

// The robot's graph: the pieces clipped to the site inset by half a road, its largest connected
// part.
StreetNetwork route_graph(const SceneGeneratorConfig& cfg, const Net& net) {
  const float lo = 0.5f * cfg.road_width_m, hi = cfg.size_m - lo;
  StreetNetwork out;
  out.road_width_m = cfg.road_width_m;
  std::map<int, int> index;
  std::vector<std::pair<int, int>> edges;
  std::vector<float> widths;
  auto node = [&](int original, const Vector2f& p, bool clipped) {
    if (!clipped) {
      const auto it = index.find(original);
      if (it != index.end()) return it->second;
    }
    out.nodes_m.push_back(p);
    const int id = static_cast<int>(out.nodes_m.size()) - 1;
    if (!clipped) index[original] = id;
    return id;
  };
  for (std::size_t k = 0; k < net.pieces.size(); ++k) {
    const Vector2f a = net.a(k), b = net.b(k), d = b - a;
    float t0 = 0.0f, t1 = 1.0f;  // Liang–Barsky
    bool empty = false;
    for (int axis = 0; axis < 2 && !empty; ++axis) {
      for (const auto& [edge, sign] :
           std::array<std::pair<float, float>, 2>{{{lo, 1.0f}, {hi, -1.0f}}}) {
        const float p = -sign * d[axis], q = sign * (a[axis] - edge);
        if (std::abs(p) < 1e-9f) {
          if (q < 0.0f) empty = true;
        } else {
          const float r = q / p;
          if (p < 0.0f)
            t0 = std::max(t0, r);
          else
            t1 = std::min(t1, r);
        }
      }
    }
    if (empty || t1 - t0 < 1e-6f || (t1 - t0) * d.norm() < 0.5f) continue;
    const int ia = node(net.pieces[k][0], a + d * t0, t0 > 0.0f);
    const int ib = node(net.pieces[k][1], a + d * t1, t1 < 1.0f);
    edges.emplace_back(ia, ib);
    widths.push_back(net.width[k]);
  }
  // The largest connected component.
  std::vector<int> comp(out.nodes_m.size(), -1);
  std::vector<std::vector<int>> adj(out.nodes_m.size());
  for (const auto& [a, b] : edges) {
    adj[static_cast<std::size_t>(a)].push_back(b);
    adj[static_cast<std::size_t>(b)].push_back(a);
  }
  int best = -1;
  std::size_t best_size = 0;
  for (std::size_t s = 0, c = 0; s < comp.size(); ++s) {
    if (comp[s] >= 0 || adj[s].empty()) continue;
    std::vector<int> stack{static_cast<int>(s)};
    comp[s] = static_cast<int>(c);
    std::size_t size = 0;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      ++size;
      for (const int w : adj[static_cast<std::size_t>(v)]) {
        if (comp[static_cast<std::size_t>(w)] < 0) {
          comp[static_cast<std::size_t>(w)] = static_cast<int>(c);
          stack.push_back(w);
        }
      }
    }
    if (size > best_size) {
      best_size = size;
      best = static_cast<int>(c);
    }
    ++c;
  }
  std::vector<int> remap(out.nodes_m.size(), -1);
  std::vector<Eigen::Vector2f> nodes;
  for (std::size_t v = 0; v < out.nodes_m.size(); ++v) {
    if (comp[v] == best && best >= 0) {
      remap[v] = static_cast<int>(nodes.size());
      nodes.push_back(out.nodes_m[v]);
    }
  }
  out.nodes_m = std::move(nodes);
  for (std::size_t k = 0; k < edges.size(); ++k) {
    if (remap[static_cast<std::size_t>(edges[k].first)] < 0) continue;
    out.edges.emplace_back(remap[static_cast<std::size_t>(edges[k].first)],
                           remap[static_cast<std::size_t>(edges[k].second)]);
    out.edge_width_m.push_back(widths[k]);
  }
  return out;
}

}  // namespace

GeneratedSite generate_organic(const SceneGeneratorConfig& cfg, const Terrain& terrain) {
  Plan plan{cfg, terrain, make_network(cfg), {}, {}, {}, {}, {}, {}, {}, 0, {}};
  for (std::vector<Vector2f>& face : network_faces(plan.net)) {
    std::vector<Vector2f> clipped = clip_to_square(face, cfg.size_m);
    if (clipped.size() < 3 || polygon_area(clipped) < 150.0f) continue;
    plan.blocks.push_back({std::move(clipped), SiteBlock::Kind::kBuilt});
  }
  // Block kinds, then at least one of each where there are enough blocks.
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    Rng rng(cfg.seed, kOrganicBlock, k);
    const float u = rng.uniform();
    SiteBlock::Kind& kind = plan.blocks[k].kind;
    if (u < cfg.park_fraction)
      kind = SiteBlock::Kind::kPark;
    else if (u < cfg.park_fraction + cfg.plaza_fraction)
      kind = SiteBlock::Kind::kPlaza;
    else if (u < cfg.park_fraction + cfg.plaza_fraction + cfg.parking_fraction)
      kind = SiteBlock::Kind::kParking;
    plan.block_lawn.push_back(rng.chance(cfg.lawn_fraction));
    plan.block_variant.push_back(rng.below(3));
  }
  std::vector<std::size_t> by_area(plan.blocks.size());
  std::iota(by_area.begin(), by_area.end(), 0);
  std::sort(by_area.begin(), by_area.end(), [&](std::size_t a, std::size_t b) {
    return polygon_area(plan.blocks[a].polygon_m) > polygon_area(plan.blocks[b].polygon_m);
  });
  if (plan.blocks.size() >= 6) {
    std::size_t next = 1;  // the largest stays as drawn
    for (const auto& [kind, wanted] : std::array<std::pair<SiteBlock::Kind, float>, 3>{
             {{SiteBlock::Kind::kParking, cfg.parking_fraction},
              {SiteBlock::Kind::kPark, cfg.park_fraction},
              {SiteBlock::Kind::kPlaza, cfg.plaza_fraction}}}) {
      const SiteBlock::Kind k = kind;
      if (wanted <= 0.0f || std::any_of(plan.blocks.begin(), plan.blocks.end(),
                                        [k](const SiteBlock& b) { return b.kind == k; }))
        continue;
      while (next < by_area.size() && plan.blocks[by_area[next]].kind != SiteBlock::Kind::kBuilt)
        ++next;
      if (next < by_area.size()) plan.blocks[by_area[next++]].kind = kind;
    }
  }
  add_cul_de_sacs(plan);
  plan.build_index();
  {
    std::vector<int> degree(plan.net.nodes.size(), 0);
    for (const auto& p : plan.net.pieces) {
      ++degree[static_cast<std::size_t>(p[0])];
      ++degree[static_cast<std::size_t>(p[1])];
    }
    for (std::size_t v = 0; v < degree.size(); ++v) {
      if (degree[v] >= 3) plan.junctions.push_back(plan.net.nodes[v]);
    }
  }
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock::Kind kind = plan.blocks[k].kind;
    if (kind == SiteBlock::Kind::kParking) plan_parking(plan, static_cast<int>(k));
    if (kind == SiteBlock::Kind::kPark) plan_footpaths(plan, static_cast<int>(k));
  }
  for (std::size_t k = 0; k < plan.blocks.size(); ++k) {
    const SiteBlock::Kind kind = plan.blocks[k].kind;
    if (kind == SiteBlock::Kind::kBuilt || kind == SiteBlock::Kind::kParking)
      plan_buildings(plan, static_cast<int>(k));
  }
  std::vector<Tree> trees;
  std::vector<Shrub> shrubs;
  plan_vegetation(plan, trees, shrubs);

  GeneratedSite site;
  site.streets = route_graph(cfg, plan.net);
  site.blocks = plan.blocks;
  Scene& scene = site.scene;
  scene.bounds_m = Box2(Vector2f(0.0f, 0.0f), Vector2f(cfg.size_m, cfg.size_m));
  scene.terrain = terrain;
  Builder mb(scene.static_mesh);
  build_ground(mb, plan);
  build_buildings(mb, plan);
  build_vegetation(mb, cfg, terrain, trees, shrubs);
  add_prototypes(cfg, scene);
  place_objects(plan, trees, shrubs, scene);
  return site;
}

}  // namespace sim::gen
