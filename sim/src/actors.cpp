#include "sim/actors.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sim/rng.hpp"

namespace sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3f;

// Appends an axis-aligned box [lo, hi] (12 triangles, counter-clockwise seen from outside).
void add_box(Mesh& mesh, const Vector3f& lo, const Vector3f& hi, std::uint16_t material) {
  const int base = static_cast<int>(mesh.vertices.size());
  for (int k = 0; k < 8; ++k) {
    mesh.vertices.emplace_back((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(),
                               (k & 4) ? hi.z() : lo.z());
  }
  static constexpr int kQuads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                       {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : kQuads) {
    mesh.triangles.emplace_back(base + q[0], base + q[1], base + q[2]);
    mesh.triangles.emplace_back(base + q[0], base + q[2], base + q[3]);
    mesh.triangle_material.push_back(material);
    mesh.triangle_material.push_back(material);
  }
}

std::uint16_t material(Mesh& mesh, const char* name, SemanticClass c, float r, float g, float b) {
  return mesh.material_index(Material{name, c, Eigen::Vector3f(r, g, b)});
}

// A car of 4.4 x 1.8 x 1.5 m: body, cabin, wheels as boxes.
Mesh car_mesh(float r, float g, float b) {
  Mesh m;
  const std::uint16_t paint = material(m, "vehicle_paint_moving", SemanticClass::kVehicle, r, g, b);
  const std::uint16_t glass =
      material(m, "vehicle_glass", SemanticClass::kVehicle, 0.08f, 0.10f, 0.12f);
  const std::uint16_t tyre =
      material(m, "vehicle_tyre", SemanticClass::kVehicle, 0.03f, 0.03f, 0.03f);
  add_box(m, {-2.2f, -0.9f, 0.3f}, {2.2f, 0.9f, 0.95f}, paint);
  add_box(m, {-1.2f, -0.82f, 0.95f}, {0.9f, 0.82f, 1.42f}, glass);
  add_box(m, {-1.15f, -0.8f, 1.42f}, {0.8f, 0.8f, 1.48f}, paint);
  for (const float x : {-1.35f, 1.35f}) {
    for (const float y : {-0.78f, 0.56f})
      add_box(m, {x - 0.32f, y, 0.0f}, {x + 0.32f, y + 0.22f, 0.64f}, tyre);
  }
  return m;
}

// A rider on a bicycle: wheels and frame 1.75 m long, a rider up to 1.75 m.
Mesh cyclist_mesh(float r, float g, float b) {
  Mesh m;
  const std::uint16_t frame =
      material(m, "obstacle_bicycle", SemanticClass::kObstacle, 0.15f, 0.15f, 0.18f);
  const std::uint16_t clothes = material(m, "obstacle_rider", SemanticClass::kObstacle, r, g, b);
  const std::uint16_t skin =
      material(m, "obstacle_skin", SemanticClass::kObstacle, 0.62f, 0.46f, 0.36f);
  for (const float x : {-0.55f, 0.55f})
    add_box(m, {x - 0.34f, -0.03f, 0.0f}, {x + 0.34f, 0.03f, 0.68f}, frame);
  add_box(m, {-0.55f, -0.04f, 0.5f}, {0.55f, 0.04f, 0.75f}, frame);
  add_box(m, {-0.25f, -0.18f, 0.45f}, {0.05f, 0.18f, 0.95f}, clothes);  // legs
  add_box(m, {-0.2f, -0.2f, 0.95f}, {0.2f, 0.2f, 1.5f}, clothes);       // torso
  add_box(m, {-0.1f, -0.1f, 1.5f}, {0.12f, 0.1f, 1.75f}, skin);         // head
  return m;
}

// A pedestrian 1.75 m tall: legs, torso, head.
Mesh pedestrian_mesh(float r, float g, float b) {
  Mesh m;
  const std::uint16_t clothes = material(m, "obstacle_clothes", SemanticClass::kObstacle, r, g, b);
  const std::uint16_t skin =
      material(m, "obstacle_skin", SemanticClass::kObstacle, 0.62f, 0.46f, 0.36f);
  add_box(m, {-0.12f, -0.2f, 0.0f}, {0.12f, -0.02f, 0.85f}, clothes);
  add_box(m, {-0.12f, 0.02f, 0.0f}, {0.12f, 0.2f, 0.85f}, clothes);
  add_box(m, {-0.14f, -0.24f, 0.85f}, {0.14f, 0.24f, 1.5f}, clothes);
  add_box(m, {-0.1f, -0.1f, 1.5f}, {0.12f, 0.1f, 1.75f}, skin);
  return m;
}

// The street walk `nodes` offset by `offset_m` to the right of the direction of travel: mitred at
// corners, and at a dead end (a U-turn) across the street to the other side.
std::vector<Vector2d> offset_path(const std::vector<Vector2d>& nodes, double offset_m) {
  std::vector<Vector2d> out;
  auto right = [](const Vector2d& u) { return Vector2d(u.y(), -u.x()); };
  for (std::size_t i = 0; i + 1 < nodes.size(); ++i) {
    const Vector2d u = (nodes[i + 1] - nodes[i]).normalized();
    if (i == 0) out.push_back(nodes[0] + offset_m * right(u));
    if (i + 2 == nodes.size()) {
      out.push_back(nodes[i + 1] + offset_m * right(u));
      break;
    }
    const Vector2d v = (nodes[i + 2] - nodes[i + 1]).normalized();
    const double c = u.dot(v);
    if (c < -0.95) {  // a dead end: turn across
      out.push_back(nodes[i + 1] + offset_m * right(u));
      out.push_back(nodes[i + 1] + offset_m * right(v));
    } else {
      out.push_back(nodes[i + 1] +
                    offset_m * (right(u) + right(v)) / (1.0 + right(u).dot(right(v))));
    }
  }
  return out;
}

}  // namespace

bool ActorConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  const std::string range = "must be in [0, " + std::to_string(kMaxActorsPerKind) + "]";
  if (vehicles < 0 || vehicles > kMaxActorsPerKind) return fail("vehicles " + range);
  if (cyclists < 0 || cyclists > kMaxActorsPerKind) return fail("cyclists " + range);
  if (pedestrians < 0 || pedestrians > kMaxActorsPerKind) return fail("pedestrians " + range);
  for (const auto& [name, v] : {std::pair{"vehicle_speed_mps", vehicle_speed_mps},
                                {"cyclist_speed_mps", cyclist_speed_mps},
                                {"pedestrian_speed_mps", pedestrian_speed_mps}}) {
    if (!(v > 0.0 && v <= 30.0)) return fail(std::string(name) + " must be in (0, 30]");
  }
  return true;
}

const char* actor_kind_name(ActorKind kind) {
  return kind == ActorKind::kVehicle   ? "vehicle"
         : kind == ActorKind::kCyclist ? "cyclist"
                                       : "pedestrian";
}

SemanticClass actor_class(ActorKind kind) {
  return kind == ActorKind::kVehicle ? SemanticClass::kVehicle : SemanticClass::kObstacle;
}

std::uint16_t actor_kitti_id(ActorKind kind) {
  return kind == ActorKind::kVehicle   ? kKittiMovingCar
         : kind == ActorKind::kCyclist ? kKittiMovingBicyclist
                                       : kKittiMovingPerson;
}

Actors::Actors(const ActorConfig& config, const StreetNetwork& streets, float sidewalk_width_m,
               double duration_s, std::uint64_t seed, std::uint16_t first_instance,
               std::function<double(const Eigen::Vector2d&)> ground_z)
    : first_instance_(first_instance), ground_z_(std::move(ground_z)) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("actors: " + why);
  if (!config.any()) return;
  if (streets.edges.empty())
    throw std::invalid_argument("actors: the scene has no streets to move on");
  const int total = config.vehicles + config.cyclists + config.pedestrians;
  if (static_cast<int>(first_instance) + total > 65535)
    throw std::invalid_argument("actors: instance ids past 65535 (too many objects and actors)");
  // A few colours per kind; each actor gets its own mesh (they are small).
  static constexpr float kPaint[5][3] = {{0.60f, 0.06f, 0.05f},
                                         {0.08f, 0.16f, 0.50f},
                                         {0.70f, 0.70f, 0.72f},
                                         {0.04f, 0.04f, 0.05f},
                                         {0.85f, 0.85f, 0.85f}};
  static constexpr float kClothes[5][3] = {{0.10f, 0.12f, 0.30f},
                                           {0.55f, 0.10f, 0.10f},
                                           {0.20f, 0.35f, 0.15f},
                                           {0.80f, 0.70f, 0.20f},
                                           {0.15f, 0.15f, 0.15f}};
  const double road = streets.road_width_m;
  int k = 0;
  auto add = [&](ActorKind kind, int count, double speed) {
    for (int i = 0; i < count; ++i, ++k) {
      Rng rng(hash_combine(seed, static_cast<std::uint64_t>(k)));
      Actor a{kind,
              static_cast<std::uint16_t>(first_instance + k),
              speed * rng.uniform(0.8, 1.2),
              rng.uniform(0.0, 100.0),
              static_cast<int>(meshes_.size()),
              Route({Vector2d(0, 0), Vector2d(1, 0)}, 1.0)};
      const float* c = (kind == ActorKind::kVehicle ? kPaint : kClothes)[rng.below(5)];
      meshes_.push_back(kind == ActorKind::kVehicle   ? car_mesh(c[0], c[1], c[2])
                        : kind == ActorKind::kCyclist ? cyclist_mesh(c[0], c[1], c[2])
                                                      : pedestrian_mesh(c[0], c[1], c[2]));
      // Lane centre for vehicles (clear of the cars parked at the kerb), nearer the kerb for
      // cyclists, somewhere across the sidewalk for pedestrians.
      const double offset = kind == ActorKind::kVehicle ? 0.25 * road - 0.8
                            : kind == ActorKind::kCyclist
                                ? 0.25 * road - 0.5
                                : 0.5 * road + sidewalk_width_m * rng.uniform(0.3, 0.7);
      // Corners cut the walk's length a little; the margin keeps the route ahead of the actor.
      const double length =
          std::min(1.2 * (a.phase_m + a.speed_mps * duration_s) + 50.0, 0.9 * kMaxRouteLength_m);
      const std::vector<Vector2d> walk =
          random_street_route(streets.nodes_m, streets.edges, length, rng.next());
      a.route =
          Route(offset_path(walk, offset), a.speed_mps, kind == ActorKind::kVehicle ? 5.0 : 3.0);
      actors_.push_back(std::move(a));
    }
  };
  add(ActorKind::kVehicle, config.vehicles, config.vehicle_speed_mps);
  add(ActorKind::kCyclist, config.cyclists, config.cyclist_speed_mps);
  add(ActorKind::kPedestrian, config.pedestrians, config.pedestrian_speed_mps);
}

int Actors::actor_of_instance(std::uint32_t instance) const {
  if (instance < first_instance_ || instance >= first_instance_ + actors_.size()) return -1;
  return static_cast<int>(instance - first_instance_);
}

Pose2 Actors::pose(std::size_t a, double t_s) const {
  const Actor& actor = actors_[a];
  // Past the end of its route (a mission longer than the planned one) an actor starts over.
  const double s =
      std::fmod(actor.phase_m + actor.speed_mps * std::max(0.0, t_s), actor.route.length_m());
  return actor.route.at_distance(s);
}

Eigen::Isometry3f Actors::T_world_actor(std::size_t a, double t_s) const {
  const Pose2 p = pose(a, t_s);
  const double z = ground_z_ ? ground_z_(p.position_m) : 0.0;
  return to_isometry3(p, z).cast<float>();
}

const Mesh& Actors::mesh(std::size_t a) const {
  return meshes_[static_cast<std::size_t>(actors_[a].mesh)];
}

MovingTriangles Actors::moving_triangles(double t0_s, double t1_s, int time_steps,
                                         const Eigen::Vector2d& centre_m, double radius_m) const {
  MovingTriangles out;
  out.time_steps = time_steps;
  std::vector<std::size_t> near;
  for (std::size_t a = 0; a < actors_.size(); ++a) {
    const double reach = radius_m + actors_[a].speed_mps * (t1_s - t0_s) + 5.0;
    if ((pose(a, t0_s).position_m - centre_m).norm() <= reach) near.push_back(a);
  }
  for (const std::size_t a : near) out.num_vertices += mesh(a).vertices.size();
  out.vertices.resize(out.num_vertices * static_cast<std::size_t>(time_steps));
  std::size_t base = 0;
  for (const std::size_t a : near) {
    const Mesh& m = mesh(a);
    for (int k = 0; k < time_steps; ++k) {
      const double t = t0_s + (t1_s - t0_s) * k / (time_steps - 1);
      const Eigen::Isometry3f T = T_world_actor(a, t);
      Eigen::Vector3f* snapshot =
          out.vertices.data() + static_cast<std::size_t>(k) * out.num_vertices + base;
      for (std::size_t v = 0; v < m.vertices.size(); ++v) snapshot[v] = T * m.vertices[v];
    }
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      out.triangles.push_back(m.triangles[t] + Eigen::Vector3i::Constant(static_cast<int>(base)));
      out.semantic_class.push_back(
          static_cast<std::uint16_t>(m.materials[m.triangle_material[t]].semantic_class));
      out.instance.push_back(actors_[a].instance);
    }
    base += m.vertices.size();
  }
  return out;
}

FlatScene Actors::flat_at(double t_s) const {
  FlatScene flat;
  for (std::size_t a = 0; a < actors_.size(); ++a) {
    const Mesh& m = mesh(a);
    const Eigen::Isometry3f T = T_world_actor(a, t_s);
    const int base = static_cast<int>(flat.vertices.size());
    for (const Eigen::Vector3f& v : m.vertices) flat.vertices.push_back(T * v);
    for (std::size_t t = 0; t < m.triangles.size(); ++t) {
      const Material& mat = m.materials[m.triangle_material[t]];
      flat.triangles.push_back(m.triangles[t] + Eigen::Vector3i::Constant(base));
      flat.triangle_class.push_back(mat.semantic_class);
      flat.triangle_albedo.push_back(mat.albedo);
      flat.triangle_instance.push_back(actors_[a].instance);
    }
  }
  return flat;
}

}  // namespace sim
