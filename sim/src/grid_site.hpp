#pragma once
// Internal to the grid layout (docs/SCENES.md "Generator"): a jittered Manhattan grid of streets
// (grid_site.cpp), the blocks between them, their buildings with L-shapes, courtyards and
// arcades (grid_buildings.cpp), the ground tiles cut along every road and sidewalk edge
// (grid_ground.cpp), trees and shrubs (grid_vegetation.cpp), parked vehicles and containers
// (grid_objects.cpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>
#include <vector>

#include "generator_parts.hpp"

namespace sim::gen::grid {

// ---------------------------------------------------------------------------------------------
// Layout: street centre lines along both axes, the lots between them, blocks.

// One axis of the grid: street centre lines and the lots between their road edges.
struct Axis {
  std::vector<float> centres;  // m, increasing
  float half_road = 4.0f;
  float size = 200.0f;
  int num_lots() const { return static_cast<int>(centres.size()) + 1; }
  float lot_lo(int k) const {
    return k == 0 ? 0.0f : centres[static_cast<std::size_t>(k - 1)] + half_road;
  }
  float lot_hi(int k) const {
    return k == num_lots() - 1 ? size : centres[static_cast<std::size_t>(k)] - half_road;
  }
  int road_at(float v) const {  // street index whose road strip contains v, or -1
    for (std::size_t i = 0; i < centres.size(); ++i) {
      if (std::abs(v - centres[i]) < half_road) return static_cast<int>(i);
    }
    return -1;
  }
  int lot_at(float v) const {
    return static_cast<int>(std::upper_bound(centres.begin(), centres.end(), v) - centres.begin());
  }
};

struct Block {
  Box2 area;                   // between road edges (or the site's edge)
  Box2 interior;               // inside the sidewalks
  std::array<bool, 4> road{};  // road along the west, east, south, north side
  bool park = false;           // lawn with trees, no buildings
  bool lawn = false;           // open ground is grass (else paved plaza)
  int variant = 0;             // material variant of its sidewalk and grass
};

// ---------------------------------------------------------------------------------------------
// Buildings: a footprint is a small grid of cells (xs × ys) of which some are occupied; an
// occupied cell can have an open ground storey (arcade). Rectangles have 1 cell, L-shapes 3 of
// 2×2, courtyards 8 of 3×3.

struct BuildingPlan {
  std::vector<float> xs, ys;   // cell edges, world m
  std::vector<char> occupied;  // row-major, (xs.size()-1) per row
  std::vector<char> open;      // ground storey open on pillars
  float base_z = 0.0f, top_z = 0.0f;
  int block = 0;
  int style = 0;  // wall material: 0 brick, 1 plaster, 2 concrete + glass bands
  int roof = 0;
  Box2 box() const {
    return Box2(Vector2f(xs.front(), ys.front()), Vector2f(xs.back(), ys.back()));
  }
  int nx() const { return static_cast<int>(xs.size()) - 1; }
  int ny() const { return static_cast<int>(ys.size()) - 1; }
  bool occ(int i, int j) const {
    return i >= 0 && j >= 0 && i < nx() && j < ny() &&
           occupied[static_cast<std::size_t>(j * nx() + i)];
  }
  bool opn(int i, int j) const { return occ(i, j) && open[static_cast<std::size_t>(j * nx() + i)]; }
};

struct Buildings {
  float size_m = 0.0f;  // the site's
  std::vector<BuildingPlan> plans;
  std::vector<Arcade> arcades;
};

// The ground's inputs (grid_ground.cpp).
struct GroundContext {
  const SceneGeneratorConfig& cfg;
  const Axis& ax;
  const Axis& ay;
  const std::vector<Block>& blocks;
  const std::vector<Arcade>& arcades;
  const Terrain& terrain;
};

// grid_buildings.cpp
Buildings plan_buildings(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks);
// On sloped terrain a building stands on a level base at the lowest ground point under its
// footprint (the foundation shows on the downhill side), its roof raised by the footprint's
// rise; an arcade's floor and roof go with it.
void place_on_terrain(const Terrain& terrain, Buildings& bs);
void build_building(Builder& mb, const BuildingPlan& b, float clear_height_m);

// grid_ground.cpp: one rectilinear grid over the whole site whose lines include every road,
// sidewalk and arcade edge, so each cell is one surface; roads at z = 0, all else on the kerb;
// vertical kerb faces where the two meet. Closed: every xy of the site is covered exactly once.
void build_ground(Builder& mb, const GroundContext& g);

// grid_vegetation.cpp
// Room for a canopy at p: the distance to the nearest building and to the site's edge.
float clearance(const Vector2f& p, const Buildings& bs);
// Trees along both sides of every street, 1.2 m from the kerb, clear of intersections.
// `along` holds the streets' centre coordinates (x when centres_are_x), `across` the crossing
// streets.
void plan_street_trees(const SceneGeneratorConfig& cfg, const Axis& along, const Axis& across,
                       bool centres_are_x, const Buildings& bs, std::vector<Tree>& trees);
// Trees and shrubs on the lawns, clear of buildings and of each other.
void plan_lawn_vegetation(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks,
                          const Buildings& bs, std::vector<Tree>& trees,
                          std::vector<Shrub>& shrubs);

// grid_objects.cpp
// Vehicles in parking slots along the right-hand road edge of every street segment.
void place_vehicles(const SceneGeneratorConfig& cfg, const StreetNetwork& streets, Scene& scene);
// Containers on open ground inside blocks of buildings (parks as a fallback), clear of
// buildings, trees and shrubs.
void place_containers(const SceneGeneratorConfig& cfg, const std::vector<Block>& blocks,
                      const Buildings& bs, const std::vector<Tree>& trees,
                      const std::vector<Shrub>& shrubs, Scene& scene);

}  // namespace sim::gen::grid
