// Ground: one rectilinear grid over the whole site whose lines include every road, sidewalk and
// arcade edge, so each cell is one surface; roads at z = 0, all else on the kerb; vertical kerb
// faces where the two meet. Closed: every xy of the site is covered exactly once.

#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

#include "grid_site.hpp"

namespace sim::gen::grid {
namespace {

std::vector<float> grid_lines(std::vector<float> cuts, float size, float max_cell) {
  cuts.push_back(0.0f);
  cuts.push_back(size);
  for (float& c : cuts) c = std::clamp(c, 0.0f, size);
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end(), [](float a, float b) { return b - a < 1e-3f; }),
             cuts.end());
  std::vector<float> lines;
  for (std::size_t k = 0; k + 1 < cuts.size(); ++k) {
    const int n =
        std::max(1, static_cast<int>(std::ceil((cuts[k + 1] - cuts[k]) / max_cell - 1e-4f)));
    for (int s = 0; s < n; ++s)
      lines.push_back(cuts[k] +
                      (cuts[k + 1] - cuts[k]) * static_cast<float>(s) / static_cast<float>(n));
  }
  lines.push_back(cuts.back());
  return lines;
}

std::vector<float> cuts_along(const Axis& axis, float sidewalk_m,
                              const std::vector<Arcade>& arcades, int dim) {
  std::vector<float> cuts;
  for (const float c : axis.centres) {
    for (const float d : {axis.half_road, axis.half_road + sidewalk_m}) {
      cuts.push_back(c - d);
      cuts.push_back(c + d);
    }
  }
  for (const Arcade& a : arcades) {
    cuts.push_back(a.area_m.min()[dim]);
    cuts.push_back(a.area_m.max()[dim]);
  }
  return cuts;
}

// The material of the ground at cell centre p; `raised` tells whether it is off the road.
std::string_view ground_material(const GroundContext& g, const Vector2f& p, bool& raised) {
  const int rx = g.ax.road_at(p.x()), ry = g.ay.road_at(p.y());
  raised = rx < 0 && ry < 0;
  if (rx >= 0 && ry >= 0) return kRoadMaterials[0];  // intersection
  if (rx >= 0 || ry >= 0) {                          // a street segment: variant per segment
    const std::uint64_t id =
        rx >= 0 ? static_cast<std::uint64_t>(rx * 1000 + g.ay.lot_at(p.y()))
                : static_cast<std::uint64_t>(500000 + ry * 1000 + g.ax.lot_at(p.x()));
    return road_material(g.cfg.seed, id);
  }
  const Block& b =
      g.blocks[static_cast<std::size_t>(g.ay.lot_at(p.y()) * g.ax.num_lots() + g.ax.lot_at(p.x()))];
  if (!b.interior.contains(p)) return b.variant == 0 ? "sidewalk_concrete" : "sidewalk_paving";
  for (const Arcade& a : g.arcades) {
    if (a.area_m.contains(p)) return "sidewalk_paving";
  }
  if (b.lawn) return kGrassMaterials[static_cast<std::size_t>(b.variant)];
  return "sidewalk_plaza";
}

}  // namespace

void build_ground(Builder& mb, const GroundContext& g) {
  const std::vector<float> xs = grid_lines(cuts_along(g.ax, g.cfg.sidewalk_width_m, g.arcades, 0),
                                           g.cfg.size_m, g.cfg.ground_cell_m);
  const std::vector<float> ys = grid_lines(cuts_along(g.ay, g.cfg.sidewalk_width_m, g.arcades, 1),
                                           g.cfg.size_m, g.cfg.ground_cell_m);
  const int nx = static_cast<int>(xs.size()) - 1, ny = static_cast<int>(ys.size()) - 1;
  std::vector<int> ids(static_cast<std::size_t>((nx + 1) * (ny + 1) * 2), -1);
  auto vid = [&](int i, int j, bool raised) {
    int& id = ids[static_cast<std::size_t>((j * (nx + 1) + i) * 2 + (raised ? 1 : 0))];
    if (id < 0) {
      const Vector2f p(xs[static_cast<std::size_t>(i)], ys[static_cast<std::size_t>(j)]);
      const float z = raised ? g.cfg.kerb_height_m : 0.0f;
      id = mb.vertex(Vector3f(p.x(), p.y(), g.terrain.flat() ? z : z + g.terrain.height(p)));
    }
    return id;
  };
  std::vector<char> level(static_cast<std::size_t>(nx * ny));
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Vector2f c(
          0.5f * (xs[static_cast<std::size_t>(i)] + xs[static_cast<std::size_t>(i + 1)]),
          0.5f * (ys[static_cast<std::size_t>(j)] + ys[static_cast<std::size_t>(j + 1)]));
      bool raised = false;
      const std::uint16_t m = mb.material(ground_material(g, c, raised));
      level[static_cast<std::size_t>(j * nx + i)] = raised;
      mb.quad(vid(i, j, raised), vid(i + 1, j, raised), vid(i + 1, j + 1, raised),
              vid(i, j + 1, raised), m);
    }
  }
  // Kerb faces, facing the road.
  const std::uint16_t kerb = mb.material("sidewalk_kerb");
  auto lv = [&](int i, int j) { return level[static_cast<std::size_t>(j * nx + i)] != 0; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      if (lv(i, j) == lv(i + 1, j)) continue;
      const int ja = lv(i, j) ? j : j + 1, jb = lv(i, j) ? j + 1 : j;  // outside to the right
      mb.quad(vid(i + 1, ja, false), vid(i + 1, jb, false), vid(i + 1, jb, true),
              vid(i + 1, ja, true), kerb);
    }
  }
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (lv(i, j) == lv(i, j + 1)) continue;
      const int ia = lv(i, j) ? i + 1 : i, ib = lv(i, j) ? i : i + 1;
      mb.quad(vid(ia, j + 1, false), vid(ib, j + 1, false), vid(ib, j + 1, true),
              vid(ia, j + 1, true), kerb);
    }
  }
}

}  // namespace sim::gen::grid
