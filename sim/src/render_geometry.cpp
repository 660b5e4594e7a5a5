// From a FlatScene to the vertex and index buffers sim::Renderer uploads: the material of each
// triangle (roofs, walls facing the sun or away from it, ground, vegetation), its cell, shared
// vertices, and the far level of detail of vegetation crowns (vertex clustering).
#include "render_geometry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <map>
#include <set>

namespace sim::render {
namespace {

constexpr float kCellSize_m = 16.0f;

// Level of detail, camera views only (the shadow map, the ortho views and the LiDAR keep the full
// geometry): a vegetation cell whose box is farther than kLodDistance_m from the eye draws each
// crown vertex-clustered on a kLodLattice³ lattice over the crown's box (720 -> ~100 triangles
// for a generated canopy). At 35 m a lattice step of a 3 m crown is ~1.5 m (~15 px), its outline
// stays within a pixel of the full mesh's (test_renderer). Crowns of fewer than
// kLodMinTriangles are drawn as they are.
constexpr int kLodLattice = 4;
constexpr int kLodMinTriangles = 64;

bool is_vegetation(SemanticClass c) {
  return c == SemanticClass::kTreeCanopy || c == SemanticClass::kShrub;
}

// Vegetation crowns: the connected components (through shared vertices) of the vegetation
// triangles.
struct Crowns {
  std::vector<int> of_triangle;  // crown id, -1 for other classes
  std::vector<Eigen::AlignedBox3f> box;
  std::vector<int> num_triangles;
};

Crowns vegetation_crowns(const FlatScene& s) {
  std::vector<int> parent(s.vertices.size());
  for (std::size_t v = 0; v < parent.size(); ++v) parent[v] = static_cast<int>(v);
  auto root = [&parent](int v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    for (int k = 1; k < 3; ++k)
      parent[static_cast<std::size_t>(root(s.triangles[t][k]))] = root(s.triangles[t][0]);
  }
  Crowns c;
  c.of_triangle.assign(s.triangles.size(), -1);
  std::vector<int> crown_of_root(s.vertices.size(), -1);
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    int& id = crown_of_root[static_cast<std::size_t>(root(s.triangles[t][0]))];
    if (id < 0) {
      id = static_cast<int>(c.box.size());
      c.box.emplace_back();
      c.num_triangles.push_back(0);
    }
    c.of_triangle[t] = id;
    ++c.num_triangles[static_cast<std::size_t>(id)];
    for (int k = 0; k < 3; ++k)
      c.box[static_cast<std::size_t>(id)].extend(
          s.vertices[static_cast<std::size_t>(s.triangles[t][k])]);
  }
  return c;
}

int material_of(SemanticClass c, const Eigen::Vector3f& flat_normal,
                const Eigen::Vector3f& sun_dir) {
  switch (c) {
    case SemanticClass::kRoad:
      return kRoad;
    case SemanticClass::kSidewalk:
      return kSidewalk;
    case SemanticClass::kGrass:
      return kGrass;
    case SemanticClass::kBuilding:
      return std::abs(flat_normal.z()) > 0.7f  ? kRoof
             : flat_normal.dot(sun_dir) > 0.0f ? kWall
                                               : kWallAway;
    case SemanticClass::kTreeCanopy:
    case SemanticClass::kShrub:
      return kVegetation;
    default:
      return kMisc;
  }
}

// Sum of the (area-weighted) normals of the vegetation triangles at each scene vertex.
std::vector<Eigen::Vector3f> vegetation_normals(const FlatScene& s) {
  std::vector<Eigen::Vector3f> n(s.vertices.size(), Eigen::Vector3f::Zero());
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (!is_vegetation(s.triangle_class[t])) continue;
    const Eigen::Vector3f nt = triangle_normal(s, t, false);
    for (int k = 0; k < 3; ++k) n[static_cast<std::size_t>(s.triangles[t][k])] += nt;
  }
  for (Eigen::Vector3f& v : n)
    v = v.norm() > 0.0f ? Eigen::Vector3f(v.normalized()) : Eigen::Vector3f::UnitZ();
  return n;
}

// Triangle order: by material, then by the xy cell of the centroid (of the crown's box for
// vegetation, so a crown lies in one cell and has one level of detail) (counting sort), so each
// (material, cell) is an index range; cell_start has kNumMaterials·nx·ny + 1 entries.
std::vector<std::uint32_t> triangles_by_cell(const FlatScene& s, const Crowns& crowns,
                                             const Eigen::AlignedBox3f& box,
                                             const Eigen::Vector3f& sun_dir,
                                             std::vector<std::size_t>& cell_start) {
  const Eigen::Vector3f lo = box.min();
  const int nx = std::max(1, static_cast<int>(std::ceil((box.max().x() - lo.x()) / kCellSize_m)));
  const int ny = std::max(1, static_cast<int>(std::ceil((box.max().y() - lo.y()) / kCellSize_m)));
  std::vector<int> cell(s.triangles.size());
  cell_start.assign(static_cast<std::size_t>(kNumMaterials * nx * ny) + 1, 0);
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    const Eigen::Vector3i& tri = s.triangles[t];
    const int crown = crowns.of_triangle[t];
    const Eigen::Vector3f c =
        crown >= 0 ? crowns.box[static_cast<std::size_t>(crown)].center()
                   : Eigen::Vector3f(
                         (s.vertices[tri[0]] + s.vertices[tri[1]] + s.vertices[tri[2]]) / 3.0f);
    const int ix = std::clamp(static_cast<int>((c.x() - lo.x()) / kCellSize_m), 0, nx - 1);
    const int iy = std::clamp(static_cast<int>((c.y() - lo.y()) / kCellSize_m), 0, ny - 1);
    const int material = material_of(s.triangle_class[t], triangle_normal(s, t, true), sun_dir);
    cell[t] = (material * ny + iy) * nx + ix;
    ++cell_start[static_cast<std::size_t>(cell[t]) + 1];
  }
  for (std::size_t k = 1; k < cell_start.size(); ++k) cell_start[k] += cell_start[k - 1];
  std::vector<std::uint32_t> order(s.triangles.size());
  std::vector<std::size_t> next(cell_start.begin(), cell_start.end() - 1);
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    order[next[static_cast<std::size_t>(cell[t])]++] = static_cast<std::uint32_t>(t);
  return order;
}

bool same_vertex(const Vertex& a, const Vertex& b) {
  return std::memcmp(&a, &b, sizeof(Vertex)) == 0;
}
static_assert(sizeof(Vertex) == 40, "Vertex must be tightly packed for same_vertex");

// Appends vertices so that corners agreeing in position, normal, albedo and class share one; the
// variants of one key (a scene vertex, or a cluster) form a linked list.
class VertexPool {
 public:
  VertexPool(std::vector<Vertex>& vertices, std::size_t num_keys)
      : vertices_(vertices), base_(vertices.size()), first_(num_keys, kNone) {}
  std::uint32_t add(std::size_t key, const Vertex& v) {
    std::uint32_t j = first_[key];
    while (j != kNone && !same_vertex(vertices_[j], v)) j = next_[j - base_];
    if (j != kNone) return j;
    j = static_cast<std::uint32_t>(vertices_.size());
    vertices_.push_back(v);
    next_.push_back(first_[key]);
    first_[key] = j;
    return j;
  }

 private:
  static constexpr std::uint32_t kNone = 0xFFFFFFFFu;
  std::vector<Vertex>& vertices_;
  std::size_t base_;
  std::vector<std::uint32_t> first_, next_;
};

// Vertex clustering (Rossignac & Borrel 1993) of the vegetation triangles `tris` of one cell.
struct Clusters {
  std::vector<std::uint32_t> of_vertex;  // per scene vertex, kUnset where not in `tris`
  std::vector<Eigen::Vector3f> position, normal;
  static constexpr std::uint32_t kUnset = 0xFFFFFFFFu;
};

// Lattice cell of p in the crown's box, or -1 - vertex where the crown is kept as it is.
std::int64_t cluster_key(const Crowns& crowns, int crown, const Eigen::Vector3f& p,
                         std::size_t vertex) {
  if (crowns.num_triangles[static_cast<std::size_t>(crown)] < kLodMinTriangles)
    return -1 - static_cast<std::int64_t>(vertex);
  const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown)];
  std::int64_t key = crown;
  for (int i = 0; i < 3; ++i) {
    const float f = (p[i] - box.min()[i]) / std::max(box.sizes()[i], 1e-6f);
    key = key * kLodLattice + std::clamp(static_cast<int>(f * kLodLattice), 0, kLodLattice - 1);
  }
  return key;
}

// A cluster's vertex lies along its members' mean direction from the crown's centre at their mean
// distance (both in box-normalised coordinates), so the coarse crown keeps the outline of the
// full one instead of shrinking to the members' centroid; its normal is their mean smooth normal.
// Edges between cluster vertices ~θ = 2/kLodLattice rad apart on the unit sphere run on average
// θ²/12 inside it: the vertices are lifted by that, so the silhouette keeps its area.
constexpr float kChordLift = 1.0f / (1.0f - 1.0f / (3.0f * kLodLattice * kLodLattice));
Clusters cluster_crowns(const FlatScene& s, const Crowns& crowns,
                        const std::vector<Eigen::Vector3f>& smooth, const std::uint32_t* tris,
                        std::size_t n) {
  Clusters c;
  c.of_vertex.assign(s.vertices.size(), Clusters::kUnset);
  std::map<std::int64_t, std::uint32_t> of_key;
  std::vector<Eigen::Vector3f> sum_q;
  std::vector<float> sum_r;
  std::vector<int> count, crown_of;
  for (std::size_t i = 0; i < n; ++i) {
    const int crown = crowns.of_triangle[tris[i]];
    const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown)];
    const Eigen::Vector3f half = (0.5f * box.sizes()).cwiseMax(1e-6f);
    for (int k = 0; k < 3; ++k) {
      const auto vi = static_cast<std::size_t>(s.triangles[tris[i]][k]);
      if (c.of_vertex[vi] != Clusters::kUnset) continue;
      const Eigen::Vector3f& p = s.vertices[vi];
      const auto [it, added] = of_key.emplace(cluster_key(crowns, crown, p, vi),
                                              static_cast<std::uint32_t>(count.size()));
      if (added) {
        sum_q.emplace_back(Eigen::Vector3f::Zero());
        sum_r.push_back(0.0f);
        count.push_back(0);
        crown_of.push_back(crown);
        c.position.push_back(p);  // kept for a cluster of one vertex
        c.normal.emplace_back(Eigen::Vector3f::Zero());
      }
      const std::uint32_t j = c.of_vertex[vi] = it->second;
      const Eigen::Vector3f q = (p - box.center()).cwiseQuotient(half);
      sum_q[j] += q;
      sum_r[j] += q.norm();
      ++count[j];
      c.normal[j] += smooth[vi];
    }
  }
  for (std::size_t j = 0; j < count.size(); ++j) {
    c.normal[j] = c.normal[j].norm() > 0.0f ? Eigen::Vector3f(c.normal[j].normalized())
                                            : Eigen::Vector3f::UnitZ();
    if (count[j] == 1 || sum_q[j].norm() == 0.0f) continue;
    const Eigen::AlignedBox3f& box = crowns.box[static_cast<std::size_t>(crown_of[j])];
    const Eigen::Vector3f q =
        sum_q[j].normalized() * (kChordLift * sum_r[j] / static_cast<float>(count[j]));
    c.position[j] = box.center() + q.cwiseProduct(0.5f * box.sizes());
  }
  return c;
}

// Appends the far level of detail of one cell's vegetation triangles: clustered corners;
// triangles whose corners share a cluster, and repeats, vanish.
void append_far_vegetation(const FlatScene& s, const Crowns& crowns,
                           const std::vector<Eigen::Vector3f>& smooth, const std::uint32_t* tris,
                           std::size_t n, Geometry& g, Eigen::AlignedBox3f& cell_box) {
  const Clusters c = cluster_crowns(s, crowns, smooth, tris, n);
  VertexPool pool(g.vertices, c.position.size());
  std::set<std::array<std::uint32_t, 3>> emitted;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t t = tris[i];
    std::array<std::uint32_t, 3> q{};
    for (int k = 0; k < 3; ++k)
      q[static_cast<std::size_t>(k)] = c.of_vertex[static_cast<std::size_t>(s.triangles[t][k])];
    if (q[0] == q[1] || q[1] == q[2] || q[0] == q[2]) continue;
    std::rotate(q.begin(), std::min_element(q.begin(), q.end()),
                q.end());  // same winding, canonical start
    if (!emitted.insert(q).second) continue;
    for (const std::uint32_t j : q) {
      g.indices.push_back(pool.add(
          j, make_vertex(c.position[j], c.normal[j], s.triangle_albedo[t], s.triangle_class[t])));
      cell_box.extend(c.position[j]);
    }
  }
}

}  // namespace

Eigen::Vector3f triangle_normal(const FlatScene& s, std::size_t t, bool unit) {
  const Eigen::Vector3i& tri = s.triangles[t];
  const Eigen::Vector3f n =
      (s.vertices[tri[1]] - s.vertices[tri[0]]).cross(s.vertices[tri[2]] - s.vertices[tri[0]]);
  if (!unit) return n;
  const float len = n.norm();
  return len > 0.0f ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitZ();
}

Vertex make_vertex(const Eigen::Vector3f& p, const Eigen::Vector3f& n, const Eigen::Vector3f& a,
                   SemanticClass c) {
  return {{p.x(), p.y(), p.z()},
          {n.x(), n.y(), n.z()},
          {a.x(), a.y(), a.z()},
          static_cast<std::uint32_t>(c)};
}

Geometry build_geometry(const FlatScene& scene, const Eigen::Vector3f& sun_dir) {
  Geometry g;
  for (const Eigen::Vector3f& v : scene.vertices) g.box.extend(v);
  if (scene.triangles.empty()) return g;
  const std::vector<Eigen::Vector3f> smooth = vegetation_normals(scene);
  const Crowns crowns = vegetation_crowns(scene);
  std::vector<std::size_t> cell_start;
  const std::vector<std::uint32_t> order =
      triangles_by_cell(scene, crowns, g.box, sun_dir, cell_start);
  VertexPool pool(g.vertices, scene.vertices.size());
  g.indices.reserve(3 * order.size());
  std::vector<std::size_t> order_first;  // per cell, into `order`
  const std::size_t cells_per_material = (cell_start.size() - 1) / kNumMaterials;
  for (std::size_t k = 0; k + 1 < cell_start.size(); ++k) {
    Cell cell;
    cell.first = g.indices.size();
    cell.material = static_cast<int>(k / cells_per_material);
    for (std::size_t i = cell_start[k]; i < cell_start[k + 1]; ++i) {
      const std::size_t t = order[i];
      const Eigen::Vector3f flat = triangle_normal(scene, t, true);
      for (int c = 0; c < 3; ++c) {
        const auto vi = static_cast<std::size_t>(scene.triangles[t][c]);
        const Eigen::Vector3f& n = is_vegetation(scene.triangle_class[t]) ? smooth[vi] : flat;
        g.indices.push_back(pool.add(
            vi,
            make_vertex(scene.vertices[vi], n, scene.triangle_albedo[t], scene.triangle_class[t])));
        cell.box.extend(scene.vertices[vi]);
      }
    }
    cell.count = static_cast<int>(g.indices.size() - cell.first);
    cell.far_first = cell.first;
    cell.far_count = cell.count;
    if (cell.count == 0) continue;
    g.cells.push_back(cell);
    order_first.push_back(cell_start[k]);
  }
  for (std::size_t k = 0; k < g.cells.size();
       ++k) {  // far ranges after all full ones, so those stay contiguous
    Cell& cell = g.cells[k];
    if (cell.material != kVegetation) continue;
    cell.far_first = g.indices.size();
    append_far_vegetation(scene, crowns, smooth, &order[order_first[k]],
                          static_cast<std::size_t>(cell.count / 3), g, cell.box);
    cell.far_count = static_cast<int>(g.indices.size() - cell.far_first);
  }
  return g;
}

}  // namespace sim::render
