// One HDL-32E revolution (69,440 rays) on one core, packet-16 fast path vs a plain
// rtcIntersect1 sweep (one ray at a time, same per-return model), in two scenes of > 200k
// triangles: the procedural urban site of sim::generate_scene (default config, 200 m; also
// with watertight traversal) and a fixed synthetic one built here (ground grid, box
// buildings, tessellated tree canopies, box vehicles) that does not change when the generator does.
// Also: the beam model (sub-rays, dual returns), moving actors (motion-blur scene committed per
// revolution) and the pcap writer's share of a continuous stream, each against the packet-16
// single-ray revolution of the same run (docs/BENCHMARKS.md).
// Run: build-*/bench/bench_lidar --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Times are CPU time of the one tracing thread (the machine is shared; wall time is noisier).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>

#include "sim/actors.hpp"
#include "sim/hdl32e.hpp"
#include "sim/scene_generator.hpp"
#include "sim/velodyne_pcap.hpp"

namespace {

using Eigen::Vector3f;
using sim::FlatScene;
using sim::SemanticClass;

void add_triangle(FlatScene& s, int a, int b, int c, SemanticClass cls, std::uint16_t instance) {
  s.triangles.emplace_back(a, b, c);
  s.triangle_class.push_back(cls);
  s.triangle_instance.push_back(instance);
  s.triangle_albedo.emplace_back(0.5f, 0.5f, 0.5f);
}

void add_box(FlatScene& s, const Vector3f& lo, const Vector3f& hi, SemanticClass cls,
             std::uint16_t instance) {
  const int base = static_cast<int>(s.vertices.size());
  for (int i = 0; i < 8; ++i) {
    s.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(),
                            i & 4 ? hi.z() : lo.z());
  }
  const int faces[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& f : faces) {
    add_triangle(s, base + f[0], base + f[1], base + f[2], cls, instance);
    add_triangle(s, base + f[0], base + f[2], base + f[3], cls, instance);
  }
}

// A UV ellipsoid of segments x rings quads (2 * segments * (rings - 1) triangles).
void add_ellipsoid(FlatScene& s, const Vector3f& centre, const Vector3f& radii, int segments,
                   int rings) {
  const int base = static_cast<int>(s.vertices.size());
  for (int r = 0; r <= rings; ++r) {
    const float phi = 3.14159265f * static_cast<float>(r) / static_cast<float>(rings);
    for (int k = 0; k < segments; ++k) {
      const float theta = 6.28318531f * static_cast<float>(k) / static_cast<float>(segments);
      s.vertices.push_back(
          centre + radii.cwiseProduct(Vector3f(std::sin(phi) * std::cos(theta),
                                               std::sin(phi) * std::sin(theta), std::cos(phi))));
    }
  }
  for (int r = 0; r < rings; ++r) {
    for (int k = 0; k < segments; ++k) {
      const int a = base + r * segments + k, b = base + r * segments + (k + 1) % segments;
      const int c = a + segments, d = b + segments;
      if (r > 0) add_triangle(s, a, b, d, SemanticClass::kTreeCanopy, 0);
      if (r < rings - 1) add_triangle(s, a, d, c, SemanticClass::kTreeCanopy, 0);
    }
  }
}

// 240 m x 240 m: ground tiles of 1 m, a 4 x 4 grid of blocks with buildings along 12 m wide
// streets at x, y = 0 (mod 60), street trees every 10 m, parked vehicles.
FlatScene urban_scene() {
  FlatScene s;
  const int n = 240;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i)
      s.vertices.emplace_back(static_cast<float>(i - 120), static_cast<float>(j - 120), 0.0f);
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i;
      const bool road = (i % 60) < 12 || (j % 60) < 12;
      const SemanticClass cls = road ? SemanticClass::kRoad : SemanticClass::kGrass;
      add_triangle(s, a, a + 1, a + n + 2, cls, 0);
      add_triangle(s, a, a + n + 2, a + n + 1, cls, 0);
    }
  }
  std::uint16_t instance = 1;
  for (int bx = 0; bx < 4; ++bx) {
    for (int by = 0; by < 4; ++by) {
      const float x0 = -120.0f + 60.0f * static_cast<float>(bx) + 14.0f,
                  y0 = -120.0f + 60.0f * static_cast<float>(by) + 14.0f;
      for (int k = 0; k < 4; ++k) {  // four buildings per block
        const float dx = static_cast<float>(k % 2) * 22.0f, dy = static_cast<float>(k / 2) * 22.0f;
        const float h = 6.0f + static_cast<float>((bx * 7 + by * 3 + k * 5) % 20);
        add_box(s, {x0 + dx, y0 + dy, 0.0f}, {x0 + dx + 20.0f, y0 + dy + 20.0f, h},
                SemanticClass::kBuilding, 0);
      }
      for (int t = 0; t < 5; ++t) {  // street trees along the block's south edge
        const Vector3f base(x0 + 4.0f + 10.0f * static_cast<float>(t), y0 - 1.5f, 0.0f);
        add_box(s, base + Vector3f(-0.15f, -0.15f, 0.0f), base + Vector3f(0.15f, 0.15f, 2.5f),
                SemanticClass::kTreeTrunk, 0);
        add_ellipsoid(s, base + Vector3f(0, 0, 5.0f), {2.5f, 2.5f, 3.0f}, 48, 32);
      }
      for (int v = 0; v < 3; ++v) {  // parked vehicles at the road edge
        const Vector3f lo(x0 + 5.0f + 15.0f * static_cast<float>(v), y0 - 13.0f, 0.0f);
        add_box(s, lo, lo + Vector3f(4.5f, 1.8f, 1.5f), SemanticClass::kVehicle, instance++);
      }
    }
  }
  return s;
}

struct Fixture {
  std::unique_ptr<sim::Raycaster> raycaster;
  Eigen::Vector3f start{0.0f, 0.0f, 1.8f};  // the LiDAR's position at t = 0, on a street
  sim::StreetNetwork streets;               // generated sites only
};

const Fixture& synthetic() {
  static const Fixture f{
      std::make_unique<sim::Raycaster>(urban_scene()), {-60.0f, -114.0f, 1.8f}, {}};
  return f;
}

// The default generated site; the robot starts at the middle of its first street.
Fixture make_generated(bool watertight) {
  const sim::GeneratedSite site = sim::generate_scene();
  const auto& edge = site.streets.edges.front();
  const Eigen::Vector2f mid = 0.5f * (site.streets.nodes_m[static_cast<std::size_t>(edge.first)] +
                                      site.streets.nodes_m[static_cast<std::size_t>(edge.second)]);
  sim::RaycasterOptions options;
  options.watertight = watertight;
  return Fixture{std::make_unique<sim::Raycaster>(sim::flatten(site.scene), options),
                 {mid.x(), mid.y(), 1.8f},
                 site.streets};
}
const Fixture& generated() {
  static const Fixture f = make_generated(false);
  return f;
}
// The same with RTC_SCENE_FLAG_ROBUST, to show what watertight traversal costs.
const Fixture& generated_watertight() {
  static const Fixture f = make_generated(true);
  return f;
}

// The robot drives along +x at 1.5 m/s from the fixture's start.
void run_revolution(benchmark::State& state, const Fixture& f, sim::Hdl32eTracing tracing,
                    const sim::Hdl32eConfig& config = {}, const sim::Actors* actors = nullptr) {
  const tbb::global_control one_core(tbb::global_control::max_allowed_parallelism, 1);
  sim::MovingRaycaster moving;
  const auto pose = [&f](double t) {
    Eigen::Isometry3f T = Eigen::Isometry3f::Identity();
    T.translation() = f.start + Vector3f(1.5f * static_cast<float>(t), 0.0f, 0.0f);
    return T;
  };
  std::uint64_t revolution = 0;
  std::size_t points = 0;
  for (auto _ : state) {
    const std::uint64_t k = revolution++ % 10;  // the same 10 revolutions for both tracing modes
    const double t0 = 0.1 * static_cast<double>(k);
    if (actors != nullptr) {  // as simulate() does once per revolution
      moving.commit(actors->moving_triangles(
          t0, t0 + sim::hdl32e_revolution_duration_s(config.rotation_hz), 5,
          pose(t0).translation().head<2>().cast<double>(), config.max_range_m));
    }
    const sim::LidarScan scan = sim::simulate_revolution(
        *f.raycaster, pose, t0, config, 1, k, tracing, actors != nullptr ? &moving : nullptr);
    points += scan.points.size();
    benchmark::DoNotOptimize(scan.points.data());
  }
  state.counters["triangles"] = static_cast<double>(f.raycaster->num_triangles());
  state.counters["points"] =
      benchmark::Counter(static_cast<double>(points), benchmark::Counter::kAvgIterations);
  state.counters["rays_per_s"] =
      benchmark::Counter(69440.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Hdl32eRevolution_Packet16_Generated(benchmark::State& state) {
  run_revolution(state, generated(), sim::Hdl32eTracing::kPacket16);
}
void BM_Hdl32eRevolution_Packet16Watertight_Generated(benchmark::State& state) {
  run_revolution(state, generated_watertight(), sim::Hdl32eTracing::kPacket16);
}
void BM_Hdl32eRevolution_SingleRay_Generated(benchmark::State& state) {
  run_revolution(state, generated(), sim::Hdl32eTracing::kSingleRay);
}
void BM_Hdl32eRevolution_Packet16_Synthetic(benchmark::State& state) {
  run_revolution(state, synthetic(), sim::Hdl32eTracing::kPacket16);
}
void BM_Hdl32eRevolution_SingleRay_Synthetic(benchmark::State& state) {
  run_revolution(state, synthetic(), sim::Hdl32eTracing::kSingleRay);
}

// The beam model: Arg(0) sub-rays, dual returns.
void BM_Hdl32eRevolution_SubRaysDual_Generated(benchmark::State& state) {
  sim::Hdl32eConfig config;
  config.sub_rays = static_cast<int>(state.range(0));
  config.return_mode = sim::Hdl32eReturnMode::kDual;
  run_revolution(state, generated(), sim::Hdl32eTracing::kPacket16, config);
}
void BM_Hdl32eRevolution_SubRays_Generated(benchmark::State& state) {
  sim::Hdl32eConfig config;
  config.sub_rays = static_cast<int>(state.range(0));
  run_revolution(state, generated(), sim::Hdl32eTracing::kPacket16, config);
}

// Moving actors on the generated site's streets: Arg(0) vehicles, as many cyclists, twice as
// many pedestrians; the per-revolution commit of their motion-blur scene included.
void BM_Hdl32eRevolution_Actors_Generated(benchmark::State& state) {
  const Fixture& f = generated();
  sim::ActorConfig config;
  config.vehicles = config.cyclists = static_cast<int>(state.range(0));
  config.pedestrians = 2 * static_cast<int>(state.range(0));
  const sim::Actors actors(config, f.streets, 3.0f, 10.0, 1, 1000, {});
  run_revolution(state, f, sim::Hdl32eTracing::kPacket16, sim::Hdl32eConfig{}, &actors);
  state.counters["actors"] = static_cast<double>(actors.size());
}

// What the continuous stream adds to a revolution besides tracing it: its 181 packets written.
void BM_PcapWriteRevolution_Generated(benchmark::State& state) {
  const Fixture& f = generated();
  const sim::Hdl32eConfig config;
  const auto pose = [&f](double) { return Eigen::Isometry3f(Eigen::Translation3f(f.start)); };
  const sim::LidarScan scan = sim::simulate_revolution(*f.raycaster, pose, 0.0, config, 1, 0);
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("bench_lidar_" + std::to_string(::getpid()) + ".pcap");
  {
    sim::VelodynePcapWriter writer(file);
    double t0 = 0.0;
    for (auto _ : state) {
      sim::LidarScan next = scan;
      next.t_start_s = t0;
      writer.write(next, config.rotation_hz);  // consecutive: one stream
      t0 += sim::hdl32e_revolution_duration_s(config.rotation_hz);
    }
    writer.close();
  }
  std::filesystem::remove(file);
  state.counters["points"] = static_cast<double>(scan.points.size());
}

void BM_RaycasterBuild(benchmark::State& state) {
  const FlatScene scene = urban_scene();
  for (auto _ : state) {
    const sim::Raycaster rc(scene);
    benchmark::DoNotOptimize(rc.num_triangles());
  }
  state.counters["triangles"] = static_cast<double>(scene.triangles.size());
}

}  // namespace

BENCHMARK(BM_Hdl32eRevolution_Packet16_Generated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_Packet16Watertight_Generated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_SingleRay_Generated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_Packet16_Synthetic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_SingleRay_Synthetic)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_SubRays_Generated)
    ->Arg(4)
    ->Arg(8)
    ->Arg(16)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_SubRaysDual_Generated)->Arg(1)->Arg(8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hdl32eRevolution_Actors_Generated)->Arg(10)->Arg(50)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PcapWriteRevolution_Generated)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RaycasterBuild)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_MAIN();
