// Tests of sim::Raycaster (the Embree wrapper) on tiny analytic scenes built in code.
#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>

#include "sim/raycaster.hpp"

namespace {

using Eigen::Vector3f;
using sim::FlatScene;
using sim::SemanticClass;

void add_triangle(FlatScene& s, const Vector3f& a, const Vector3f& b, const Vector3f& c,
                  SemanticClass cls = SemanticClass::kBuilding, std::uint16_t instance = 0,
                  const Vector3f& albedo = Vector3f(0.5f, 0.5f, 0.5f)) {
  const int base = static_cast<int>(s.vertices.size());
  s.vertices.insert(s.vertices.end(), {a, b, c});
  s.triangles.emplace_back(base, base + 1, base + 2);
  s.triangle_class.push_back(cls);
  s.triangle_instance.push_back(instance);
  s.triangle_albedo.push_back(albedo);
}

// Two triangles sharing the diagonal a-c.
void add_quad(FlatScene& s, const Vector3f& a, const Vector3f& b, const Vector3f& c,
              const Vector3f& d, SemanticClass cls = SemanticClass::kBuilding,
              std::uint16_t instance = 0) {
  add_triangle(s, a, b, c, cls, instance);
  add_triangle(s, a, c, d, cls, instance);
}

// An axis-aligned box [lo, hi] of 12 triangles.
FlatScene box_scene(const Vector3f& lo, const Vector3f& hi) {
  FlatScene s;
  auto corner = [&](int i) {
    return Vector3f(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  };
  add_quad(s, corner(0), corner(1), corner(3), corner(2));  // z = lo
  add_quad(s, corner(4), corner(5), corner(7), corner(6));  // z = hi
  add_quad(s, corner(0), corner(1), corner(5), corner(4));  // y = lo
  add_quad(s, corner(2), corner(3), corner(7), corner(6));  // y = hi
  add_quad(s, corner(0), corner(2), corner(6), corner(4));  // x = lo
  add_quad(s, corner(1), corner(3), corner(7), corner(5));  // x = hi
  return s;
}

// Deterministic pseudo-random unit vectors (splitmix64 counter).
Vector3f unit_vector(std::uint64_t i) {
  auto next = [&i]() {
    std::uint64_t x = (i += 0x9E3779B97F4A7C15ull);
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return static_cast<float>(static_cast<double>((x ^ (x >> 31)) >> 11) * 0x1.0p-53) * 2.0f - 1.0f;
  };
  Vector3f v;
  do v = Vector3f(next(), next(), next());
  while (v.squaredNorm() < 0.01f || v.squaredNorm() > 1.0f);
  return v.normalized();
}

}  // namespace

TEST_CASE("a ray hits a triangle at the analytic range with an oriented unit normal") {
  FlatScene s;
  add_triangle(s, {5, -1, -1}, {5, 1, -1}, {5, 0, 2}, SemanticClass::kVehicle, 7,
               {0.1f, 0.2f, 0.3f});
  const sim::Raycaster rc(s);
  REQUIRE(rc.num_triangles() == 1);

  const auto front = rc.intersect({0, 0, 0}, {1, 0, 0}, 100.0f);
  REQUIRE(front);
  CHECK(front->range_m == Approx(5.0f).margin(1e-6));
  CHECK(front->triangle == 0u);
  CHECK(front->normal_world.isApprox(Vector3f(-1, 0, 0), 1e-6f));

  const auto back = rc.intersect({9, 0, 0}, {-1, 0, 0}, 100.0f);  // from the other side
  REQUIRE(back);
  CHECK(back->range_m == Approx(4.0f).margin(1e-6));
  CHECK(back->normal_world.isApprox(Vector3f(1, 0, 0), 1e-6f));

  const Vector3f oblique = Vector3f(1, 0, 0.1f).normalized();
  const auto o = rc.intersect({0, 0, 0}, oblique, 100.0f);
  REQUIRE(o);
  CHECK(o->range_m == Approx(5.0f / oblique.x()).epsilon(1e-6));

  CHECK(rc.triangle_class(0) == SemanticClass::kVehicle);
  CHECK(rc.triangle_instance(0) == 7);
  CHECK(rc.triangle_albedo(0).isApprox(Vector3f(0.1f, 0.2f, 0.3f)));
  CHECK(std::abs(rc.triangle_normal(0).x()) == Approx(1.0f));
  CHECK(rc.triangle_normal(0).norm() == Approx(1.0f));
}

TEST_CASE("misses: wrong direction, short tmax, tmin beyond the hit, invalid rays") {
  FlatScene s;
  add_triangle(s, {5, -1, -1}, {5, 1, -1}, {5, 0, 2});
  const sim::Raycaster rc(s);
  CHECK_FALSE(rc.intersect({0, 0, 0}, {-1, 0, 0}, 100.0f));
  CHECK_FALSE(rc.intersect({0, 0, 0}, {0, 1, 0}, 100.0f));
  CHECK_FALSE(rc.intersect({0, 0, 0}, {1, 0, 0}, 4.99f));
  CHECK(rc.intersect({0, 0, 0}, {1, 0, 0}, 5.01f));
  CHECK_FALSE(rc.intersect({0, 0, 0}, {1, 0, 0}, 100.0f, 5.01f));
  CHECK(rc.intersect({0, 0, 0}, {1, 0, 0}, 100.0f, 4.99f));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  CHECK_FALSE(rc.intersect({nan, 0, 0}, {1, 0, 0}, 100.0f));
  CHECK_FALSE(rc.intersect({0, 0, 0}, {1, 0, 0}, nan));
}

TEST_CASE("the nearest of several surfaces is returned") {
  FlatScene s;
  for (int k = 3; k >= 1; --k) {
    const float x = 2.0f * static_cast<float>(k);
    add_quad(s, {x, -5, -5}, {x, 5, -5}, {x, 5, 5}, {x, -5, 5}, SemanticClass::kBuilding,
             static_cast<std::uint16_t>(k));
  }
  const sim::Raycaster rc(s);
  const auto hit = rc.intersect({0, 0.3f, 0.2f}, {1, 0, 0}, 100.0f);
  REQUIRE(hit);
  CHECK(hit->range_m == Approx(2.0f));
  CHECK(rc.triangle_instance(hit->triangle) == 1);
  const auto from_middle = rc.intersect({3, 0.3f, 0.2f}, {1, 0, 0}, 100.0f);
  REQUIRE(from_middle);
  CHECK(from_middle->range_m == Approx(1.0f));
  CHECK(rc.triangle_instance(from_middle->triangle) == 2);
}

TEST_CASE("rays through the shared diagonal of a quad all hit, watertight (ROBUST) or not") {
  FlatScene s;
  add_quad(s, {-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0});
  sim::RaycasterOptions options;
  options.watertight = GENERATE(false, true);
  const sim::Raycaster rc(s, options);
  int hits = 0;
  for (int i = 0; i <= 100; ++i) {
    const float u = -0.99f + 1.98f * static_cast<float>(i) / 100.0f;  // along the diagonal y = x
    hits += rc.intersect({u, u, 3.0f}, {0, 0, -1}, 10.0f).has_value();
    const Vector3f target(u, u, 0.0f);
    const Vector3f origin(0.3f, -0.2f, 2.0f);
    hits += rc.intersect(origin, (target - origin).normalized(), 10.0f).has_value();
  }
  CHECK(hits == 202);
}

TEST_CASE("every ray from inside a closed box hits it at the analytic range") {
  const Vector3f lo(-3, -2, -1), hi(4, 5, 2.5f);
  sim::RaycasterOptions options;
  options.watertight = GENERATE(false, true);
  const sim::Raycaster rc(box_scene(lo, hi), options);
  const Vector3f origin(0.25f, 0.5f, 0.125f);
  for (std::uint64_t i = 0; i < 2000; ++i) {
    const Vector3f d = unit_vector(i);
    float expected = std::numeric_limits<float>::infinity();
    for (int k = 0; k < 3; ++k) {
      const float wall = d[k] > 0 ? hi[k] : lo[k];
      if (d[k] != 0.0f) expected = std::min(expected, (wall - origin[k]) / d[k]);
    }
    const auto hit = rc.intersect(origin, d, 100.0f);
    REQUIRE(hit);
    CHECK(hit->range_m == Approx(expected).epsilon(1e-5));
    CHECK(hit->normal_world.dot(d) < 0.0f);
    CHECK(hit->normal_world.norm() == Approx(1.0f));
  }
}

TEST_CASE(
    "packet tracing equals single-ray tracing bit for bit, and inactive lanes report no hit") {
  FlatScene s = box_scene({-20, -20, -3}, {20, 20, 10});
  for (int k = 0; k < 40; ++k) {  // clutter: small slanted triangles
    const Vector3f c = 8.0f * unit_vector(1000u + static_cast<std::uint64_t>(k));
    add_triangle(s, c, c + unit_vector(2000u + static_cast<std::uint64_t>(k)),
                 c + unit_vector(3000u + static_cast<std::uint64_t>(k)), SemanticClass::kObstacle,
                 static_cast<std::uint16_t>(k + 1));
  }
  const sim::Raycaster rc(s);
  const sim::ScopedFlushDenormals ftz;
  int compared = 0, clutter_hits = 0, short_misses = 0, inactive = 0;
  // Packets 0..63 mix active and inactive lanes; 64 and 65 have a whole half (8 lanes, one
  // Embree ray packet) inactive, 66 every lane. Results are pre-set to a fake hit, so a lane the
  // tracer leaves unwritten shows.
  for (std::uint64_t p = 0; p < 67; ++p) {
    sim::RayPacket16 packet;
    const Vector3f origin = 0.5f * unit_vector(50000u + p);
    for (int i = 0; i < sim::RayPacket16::kSize; ++i) {
      const Vector3f d = unit_vector(p * 16u + static_cast<std::uint64_t>(i));
      packet.origin_x[i] = origin.x();
      packet.origin_y[i] = origin.y();
      packet.origin_z[i] = origin.z();
      packet.dir_x[i] = d.x();
      packet.dir_y[i] = d.y();
      packet.dir_z[i] = d.z();
      packet.tmax_m[i] = i % 5 == 4 ? 2.0f : 100.0f;  // some lanes too short to reach anything far
      const bool off = p < 64 ? i % 7 == 3 : p == 64 ? i >= 8 : p == 65 ? i < 8 : true;
      packet.active[i] = off ? 0 : -1;
      packet.range_m[i] = 1.0f;
      packet.triangle[i] = 5u;
    }
    rc.intersect(packet);
    for (int i = 0; i < sim::RayPacket16::kSize; ++i) {
      CAPTURE(p, i);
      if (packet.active[i] == 0) {
        CHECK(packet.range_m[i] < 0.0f);
        CHECK(packet.triangle[i] == 0u);  // documented: 0 where nothing was hit
        ++inactive;
        continue;
      }
      const Vector3f d(packet.dir_x[i], packet.dir_y[i], packet.dir_z[i]);
      const auto single = rc.intersect(origin, d, packet.tmax_m[i]);
      REQUIRE(single.has_value() == (packet.range_m[i] >= 0.0f));
      if (single) {
        CHECK(single->range_m == packet.range_m[i]);
        CHECK(single->triangle == packet.triangle[i]);
        ++compared;
        clutter_hits += single->triangle >= 12u ? 1 : 0;  // not the box's 12 triangles
      } else {
        CHECK(packet.triangle[i] == 0u);
        short_misses += packet.tmax_m[i] == 2.0f ? 1 : 0;
      }
    }
  }
  CHECK(compared > 700);
  CHECK(clutter_hits >= 3);   // the nearest of several surfaces, not only the box
  CHECK(short_misses > 100);  // tmax_m is honoured
  CHECK(inactive == 64 * 2 + 8 + 8 + 16);
}

TEST_CASE("an empty scene is valid and hits nothing") {
  const sim::Raycaster rc(FlatScene{});
  CHECK(rc.num_triangles() == 0);
  CHECK_FALSE(rc.intersect({0, 0, 0}, {1, 0, 0}, 100.0f));
  CHECK((std::string(rc.isa()) == "avx2" || std::string(rc.isa()) == "sse4.2"));
}

TEST_CASE("malformed scenes are rejected with a message") {
  FlatScene good;
  add_triangle(good, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});

  FlatScene bad_index = good;
  bad_index.triangles[0] = Eigen::Vector3i(0, 1, 3);
  CHECK_THROWS_WITH(sim::Raycaster(bad_index), Catch::Contains("out of range"));

  FlatScene negative_index = good;
  negative_index.triangles[0] = Eigen::Vector3i(-1, 1, 2);
  CHECK_THROWS_AS(sim::Raycaster(negative_index), std::runtime_error);

  FlatScene nan_vertex = good;
  nan_vertex.vertices[1].x() = std::numeric_limits<float>::quiet_NaN();
  CHECK_THROWS_WITH(sim::Raycaster(nan_vertex), Catch::Contains("not finite"));

  FlatScene short_classes = good;
  short_classes.triangle_class.clear();
  CHECK_THROWS_WITH(sim::Raycaster(short_classes), Catch::Contains("differ in size"));
}
