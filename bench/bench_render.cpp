// Rendering speed: a 688×550 camera frame and the orthophoto + DEM of a 200 m site at 0.34 m/px.
// Scene: a synthetic ≥ 200k-triangle town built here (streets, sidewalks, lawns, box buildings,
// tessellated tree crowns, cars). Run with LP_NUM_THREADS=1 and =2 (llvmpipe reads it once).
// Also writes /tmp/aerial_overview.png, /tmp/camera.png and /tmp/camera_winter.png to look at.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>

#include "sim/aerial.hpp"
#include "sim/renderer.hpp"

namespace {

using sim::SemanticClass;

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
float uniform(std::uint64_t key, float lo, float hi) {
  return lo + (hi - lo) * static_cast<float>(splitmix64(key) >> 40) * 0x1.0p-24f;
}

sim::Material material(SemanticClass c, const std::string& suffix, const Eigen::Vector3f& albedo) {
  return {std::string(sim::class_info(c).name) + suffix, c, albedo};
}

void add_tri(sim::Mesh& m, const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
             std::uint16_t mi) {
  const int base = static_cast<int>(m.vertices.size());
  m.vertices.insert(m.vertices.end(), {a, b, c});
  m.triangles.emplace_back(base, base + 1, base + 2);
  m.triangle_material.push_back(mi);
}

void add_box(sim::Mesh& m, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const sim::Material& mat) {
  const std::uint16_t mi = m.material_index(mat);
  auto p = [&](int x, int y, int z) {
    return Eigen::Vector3f(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z());
  };
  const int faces[5][4][3] = {{{0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}}, {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}},
                              {{1, 1, 0}, {0, 1, 0}, {0, 1, 1}, {1, 1, 1}}, {{0, 1, 0}, {0, 0, 0}, {0, 0, 1}, {0, 1, 1}},
                              {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}, {1, 0, 1}}};
  for (const auto& f : faces) {
    const Eigen::Vector3f a = p(f[0][0], f[0][1], f[0][2]), b = p(f[1][0], f[1][1], f[1][2]);
    const Eigen::Vector3f c = p(f[2][0], f[2][1], f[2][2]), d = p(f[3][0], f[3][1], f[3][2]);
    add_tri(m, a, b, c, mi);
    add_tri(m, a, c, d, mi);
  }
}

// A tree crown: an ellipsoid of 24 × 16 segments (768 triangles).
void add_crown(sim::Mesh& m, const Eigen::Vector3f& centre, const Eigen::Vector3f& radii, const sim::Material& mat) {
  const std::uint16_t mi = m.material_index(mat);
  constexpr int kSeg = 24, kRings = 16;
  const int base = static_cast<int>(m.vertices.size());
  for (int j = 0; j <= kRings; ++j) {  // shared vertices, seam duplicated
    for (int i = 0; i <= kSeg; ++i) {
      const float lon = 6.2831853f * static_cast<float>(i) / kSeg, lat = 3.14159265f * static_cast<float>(j) / kRings;
      m.vertices.push_back(centre + radii.cwiseProduct(Eigen::Vector3f(std::sin(lat) * std::cos(lon),
                                                                      std::sin(lat) * std::sin(lon), std::cos(lat))));
    }
  }
  auto v = [&](int i, int j) { return base + j * (kSeg + 1) + i; };
  for (int j = 0; j < kRings; ++j) {
    for (int i = 0; i < kSeg; ++i) {
      m.triangles.emplace_back(v(i, j), v(i, j + 1), v(i + 1, j + 1));
      m.triangles.emplace_back(v(i, j), v(i + 1, j + 1), v(i + 1, j));
      m.triangle_material.insert(m.triangle_material.end(), 2, mi);
    }
  }
}

constexpr float kSite_m = 200.0f;
constexpr float kStreets_m[3] = {25.0f, 95.0f, 165.0f};  // centre lines, both directions
constexpr float kHalfRoad_m = 4.0f, kSidewalk_m = 3.0f;

float street_distance(float x, float y) {
  float d = 1e9f;
  for (const float s : kStreets_m) d = std::min({d, std::abs(x - s), std::abs(y - s)});
  return d;
}

void add_ground(sim::Mesh& m) {
  const sim::Material road = material(SemanticClass::kRoad, "", {0.09f, 0.09f, 0.095f});
  const sim::Material walk = material(SemanticClass::kSidewalk, "", {0.30f, 0.29f, 0.27f});
  const sim::Material lawn = material(SemanticClass::kGrass, "", {0.09f, 0.22f, 0.05f});
  const int base = static_cast<int>(m.vertices.size());  // a 1 m grid of shared vertices
  for (int iy = 0; iy <= 200; ++iy) {
    for (int ix = 0; ix <= 200; ++ix) m.vertices.emplace_back(static_cast<float>(ix), static_cast<float>(iy), 0.0f);
  }
  for (int iy = 0; iy < 200; ++iy) {
    for (int ix = 0; ix < 200; ++ix) {
      const float d = street_distance(static_cast<float>(ix) + 0.5f, static_cast<float>(iy) + 0.5f);
      const sim::Material& mat = d < kHalfRoad_m ? road : d < kHalfRoad_m + kSidewalk_m ? walk : lawn;
      const std::uint16_t mi = m.material_index(mat);
      const int v = base + iy * 201 + ix;
      m.triangles.emplace_back(v, v + 1, v + 202);
      m.triangles.emplace_back(v, v + 202, v + 201);
      m.triangle_material.insert(m.triangle_material.end(), 2, mi);
    }
  }
}

void add_buildings(sim::Mesh& m) {
  const Eigen::Vector3f colours[4] = {{0.35f, 0.33f, 0.31f}, {0.38f, 0.17f, 0.11f}, {0.22f, 0.21f, 0.22f}, {0.45f, 0.40f, 0.33f}};
  const float edges[4] = {0.0f, 25.0f, 95.0f, 165.0f};
  std::uint64_t key = 1000;
  for (int by = 0; by < 4; ++by) {
    for (int bx = 0; bx < 4; ++bx) {
      const float x0 = edges[bx] + 10.0f, x1 = (bx < 3 ? edges[bx + 1] : kSite_m) - 10.0f;
      const float y0 = edges[by] + 10.0f, y1 = (by < 3 ? edges[by + 1] : kSite_m) - 10.0f;
      if (x1 - x0 < 10.0f || y1 - y0 < 10.0f || (bx + by) % 4 == 3) continue;  // small blocks and parks
      for (float y = y0; y + 12.0f <= y1; y += uniform(++key, 20.0f, 30.0f)) {
        const float w = uniform(++key, 10.0f, std::min(45.0f, x1 - x0));
        const float x = x0 + uniform(++key, 0.0f, x1 - x0 - w);
        const float h = uniform(++key, 4.0f, 25.0f);
        const Eigen::Vector3f albedo = colours[splitmix64(++key) % 4] * uniform(++key, 0.8f, 1.2f);
        add_box(m, {x, y, 0}, {x + w, y + uniform(++key, 10.0f, 18.0f), h},
                material(SemanticClass::kBuilding, "_" + std::to_string(key), albedo));
      }
    }
  }
}

void add_trees_and_cars(sim::Mesh& m) {
  const sim::Material trunk = material(SemanticClass::kTreeTrunk, "", {0.18f, 0.12f, 0.07f});
  const sim::Material canopy = material(SemanticClass::kTreeCanopy, "", {0.07f, 0.19f, 0.04f});
  const Eigen::Vector3f car_colours[3] = {{0.5f, 0.05f, 0.04f}, {0.6f, 0.6f, 0.62f}, {0.03f, 0.05f, 0.15f}};
  std::uint64_t key = 5000;
  for (const float s : kStreets_m) {
    for (float t = 4.0f; t < kSite_m; t += 12.0f) {
      for (const float side : {-1.0f, 1.0f}) {
        for (int dir = 0; dir < 2; ++dir) {
          const float off = s + side * (kHalfRoad_m + 1.8f);
          const Eigen::Vector3f base = dir ? Eigen::Vector3f(off, t, 0) : Eigen::Vector3f(t, off, 0);
          if (street_distance(base.x(), base.y()) < kHalfRoad_m + 1.0f) continue;  // crossings
          const float r = uniform(++key, 2.2f, 3.5f);
          add_box(m, base + Eigen::Vector3f(-0.2f, -0.2f, 0), base + Eigen::Vector3f(0.2f, 0.2f, 3.5f), trunk);
          add_crown(m, base + Eigen::Vector3f(0, 0, 3.2f + r), {r, r, 1.2f * r}, canopy);
          if (splitmix64(++key) % 3 == 0) {  // a car parked at the kerb
            const Eigen::Vector3f c = (dir ? Eigen::Vector3f(s + side * 2.8f, t + 6.0f, 0) : Eigen::Vector3f(t + 6.0f, s + side * 2.8f, 0));
            const Eigen::Vector3f half = dir ? Eigen::Vector3f(0.9f, 2.2f, 0) : Eigen::Vector3f(2.2f, 0.9f, 0);
            const sim::Material car = material(SemanticClass::kVehicle, std::to_string(key % 3), car_colours[key % 3]);
            add_box(m, c - half + Eigen::Vector3f(0, 0, 0.2f), c + half + Eigen::Vector3f(0, 0, 1.0f), car);
            add_box(m, c - 0.6f * half + Eigen::Vector3f(0, 0, 1.0f), c + 0.5f * half + Eigen::Vector3f(0, 0, 1.5f), car);
          }
        }
      }
    }
  }
}

const sim::FlatScene& town() {
  static const sim::FlatScene scene = [] {
    sim::Scene s;
    add_ground(s.static_mesh);
    add_buildings(s.static_mesh);
    add_trees_and_cars(s.static_mesh);
    s.bounds_m = Eigen::AlignedBox2f(Eigen::Vector2f::Zero(), Eigen::Vector2f::Constant(kSite_m));
    return sim::flatten(s);
  }();
  return scene;
}

// On the western north-south street, 1.8 m up, looking north-north-east along it.
Eigen::Isometry3d street_camera() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  T.linear() = Eigen::AngleAxisd(-0.25, Eigen::Vector3d::UnitZ()) * T.linear();
  T.translation() << 23.0, 50.0, 1.8;
  return T;
}

void BM_CameraFrame(benchmark::State& state) {
  sim::Renderer renderer(town(), {});
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(688, 550, 90.0);
  renderer.render_camera(street_camera(), cam);  // shader compilation, framebuffer creation
  for (auto _ : state) benchmark::DoNotOptimize(renderer.render_camera(street_camera(), cam));
  state.counters["triangles"] = static_cast<double>(town().triangles.size());
}
BENCHMARK(BM_CameraFrame)->Unit(benchmark::kMillisecond);

void BM_CameraFrameWinter(benchmark::State& state) {  // two passes (see-through canopy)
  sim::Appearance winter;
  winter.season = sim::Season::kWinter;
  sim::Renderer renderer(town(), winter);
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(688, 550, 90.0);
  renderer.render_camera(street_camera(), cam);
  for (auto _ : state) benchmark::DoNotOptimize(renderer.render_camera(street_camera(), cam));
}
BENCHMARK(BM_CameraFrameWinter)->Unit(benchmark::kMillisecond);

// Everything: context, upload, shader compilation, shadow map, ortho render and DEM model.
void BM_AerialProducts(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(sim::render_aerial(town(), {}, 0.34, {}, 1));
}
BENCHMARK(BM_AerialProducts)->Unit(benchmark::kMillisecond);

void BM_OrthoOnly(benchmark::State& state) {  // render_ortho on an existing Renderer
  sim::Renderer renderer(town(), {});
  const sim::AerialGrid grid = sim::AerialGrid::covering(town().bounds_m, 0.34);
  renderer.render_ortho(grid);
  for (auto _ : state) benchmark::DoNotOptimize(renderer.render_ortho(grid));
}
BENCHMARK(BM_OrthoOnly)->Unit(benchmark::kMillisecond);

void write_images() {
  cv::imwrite("/tmp/aerial_overview.png", sim::aerial_overview(sim::render_aerial(town(), {}, 0.34, {}, 1)));
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(688, 550, 90.0);
  sim::Renderer summer(town(), {});
  cv::imwrite("/tmp/camera.png", summer.render_camera(street_camera(), cam).rgb);
  sim::Appearance winter;
  winter.season = sim::Season::kWinter;
  winter.overcast = 0.5f;
  sim::Renderer cold(town(), winter);
  cv::imwrite("/tmp/camera_winter.png", cold.render_camera(street_camera(), cam).rgb);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  write_images();
  std::printf("scene: %zu triangles\n", town().triangles.size());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
