// The Delaunay graph of lattice points (localizer/delaunay.hpp) against its definition.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdint>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "localizer/delaunay.hpp"

using localizer::LatticePoint;

namespace {

using Edges = std::vector<std::pair<int, int>>;

Edges graph(const std::vector<LatticePoint>& points) {
  Edges edges = localizer::delaunay_graph(points);
  std::sort(edges.begin(), edges.end());
  return edges;
}

// n distinct points drawn from a side x side lattice window (side small: many cocircular
// quadruples, collinear runs and lattice rectangles).
std::vector<LatticePoint> random_points(std::mt19937& rng, int n, int side, int offset_x = 0,
                                        int offset_y = 0) {
  std::set<std::pair<int, int>> seen;
  std::vector<LatticePoint> points;
  std::uniform_int_distribution<int> coord(0, side - 1);
  while (static_cast<int>(points.size()) < n) {
    const int x = coord(rng) + offset_x, y = coord(rng) + offset_y;
    if (seen.insert({x, y}).second) points.push_back({x, y});
  }
  return points;
}

}  // namespace

TEST_CASE("Delaunay graph: the four corners of a square are a cycle without diagonals") {
  const std::vector<LatticePoint> square{{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  const Edges expected{{0, 1}, {0, 3}, {1, 2}, {2, 3}};
  CHECK(graph(square) == expected);
  CHECK(localizer::delaunay_graph_reference(square) == expected);
}

TEST_CASE("Delaunay graph: a triangle, and a point inside it joined to every corner") {
  CHECK(graph({{0, 0}, {10, 0}, {0, 10}}) == Edges{{0, 1}, {0, 2}, {1, 2}});
  const Edges with_centre{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
  CHECK(graph({{0, 0}, {10, 0}, {0, 10}, {3, 3}}) == with_centre);
}

TEST_CASE("Delaunay graph: collinear points give the chain along their line") {
  // Out of order along the line, and the line not through the bounding box's centre only.
  const std::vector<LatticePoint> line{{4, 2}, {0, 0}, {10, 5}, {2, 1}, {-6, -3}};
  CHECK(graph(line) == Edges{{0, 2}, {0, 3}, {1, 3}, {1, 4}});
  CHECK(graph(line) == localizer::delaunay_graph_reference(line));
  CHECK(graph({{3, 3}}).empty());
  CHECK(graph({}).empty());
  CHECK(graph({{0, 0}, {5, -7}}) == Edges{{0, 1}});
}

TEST_CASE("Delaunay graph: collinear points first, then one off the line") {
  // The points nearest the centre are collinear; the first point off their line comes late.
  const std::vector<LatticePoint> points{{0, 0},  {1, 0}, {-1, 0}, {2, 0},
                                         {-2, 0}, {0, 9}, {0, -9}, {3, 0}};
  CHECK(graph(points) == localizer::delaunay_graph_reference(points));
}

TEST_CASE("Delaunay graph: equal to its definition on dense lattice samples, whatever the order") {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 60; ++trial) {
    const int side = 4 + trial % 9;
    const int n = std::min(side * side, 5 + (trial * 7) % 70);
    std::vector<LatticePoint> points = random_points(rng, n, side, trial - 30, 2 * trial - 50);
    const Edges expected = localizer::delaunay_graph_reference(points);
    INFO("trial " << trial << ", " << n << " points in a " << side << " x " << side << " window");
    REQUIRE(graph(points) == expected);
    // Another order of the same points: the same graph, renumbered.
    std::vector<int> perm(points.size());
    for (std::size_t k = 0; k < perm.size(); ++k) perm[k] = static_cast<int>(perm.size() - 1 - k);
    std::vector<LatticePoint> reversed(points.rbegin(), points.rend());
    Edges renumbered;
    for (const auto& [i, j] : graph(reversed))
      renumbered.emplace_back(std::min(perm[i], perm[j]), std::max(perm[i], perm[j]));
    std::sort(renumbered.begin(), renumbered.end());
    REQUIRE(renumbered == expected);
  }
}

TEST_CASE("Delaunay graph: equal to its definition on sparse points with large coordinates") {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<LatticePoint> points = random_points(rng, 120, 1 << 20, -(1 << 19), -(1 << 19));
    points.push_back({localizer::kMaxLatticeCoordinate, -localizer::kMaxLatticeCoordinate});
    INFO("trial " << trial);
    REQUIRE(graph(points) == localizer::delaunay_graph_reference(points));
  }
}

TEST_CASE("Delaunay graph: a full lattice block keeps exactly its 4-neighbour edges") {
  // Every unit square of a lattice is cocircular: the graph has no diagonals at all.
  std::vector<LatticePoint> block;
  for (int y = 0; y < 30; ++y)
    for (int x = 0; x < 40; ++x) block.push_back({x, y});
  const Edges edges = graph(block);
  CHECK(edges.size() == static_cast<std::size_t>(29 * 40 + 39 * 30));
  for (const auto& [i, j] : edges) {
    const int dx = std::abs(block[i].x - block[j].x), dy = std::abs(block[i].y - block[j].y);
    CHECK(dx + dy == 1);
  }
}

TEST_CASE("Delaunay graph: repeated points and coordinates out of range are refused") {
  CHECK_THROWS_AS(localizer::delaunay_graph({{1, 1}, {2, 2}, {1, 1}}), std::invalid_argument);
  CHECK_THROWS_AS(localizer::delaunay_graph({{0, 0}, {localizer::kMaxLatticeCoordinate + 1, 0}}),
                  std::invalid_argument);
}
