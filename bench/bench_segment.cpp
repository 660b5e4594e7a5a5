// Ground-image segmentation on one core: the RTrees reference (features, RTrees::predict,
// mode_filter, nearest upsampling: what SegmenterModel::segment() did before the flat forest),
// SegmenterModel::segment() on the flat forest, and segment_at() for what the localizer asks of a
// frame (the LiDAR points' pixels and the bottom quarter for the surface type). Also the parts:
// features alone, each forest alone on the same feature rows.
//
// Model and image: UGVREG_BENCH_GROUND_MODEL (a ground.yml of `ugvreg train-segmenter`) and
// UGVREG_BENCH_GROUND_IMAGE (a camera image, e.g. a dataset's sensor/images/000050.png); without
// them a ground model with the default SegmenterConfig (40 trees, depth 16, 30,000 samples) is
// trained on synthetic 688x550 images first, and segments another one.
// Run: taskset -c 0 build/bench/bench_segment   (results: docs/BENCHMARKS.md)
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <stdexcept>
#include <string>

#include "localizer/flat_forest.hpp"
#include "localizer/segmentation.hpp"

using namespace localizer;
namespace fs = std::filesystem;

namespace {

// Sky, road, and noisy rectangles of grass, ground, building and vegetation colours.
LabelledImage synthetic_image(std::uint64_t seed) {
  const cv::Size size(688, 550);
  cv::RNG rng(seed);
  LabelledImage im;
  im.bgr = cv::Mat(size, CV_8UC3, cv::Scalar(120, 124, 128));
  im.labels = cv::Mat(size, CV_8U, cv::Scalar(1));
  const cv::Scalar colours[] = {{30, 110, 40}, {60, 90, 140}, {170, 160, 150}, {40, 80, 30}};
  const std::uint8_t classes[] = {3, 2, 4, 5};
  for (int k = 0; k < 40; ++k) {
    const int i = k % 4;
    const cv::Rect r(rng.uniform(-20, size.width), rng.uniform(size.height / 5, size.height),
                     rng.uniform(10, 200), rng.uniform(10, 150));
    cv::rectangle(im.bgr, r, colours[i], -1);
    cv::rectangle(im.labels, r, cv::Scalar(classes[i]), -1);
  }
  im.bgr.rowRange(0, size.height / 4).setTo(cv::Scalar(235, 200, 170));
  im.labels.rowRange(0, size.height / 4).setTo(0);
  cv::Mat noise(size, CV_16SC3), textured;
  rng.fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(18));
  im.bgr.convertTo(textured, CV_16SC3);
  textured += noise;
  textured.convertTo(im.bgr, CV_8UC3);
  return im;
}

// HDL-32E beams (+10.67 to -30.67 degrees, 1.33 apart, about 2170 firings a turn) seen by the
// 90 degree 688x550 camera beside it (parallax ignored), then every pixel of the bottom quarter.
std::vector<cv::Point> lidar_pixels(cv::Size size) {
  std::vector<cv::Point> out;
  const double f = size.width / 2.0, cx = size.width / 2.0, cy = size.height / 2.0,
               pi = std::acos(-1.0);
  for (int ring = 0; ring < 32; ++ring) {
    const double elevation = (10.67 - 1.33 * ring) * pi / 180.0;
    for (int k = 0; k < 2170; ++k) {
      const double azimuth = (k * 360.0 / 2170.0 - 180.0) * pi / 180.0;
      if (std::abs(azimuth) >= pi / 4) continue;
      const double u = cx + f * std::tan(azimuth),
                   v = cy - f * std::tan(elevation) / std::cos(azimuth);
      if (u >= 0 && v >= 0 && u < size.width && v < size.height)
        out.push_back({static_cast<int>(u), static_cast<int>(v)});
    }
  }
  return out;
}

std::vector<cv::Point> bottom_quarter(cv::Size size) {
  std::vector<cv::Point> out;
  for (int y = size.height - size.height / 4; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) out.push_back({x, y});
  return out;
}

struct Fixture {
  SegmenterModel model;
  cv::Ptr<cv::ml::RTrees> rtrees;
  std::unique_ptr<FlatForest> flat;
  int window = 5;
  double scale = 0.5;
  cv::Mat image, small, features;
  std::vector<cv::Point> lidar, lidar_and_bottom;

  static SegmenterModel make_model(fs::path& file) {
    if (const char* m = std::getenv("UGVREG_BENCH_GROUND_MODEL")) {
      file = m;
      return SegmenterModel::load(file);
    }
    std::vector<LabelledImage> training;
    for (std::uint64_t seed = 1; seed <= 6; ++seed) training.push_back(synthetic_image(seed));
    SegmenterModel trained = SegmenterModel::train(training, SegmentationDomain::kGround);
    file =
        fs::temp_directory_path() / ("ugvreg_bench_segment_" + std::to_string(::getpid()) + ".yml");
    trained.save(file);
    return trained;
  }

  explicit Fixture(fs::path file = {}) : model(make_model(file)) {
    cv::setNumThreads(1);
    cv::FileStorage in(file.string(), cv::FileStorage::READ);
    rtrees = cv::ml::RTrees::create();
    rtrees->read(in["forest"]);
    flat = std::make_unique<FlatForest>(*rtrees, FlatForest::inputs_of(in["forest"]));
    in["mode_window_px"] >> window;
    in["ground_scale"] >> scale;
    in.release();
    if (!std::getenv("UGVREG_BENCH_GROUND_MODEL")) fs::remove(file);
    const char* im = std::getenv("UGVREG_BENCH_GROUND_IMAGE");
    image = im ? cv::imread(im, cv::IMREAD_COLOR) : synthetic_image(99).bgr;
    if (image.empty()) throw std::runtime_error("cannot read UGVREG_BENCH_GROUND_IMAGE");
    small = downscaled(image);
    features = pixel_features(small, SegmentationDomain::kGround);
    lidar = lidar_pixels(image.size());
    lidar_and_bottom = lidar;
    for (const cv::Point& p : bottom_quarter(image.size())) lidar_and_bottom.push_back(p);
  }

  cv::Mat downscaled(const cv::Mat& bgr) const {
    cv::Mat out;
    cv::resize(bgr, out,
               cv::Size(static_cast<int>(std::lround(bgr.cols * scale)),
                        static_cast<int>(std::lround(bgr.rows * scale))),
               0, 0, cv::INTER_AREA);
    return out;
  }

  cv::Mat segment_reference(const cv::Mat& bgr) const {
    const cv::Mat s = downscaled(bgr);
    cv::Mat predicted, labels, out;
    rtrees->predict(pixel_features(s, SegmentationDomain::kGround), predicted);
    predicted.convertTo(labels, CV_8U);
    cv::resize(mode_filter(labels.reshape(1, s.rows), window), out, bgr.size(), 0, 0,
               cv::INTER_NEAREST);
    return out;
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

bool same_as_reference(benchmark::State& state) {
  const Fixture& f = fixture();
  static const cv::Mat reference = f.segment_reference(f.image);
  static const bool same = cv::countNonZero(f.model.segment(f.image) != reference) == 0;
  if (!same) state.SkipWithError("segment() differs from the RTrees reference");
  return same;
}

void BM_SegmentRTreesReference(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!same_as_reference(state)) return;
  for (auto _ : state) benchmark::DoNotOptimize(f.segment_reference(f.image));
}

void BM_Segment(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!same_as_reference(state)) return;
  for (auto _ : state) benchmark::DoNotOptimize(f.model.segment(f.image));
}

// Arg 0: the LiDAR points' pixels only; 1: and the bottom quarter.
void BM_SegmentAt(benchmark::State& state) {
  const Fixture& f = fixture();
  if (!same_as_reference(state)) return;
  const std::vector<cv::Point>& pixels = state.range(0) ? f.lidar_and_bottom : f.lidar;
  for (auto _ : state) benchmark::DoNotOptimize(f.model.segment_at(f.image, pixels));
  state.counters["pixels"] = static_cast<double>(pixels.size());
}

void BM_Features(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state)
    benchmark::DoNotOptimize(pixel_features(f.downscaled(f.image), SegmentationDomain::kGround));
}

void BM_ForestRTrees(benchmark::State& state) {
  const Fixture& f = fixture();
  cv::Mat out;
  for (auto _ : state) {
    f.rtrees->predict(f.features, out);
    benchmark::DoNotOptimize(out.data);
  }
  state.counters["samples"] = f.features.rows;
}

void BM_ForestFlat(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) benchmark::DoNotOptimize(f.flat->predict(f.features));
  state.counters["samples"] = f.features.rows;
}

// On a shared machine the least time of the repetitions is the steadiest figure:
// --benchmark_repetitions=N adds it as the "_min" row.
double least(const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); }

}  // namespace

BENCHMARK(BM_SegmentRTreesReference)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", least);
BENCHMARK(BM_Segment)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", least);
BENCHMARK(BM_SegmentAt)
    ->ArgName("bottom")
    ->Arg(0)
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", least);
BENCHMARK(BM_Features)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", least);
BENCHMARK(BM_ForestRTrees)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", least);
BENCHMARK(BM_ForestFlat)->Unit(benchmark::kMillisecond)->ComputeStatistics("min", least);
BENCHMARK_MAIN();
