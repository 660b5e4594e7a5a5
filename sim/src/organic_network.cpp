// The organic layout's street network: a rotated, jittered lattice with some links removed
// (T-junctions), diagonals added (Y-junctions), curved links and several widths; its faces (the
// blocks); and the robot's route graph cut from it.

#include <algorithm>
#include <cmath>
#include <map>

#include "organic_site.hpp"

namespace sim::gen::organic {
namespace {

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

// Node (i, j) of the lattice, i and j in [-n, n], is net.nodes[id(i, j)].
struct Lattice {
  int n = 0;
  int id(int i, int j) const { return (j + n) * (2 * n + 1) + (i + n); }
};

// The lattice's (2n + 1)² nodes: rotated, shifted and jittered, `spacing` apart. Returns n.
int lattice_nodes(const SceneGeneratorConfig& cfg, float spacing, Net& net) {
  Rng rng(cfg.seed, kOrganicLattice);
  const float angle = (rng.chance(0.5f) ? 1.0f : -1.0f) * rng.uniform(0.15f, 0.6f);
  const Eigen::Rotation2Df rot(angle);
  const Vector2f centre = Vector2f::Constant(0.5f * cfg.size_m) +
                          Vector2f(rng.uniform(-0.5f, 0.5f), rng.uniform(-0.5f, 0.5f)) * spacing;
  const int n = static_cast<int>(std::ceil(0.75f * cfg.size_m / spacing)) + 1;
  for (int j = -n; j <= n; ++j) {
    for (int i = -n; i <= n; ++i) {
      const Vector2f jitter(rng.uniform(-0.2f, 0.2f), rng.uniform(-0.2f, 0.2f));
      net.add_node(
          centre +
          rot * ((Vector2f(static_cast<float>(i), static_cast<float>(j)) + jitter) * spacing));
    }
  }
  return n;
}

// Every link between lattice neighbours, with its line's width.
std::vector<Link> lattice_links(const SceneGeneratorConfig& cfg, const Lattice& lattice) {
  const float w = cfg.road_width_m;
  const int n = lattice.n;
  auto id = [&lattice](int i, int j) { return lattice.id(i, j); };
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
  return links;
}

// Removals (T-junctions and merged blocks), never leaving a node with fewer than 3 links: one
// flag per link.
std::vector<char> removals(const SceneGeneratorConfig& cfg, const std::vector<Link>& links,
                           std::size_t num_nodes) {
  std::vector<int> degree(num_nodes, 0);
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
  return removed;
}

// Diagonals across whole cells (Y-junctions, triangular blocks), appended to `kept`; their
// cells' sides stay straight: returns a flag per node.
std::vector<char> add_diagonals(const SceneGeneratorConfig& cfg, const Lattice& lattice,
                                const std::vector<Link>& links, const std::vector<char>& removed,
                                std::size_t num_nodes, std::vector<Link>& kept) {
  const float w = cfg.road_width_m;
  const int n = lattice.n;
  auto id = [&lattice](int i, int j) { return lattice.id(i, j); };
  auto has = [&](int a, int b) {
    for (std::size_t k = 0; k < links.size(); ++k) {
      if (!removed[k] &&
          ((links[k].a == a && links[k].b == b) || (links[k].a == b && links[k].b == a)))
        return true;
    }
    return false;
  };
  std::vector<char> straight(num_nodes, 0);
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
  return straight;
}

// Bends: a quadratic arc through the link's midpoint offset by the sagitta.
void add_bends(const SceneGeneratorConfig& cfg, const Net& net, const std::vector<char>& straight,
               std::vector<Link>& kept) {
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
}

// The link's centre line: its ends, and five points of its arc between them if it bends.
std::vector<Vector2f> link_shape(const Net& net, const Link& l) {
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
}

// Cut into pieces; a bend that would cross another link is straightened.
void cut_into_pieces(std::vector<Link>& kept, Net& net) {
  std::vector<std::vector<Vector2f>> shapes;
  for (const Link& l : kept) shapes.push_back(link_shape(net, l));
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
      shapes[k] = link_shape(net, kept[k]);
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
}

}  // namespace

// A rotated, jittered lattice covering the site, with links removed, diagonals and bends.
Net make_network(const SceneGeneratorConfig& cfg) {
  const float spacing = 0.5f * (cfg.block_min_m + cfg.block_max_m) + cfg.road_width_m;
  Net net;
  const Lattice lattice{lattice_nodes(cfg, spacing, net)};
  const std::vector<Link> links = lattice_links(cfg, lattice);
  const std::vector<char> removed = removals(cfg, links, net.nodes.size());
  std::vector<Link> kept;
  for (std::size_t k = 0; k < links.size(); ++k) {
    if (!removed[k]) kept.push_back(links[k]);
  }
  const std::vector<char> straight =
      add_diagonals(cfg, lattice, links, removed, net.nodes.size(), kept);
  add_bends(cfg, net, straight, kept);
  cut_into_pieces(kept, net);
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

}  // namespace sim::gen::organic
