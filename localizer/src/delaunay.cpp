// The Delaunay graph of lattice points (delaunay.hpp).
//
// Triangles are counter-clockwise vertex triples; half-edge e of triangle e / 3 runs from
// tri[e] to tri[next(e)], and twin[e] is the opposite half-edge (−1 on the hull). The hull is
// a counter-clockwise doubly linked list of vertices; hull_edge[v] is the half-edge from v to
// the next hull vertex.
//
// Why every point is outside the hull when it is added: points come in order of exact
// distance from a centre c, so the points already in lie in the closed disc around c through
// the new one, and a point on a disc's rim is no convex combination of other points of the
// disc. The exception is the points collinear with the first two that come before the first
// point off their line: they are added right after the first triangle, and each extends the
// collinear run on its own side of c's projection, outside the triangle.
#include "localizer/delaunay.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>

namespace localizer {
namespace {

using i64 = std::int64_t;
__extension__ typedef __int128 i128;  // exact in-circle products (GCC and Clang)

// > 0: a, b, c counter-clockwise; 0: collinear.
i64 orient(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c) {
  return (i64{b.x} - a.x) * (i64{c.y} - a.y) - (i64{b.y} - a.y) * (i64{c.x} - a.x);
}

// > 0: d strictly inside the circle through the counter-clockwise a, b, c; 0: on it.
int in_circle(const LatticePoint& a, const LatticePoint& b, const LatticePoint& c,
              const LatticePoint& d) {
  const i64 adx = i64{a.x} - d.x, ady = i64{a.y} - d.y, bdx = i64{b.x} - d.x, bdy = i64{b.y} - d.y;
  const i64 cdx = i64{c.x} - d.x, cdy = i64{c.y} - d.y;
  const i128 det = i128{adx * adx + ady * ady} * (bdx * cdy - cdx * bdy) +
                   i128{bdx * bdx + bdy * bdy} * (cdx * ady - adx * cdy) +
                   i128{cdx * cdx + cdy * cdy} * (adx * bdy - bdx * ady);
  return det > 0 ? 1 : (det < 0 ? -1 : 0);
}

int next_edge(int e) { return e % 3 == 2 ? e - 2 : e + 1; }
int prev_edge(int e) { return e % 3 == 0 ? e + 2 : e - 1; }

void check_range(const std::vector<LatticePoint>& points) {
  for (const LatticePoint& p : points)
    if (std::abs(p.x) > kMaxLatticeCoordinate || std::abs(p.y) > kMaxLatticeCoordinate)
      throw std::invalid_argument("delaunay_graph: coordinate beyond +-" +
                                  std::to_string(kMaxLatticeCoordinate));
}

class Triangulation {
 public:
  explicit Triangulation(const std::vector<LatticePoint>& points) : p_(points) {}

  std::vector<std::pair<int, int>> graph() {
    const int n = static_cast<int>(p_.size());
    if (n < 2) return {};
    // Order by exact squared distance from the doubled bounding-box centre.
    i64 min_x = p_[0].x, max_x = min_x, min_y = p_[0].y, max_y = min_y;
    for (const LatticePoint& q : p_) {
      min_x = std::min<i64>(min_x, q.x), max_x = std::max<i64>(max_x, q.x);
      min_y = std::min<i64>(min_y, q.y), max_y = std::max<i64>(max_y, q.y);
    }
    cx2_ = min_x + max_x, cy2_ = min_y + max_y;
    std::vector<i64> d2(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const i64 dx = 2 * i64{p_[i].x} - cx2_, dy = 2 * i64{p_[i].y} - cy2_;
      d2[i] = dx * dx + dy * dy;
    }
    // Ties by coordinates, so that a repeated point sits next to its twin.
    std::vector<int> order(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), 0);
    auto key = [&](int a) { return std::make_tuple(d2[a], p_[a].x, p_[a].y); };
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return key(a) != key(b) ? key(a) < key(b) : a < b; });
    for (std::size_t m = 1; m < order.size(); ++m)
      if (key(order[m - 1]) == key(order[m]))
        throw std::invalid_argument("delaunay_graph: a point is repeated");

    std::size_t k = 2;
    while (k < order.size() && orient(p_[order[0]], p_[order[1]], p_[order[k]]) == 0) ++k;
    if (k == order.size()) return collinear_chain(order);
    seed(order[0], order[1], order[k]);
    for (std::size_t m = 2; m < k; ++m) add(order[m]);
    for (std::size_t m = k + 1; m < order.size(); ++m) add(order[m]);
    return edges();
  }

 private:
  // All points on one line: consecutive points along it.
  std::vector<std::pair<int, int>> collinear_chain(std::vector<int> order) const {
    const LatticePoint a = p_[order[0]], b = p_[order[1]];
    const i64 ux = i64{b.x} - a.x, uy = i64{b.y} - a.y;
    auto along = [&](int i) { return (i64{p_[i].x} - a.x) * ux + (i64{p_[i].y} - a.y) * uy; };
    std::sort(order.begin(), order.end(), [&](int i, int j) { return along(i) < along(j); });
    std::vector<std::pair<int, int>> out;
    for (std::size_t m = 1; m < order.size(); ++m)
      out.emplace_back(std::min(order[m - 1], order[m]), std::max(order[m - 1], order[m]));
    return out;
  }

  void seed(int i0, int i1, int i2) {
    if (orient(p_[i0], p_[i1], p_[i2]) < 0) std::swap(i1, i2);
    const std::size_t n = p_.size();
    tri_.reserve(6 * n), twin_.reserve(6 * n);
    hull_next_.assign(n, -1), hull_prev_.assign(n, -1), hull_edge_.assign(n, -1);
    hash_size_ = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n)))));
    hash_.assign(static_cast<std::size_t>(hash_size_), -1);
    add_triangle(i0, i1, i2, -1, -1, -1);
    hull_next_[i0] = i1, hull_next_[i1] = i2, hull_next_[i2] = i0;
    hull_prev_[i1] = i0, hull_prev_[i2] = i1, hull_prev_[i0] = i2;
    hull_edge_[i0] = 0, hull_edge_[i1] = 1, hull_edge_[i2] = 2;
    for (int v : {i0, i1, i2}) hash_[hash_key(v)] = v;
  }

  // Bucket of v's direction from the centre (a monotone pseudo-angle; only a starting guess).
  std::size_t hash_key(int v) const {
    const double dx = 2.0 * p_[v].x - static_cast<double>(cx2_),
                 dy = 2.0 * p_[v].y - static_cast<double>(cy2_);
    const double s = std::abs(dx) + std::abs(dy);
    const double r = s > 0.0 ? dx / s : 0.0;
    const double angle = (dy > 0.0 ? 3.0 - r : 1.0 + r) / 4.0;  // [0, 1)
    return static_cast<std::size_t>(std::floor(angle * hash_size_)) %
           static_cast<std::size_t>(hash_size_);
  }

  bool removed(int v) const { return hull_next_[v] == v; }
  // The hull edge from e to the next hull vertex faces i (i strictly on its outer side).
  bool visible(int e, int i) const { return orient(p_[e], p_[hull_next_[e]], p_[i]) < 0; }

  void add(int i) {
    const std::size_t key = hash_key(i);
    int start = -1;
    for (int j = 0; j < hash_size_; ++j) {
      start = hash_[(key + static_cast<std::size_t>(j)) % static_cast<std::size_t>(hash_size_)];
      if (start != -1 && !removed(start)) break;
    }
    start = hull_prev_[start];
    int e = start;
    while (!visible(e, i)) {
      e = hull_next_[e];
      if (e == start)
        throw std::logic_error("delaunay_graph: a point inside the hull (an ordering bug)");
    }
    // The fan of new triangles over the visible hull edges, forward then backward from e.
    int t = add_triangle(e, i, hull_next_[e], -1, -1, hull_edge_[e]);
    hull_edge_[i] = t + 1;
    hull_edge_[e] = t;
    legalize(t + 2);
    int n = hull_next_[e];
    while (visible(n, i)) {
      const int q = hull_next_[n];
      t = add_triangle(n, i, q, hull_edge_[i], -1, hull_edge_[n]);
      hull_edge_[i] = t + 1;
      hull_next_[n] = n;  // removed
      legalize(t + 2);
      n = q;
    }
    if (e == start) {
      while (true) {
        const int q = hull_prev_[e];
        if (!visible(q, i)) break;
        t = add_triangle(q, i, e, -1, hull_edge_[e], hull_edge_[q]);
        hull_edge_[q] = t;
        hull_next_[e] = e;
        legalize(t + 2);
        e = q;
      }
    }
    hull_prev_[i] = e, hull_next_[e] = i;
    hull_prev_[n] = i, hull_next_[i] = n;
    hash_[hash_key(i)] = i;
    hash_[hash_key(e)] = e;
  }

  int add_triangle(int i0, int i1, int i2, int a, int b, int c) {
    const int t = static_cast<int>(tri_.size());
    tri_.insert(tri_.end(), {i0, i1, i2});
    twin_.insert(twin_.end(), {-1, -1, -1});
    link(t, a), link(t + 1, b), link(t + 2, c);
    return t;
  }
  void link(int a, int b) {
    twin_[a] = b;
    if (b != -1) twin_[b] = a;
  }

  // Flips half-edge a (and the edges a flip exposes) until every one is locally Delaunay.
  void legalize(int a) {
    stack_.assign(1, a);
    while (!stack_.empty()) {
      a = stack_.back();
      stack_.pop_back();
      const int b = twin_[a];
      if (b < 0) continue;
      const int al = next_edge(a), ar = prev_edge(a), bl = prev_edge(b), br = next_edge(b);
      const int p0 = tri_[ar], pr = tri_[a], pl = tri_[al], p1 = tri_[bl];
      if (in_circle(p_[p0], p_[pr], p_[pl], p_[p1]) <= 0) continue;
      tri_[a] = p1, tri_[b] = p0;
      const int hbl = twin_[bl], har = twin_[ar];
      if (hbl < 0) hull_edge_[p1] = a;  // the hull edge p1 -> pl is now a
      if (har < 0) hull_edge_[p0] = b;  // and p0 -> pr is now b
      link(a, hbl), link(b, har), link(ar, bl);
      stack_.push_back(br);
      stack_.push_back(a);
    }
  }

  // Every edge of the triangulation but the chords of cocircular polygons.
  std::vector<std::pair<int, int>> edges() const {
    std::vector<std::pair<int, int>> out;
    out.reserve(tri_.size() / 2 + 3);
    for (int e = 0; e < static_cast<int>(tri_.size()); ++e) {
      const int g = twin_[e];
      if (g >= 0 && g < e) continue;  // once per edge
      const int a = tri_[e], b = tri_[next_edge(e)];
      if (g >= 0 && in_circle(p_[tri_[prev_edge(e)]], p_[a], p_[b], p_[tri_[prev_edge(g)]]) == 0)
        continue;
      out.emplace_back(std::min(a, b), std::max(a, b));
    }
    return out;
  }

  const std::vector<LatticePoint>& p_;
  i64 cx2_ = 0, cy2_ = 0;
  std::vector<int> tri_, twin_, hull_next_, hull_prev_, hull_edge_, hash_, stack_;
  int hash_size_ = 1;
};

// a < b as fractions with positive denominators.
bool fraction_less(i64 an, i64 ad, i64 bn, i64 bd) { return i128{an} * bd < i128{bn} * ad; }

}  // namespace

std::vector<std::pair<int, int>> delaunay_graph(const std::vector<LatticePoint>& points) {
  check_range(points);
  return Triangulation(points).graph();
}

std::vector<std::pair<int, int>> delaunay_graph_reference(const std::vector<LatticePoint>& points) {
  check_range(points);
  for (std::size_t i = 0; i < points.size(); ++i)
    for (std::size_t j = i + 1; j < points.size(); ++j)
      if (points[i].x == points[j].x && points[i].y == points[j].y)
        throw std::invalid_argument("delaunay_graph: a point is repeated");
  const int n = static_cast<int>(points.size());
  std::vector<std::pair<int, int>> out;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      // Centres C(t) = (a + b) / 2 + t u, u ⟂ b − a. Point p is strictly outside the circle
      // through a and b centred at C(t) iff alpha − beta t > 0, with
      // alpha = (p − a)·(p − b) and beta = 2 u·(p − a).
      const LatticePoint a = points[i], b = points[j];
      const i64 ux = -(i64{b.y} - a.y), uy = i64{b.x} - a.x;
      bool any_low = false, any_high = false, possible = true;
      i64 low_n = 0, low_d = 1, high_n = 0, high_d = 1;  // t > low, t < high
      for (int k = 0; k < n && possible; ++k) {
        if (k == i || k == j) continue;
        const LatticePoint p = points[k];
        const i64 alpha = (i64{p.x} - a.x) * (i64{p.x} - b.x) + (i64{p.y} - a.y) * (i64{p.y} - b.y);
        const i64 beta = 2 * (ux * (i64{p.x} - a.x) + uy * (i64{p.y} - a.y));
        if (beta == 0) {
          possible = alpha > 0;  // on the line through a and b: outside iff off the segment
        } else if (beta > 0) {   // t < alpha / beta
          if (!any_high || fraction_less(alpha, beta, high_n, high_d))
            high_n = alpha, high_d = beta, any_high = true;
        } else {  // t > alpha / beta = (−alpha) / (−beta)
          if (!any_low || fraction_less(low_n, low_d, -alpha, -beta))
            low_n = -alpha, low_d = -beta, any_low = true;
        }
      }
      if (possible && (!any_low || !any_high || fraction_less(low_n, low_d, high_n, high_d)))
        out.emplace_back(i, j);
    }
  return out;
}

}  // namespace localizer
