// Rendering speed: a 688×550 camera frame and the orthophoto + DEM of a 200 m site at 0.34 m/px.
// Scene: the generated default site (sim::generate_scene({}), 200 m × 200 m).
// Run with LP_NUM_THREADS=1 and =2 (llvmpipe reads it once per process); LP_NUM_THREADS=0 runs
// all llvmpipe work on the calling thread, so the CPU column is then the whole cost of a frame.
// Also writes /tmp/aerial_overview.png, /tmp/camera.png and /tmp/camera_winter.png to look at, and
// the camera labels (/tmp/camera*_labels.png) and depth (/tmp/camera*_depth.f32, raw float rows) to
// compare exactly between two builds.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "sim/aerial.hpp"
#include "sim/renderer.hpp"
#include "sim/scene_generator.hpp"

namespace {

const sim::GeneratedSite& site() {
  static const sim::GeneratedSite generated = sim::generate_scene({});
  return generated;
}

const sim::FlatScene& town() {
  static const sim::FlatScene scene = sim::flatten(site().scene);
  return scene;
}

// On the longest street, 1.8 m up, a quarter of the way along it, looking along it.
Eigen::Isometry3d street_camera() {
  const sim::StreetNetwork& streets = site().streets;
  std::pair<int, int> longest = streets.edges.front();
  for (const auto& e : streets.edges) {
    if ((streets.nodes_m[e.second] - streets.nodes_m[e.first]).norm() >
        (streets.nodes_m[longest.second] - streets.nodes_m[longest.first]).norm()) {
      longest = e;
    }
  }
  const Eigen::Vector2d a = streets.nodes_m[longest.first].cast<double>(),
                        b = streets.nodes_m[longest.second].cast<double>();
  const Eigen::Vector2d forward = (b - a).normalized(), right(forward.y(), -forward.x());
  const Eigen::Vector2d p = a + 0.25 * (b - a) + 1.5 * right;  // in the right-hand lane
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) << right.x(), right.y(), 0.0;      // x_cam: right
  T.linear().col(1) << 0.0, 0.0, -1.0;                 // y_cam: down
  T.linear().col(2) << forward.x(), forward.y(), 0.0;  // z_cam: forward
  T.translation() << p.x(), p.y(), 1.8;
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

void write_camera(const std::string& stem, const sim::CameraImage& img) {
  cv::imwrite(stem + ".png", img.rgb);
  cv::imwrite(stem + "_labels.png", img.labels);
  std::ofstream depth(stem + "_depth.f32", std::ios::binary);
  depth.write(reinterpret_cast<const char*>(img.depth_m.data),
              static_cast<std::streamsize>(img.depth_m.total() * sizeof(float)));
}

void write_images() {
  cv::imwrite("/tmp/aerial_overview.png",
              sim::aerial_overview(sim::render_aerial(town(), {}, 0.34, {}, 1)));
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(688, 550, 90.0);
  sim::Renderer summer(town(), {});
  write_camera("/tmp/camera", summer.render_camera(street_camera(), cam));
  sim::Appearance winter;
  winter.season = sim::Season::kWinter;
  winter.overcast = 0.5f;
  sim::Renderer cold(town(), winter);
  write_camera("/tmp/camera_winter", cold.render_camera(street_camera(), cam));
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  write_images();
  std::printf("scene: %zu triangles\n", town().triangles.size());
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
