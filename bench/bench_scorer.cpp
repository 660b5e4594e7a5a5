// Scoring and aerial-descriptor throughput on a synthetic 700 x 700 map (>= 300k traversable
// pixels). Scoring runs on one core (tbb::global_control), map descriptors on two. Argument
// "sem": 0 range only, 1 range + semantic, 2 range + semantic on a map whose class-5 rectangles
// are crowns seen only from 16.8 m (the RANGE-SEMANTIC map, with passed ranges).
// Run: build-*/bench/bench_scorer   (results: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "localizer/descriptor.hpp"
#include "localizer/rng.hpp"
#include "localizer/scorer.hpp"

using namespace localizer;

namespace {

struct Fixture {
  cv::Mat obstacles, labels, traversable;
  DescriptorConfig config;
  double resolution_m = 0.34;  // the default map's
  MapDescriptors map, crowned;
  Descriptor ugv;

  Fixture()
      : obstacles(700, 700, CV_8U, cv::Scalar(0)),
        labels(700, 700, CV_8U, cv::Scalar(kInvalidLabel)) {
    Rng rng(1);
    while (cv::countNonZero(obstacles) < 700 * 700 - 320000) {  // random rectangles, 7 classes
      const int w = 3 + static_cast<int>(rng.below(30)), h = 3 + static_cast<int>(rng.below(30));
      const cv::Rect r(static_cast<int>(rng.below(700 - w)), static_cast<int>(rng.below(700 - h)),
                       w, h);
      obstacles(r).setTo(1);
      labels(r).setTo(static_cast<int>(rng.below(7)));
    }
    traversable = obstacles == 0;
    map = compute_map_descriptors(obstacles, labels, traversable, resolution_m, config);
    cv::Mat visible_from(obstacles.size(), CV_32F, cv::Scalar(0.0f));
    visible_from.setTo(16.8f, labels == 5);
    crowned =
        compute_map_descriptors(obstacles, labels, traversable, resolution_m, config, visible_from);
    // The UGV: a map pixel's view, turned by 17 lines, labels only in a 120 degree camera view.
    const cv::Point p = map.pixels[map.size() / 2];
    const Descriptor seen =
        compute_descriptor(obstacles, labels, {p.x + 0.5, p.y + 0.5}, resolution_m, config);
    ugv = seen;
    for (int i = 0; i < config.num_lines; ++i) {
      ugv.range[i] = seen.range[(i + 17) % config.num_lines];
      ugv.label[i] =
          i < config.num_lines / 3 ? seen.label[(i + 17) % config.num_lines] : kInvalidLabel;
    }
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

ScoreConfig score_config(const benchmark::State& state) {
  ScoreConfig c;
  c.use_semantics = state.range(0) != 0;
  return c;
}

const MapDescriptors& map_for(const benchmark::State& state) {
  return state.range(0) == 2 ? fixture().crowned : fixture().map;
}

void set_counters(benchmark::State& state) {
  state.counters["pixels"] = static_cast<double>(fixture().map.size());
  state.counters["px_per_s"] = benchmark::Counter(static_cast<double>(fixture().map.size()),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ScoreMap(benchmark::State& state) {
  const Fixture& f = fixture();
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (auto _ : state)
    benchmark::DoNotOptimize(score_map(map_for(state), f.ugv, score_config(state)));
  set_counters(state);
}

void BM_ScoreMapPortable(benchmark::State& state) {
  const Fixture& f = fixture();
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (auto _ : state)
    benchmark::DoNotOptimize(detail::score_map_with(map_for(state), f.ugv, score_config(state),
                                                    detail::ScoreKernel::kPortable));
  set_counters(state);
}

void BM_ScoreReference(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state)
    benchmark::DoNotOptimize(score_reference(map_for(state), f.ugv, score_config(state)));
  set_counters(state);
}

void BM_BestScore(benchmark::State& state) {
  const Fixture& f = fixture();
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  for (auto _ : state)
    benchmark::DoNotOptimize(best_score(map_for(state), f.ugv, score_config(state)));
  set_counters(state);
}

void BM_MapDescriptors2Threads(benchmark::State& state) {
  const Fixture& f = fixture();
  tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
  for (auto _ : state)
    benchmark::DoNotOptimize(
        compute_map_descriptors(f.obstacles, f.labels, f.traversable, f.resolution_m, f.config));
  set_counters(state);
}

}  // namespace

BENCHMARK(BM_ScoreMap)
    ->ArgName("sem")
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ScoreMapPortable)
    ->ArgName("sem")
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_ScoreReference)
    ->ArgName("sem")
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(1);
BENCHMARK(BM_BestScore)
    ->ArgName("sem")
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_MapDescriptors2Threads)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
