#pragma once
// Internal to the organic layout (docs/SCENES.md "Organic layout"): the street network and its
// faces (organic_network.cpp), the site plan every later step reads (Plan, below), the blocks'
// cul-de-sacs, parking lots, footpaths and buildings (organic_blocks.cpp), the ground
// (organic_ground.cpp), vegetation and placed objects (organic_objects.cpp), and the order in
// which they are made (generate_organic, organic_site.cpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "generator_parts.hpp"
#include "organic_geometry.hpp"

namespace sim::gen::organic {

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

// organic_network.cpp
// A rotated, jittered lattice covering the site, with links removed, diagonals and bends.
Net make_network(const SceneGeneratorConfig& cfg);
// Faces of the planar network, counter-clockwise (the unbounded face, clockwise, is dropped).
std::vector<std::vector<Vector2f>> network_faces(const Net& net);
// The robot's graph: the pieces clipped to the site inset by half a road, its largest connected
// part.
StreetNetwork route_graph(const SceneGeneratorConfig& cfg, const Net& net);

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

// organic_blocks.cpp
// Dead-end streets into large built blocks, each ending in a turning circle; the street it
// leaves is split at its mouth.
void add_cul_de_sacs(Plan& plan);
// A parking lot (one or two rows of bays and an aisle) along the block's longest street side
// that has room.
void plan_parking(Plan& plan, int block);
// Footpaths from a park's centre to its street sides.
void plan_footpaths(Plan& plan, int block);
// Buildings along the block's street sides, each on a level base at the lowest ground under it.
void plan_buildings(Plan& plan, int block);
void build_buildings(Builder& mb, const Plan& plan);

// organic_ground.cpp
void build_ground(Builder& mb, const Plan& plan);

// organic_objects.cpp
// Street trees in the sidewalks; trees and shrubs on lawns and plazas.
void plan_vegetation(const Plan& plan, std::vector<Tree>& trees, std::vector<Shrub>& shrubs);
// Vehicles at the road edges and in the parking lots, containers on built blocks' open ground.
void place_objects(const Plan& plan, const std::vector<Tree>& trees,
                   const std::vector<Shrub>& shrubs, Scene& scene);

}  // namespace sim::gen::organic
