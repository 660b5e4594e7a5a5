#pragma once
// The Delaunay graph of points on an integer lattice, for the scan obstacle rule (paper §IV-B,
// obstacles.hpp): the UGV scan's cells are compared with their Delaunay neighbours.
//
// Which graph. Points on a lattice are often cocircular (every lattice rectangle is), and then
// a Delaunay *triangulation* is not unique: which diagonal of a cocircular quadrilateral it
// holds depends on the implementation and the insertion order. The Delaunay *graph* is unique:
// a and b are neighbours iff some circle through a and b has every other point strictly
// outside it (the Voronoi cells of a and b share an edge of positive length). It is a Delaunay
// triangulation without the chords of its cocircular polygons. Decision (docs/METHOD.md, "Scan
// obstacles"): the obstacle rule uses the graph, so its verdicts depend on the points only.
//
// How. A sweep over the points in order of their exact distance from the bounding box's centre,
// each added to the hull it is outside of and its new edges flipped until locally Delaunay
// (incremental insertion with Lawson flips, as in Delaunator), with exact integer orientation
// and in-circle tests: no tolerance anywhere, no point ever skipped. O(n log n) in practice.

#include <cstdint>
#include <utility>
#include <vector>

namespace localizer {

struct LatticePoint {
  std::int32_t x = 0, y = 0;
};

// Largest |coordinate| delaunay_graph() accepts: its predicates stay exact in 128-bit integers.
inline constexpr std::int32_t kMaxLatticeCoordinate = 1 << 23;

// The Delaunay graph's edges of distinct points, each once as (i, j) with i < j, in no
// particular order. Collinear points give the
// chain of consecutive points; fewer than two points give none. Throws std::invalid_argument
// on a repeated point or a coordinate beyond kMaxLatticeCoordinate.
std::vector<std::pair<int, int>> delaunay_graph(const std::vector<LatticePoint>& points);

// The same graph by its definition, in O(n^3): for each pair, whether the centres of the
// circles through both that keep every other point strictly outside form a non-empty interval
// of the bisector. The tests' oracle.
std::vector<std::pair<int, int>> delaunay_graph_reference(const std::vector<LatticePoint>& points);

}  // namespace localizer
