// The whole per-frame path of the localizer, stage by stage, on a generated dataset (issue 15):
// read scan and image, obstacle points, camera labels, descriptor (rasterise, crowns,
// lines), scoring (S over every traversable pixel, surface gating), tracker update. Beside it,
// in the same run, the reference: the path as it was before the fast paths (the camera image
// segmented whole by OpenCV's RTrees, every point projected; the paper's particle filter), so
// the ratio holds on any machine. Start-up (map side) is timed once, warm (descriptors from the
// cache) and cold.
//
//   build/bench/bench_frame --dataset D [--models M] [--method range|range-semantic]
//                           [--frames 40] [--threads 1]
//   (taskset -c 0 for one core; results in docs/BENCHMARKS.md)
// A paper-site dataset and models: `ugvreg simulate --scenario scenarios/paper-site.yaml --out D`,
// `ugvreg export-training --out T && ugvreg train-segmenter --data T --out M`.
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <string>
#include <vector>

#include "localizer/learned_semantics.hpp"
#include "localizer/localizer.hpp"
#include "localizer/obstacles.hpp"
#include "localizer/scorer.hpp"

using namespace localizer;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// The ground segmentation as it was: features of the downscaled image, RTrees::predict on every
// pixel, the mode filter, nearest upsampling (segmentation.cpp before the flat forest).
struct ReferenceSegmenter {
  cv::Ptr<cv::ml::RTrees> forest;
  int window = 5;
  double scale = 0.5;
  explicit ReferenceSegmenter(const fs::path& ground_yml) {
    cv::FileStorage in(ground_yml.string(), cv::FileStorage::READ);
    forest = cv::ml::RTrees::create();
    forest->read(in["forest"]);
    in["mode_window_px"] >> window;
    in["ground_scale"] >> scale;
  }
  cv::Mat segment(const cv::Mat& bgr) const {
    cv::Mat small;
    cv::resize(bgr, small, cv::Size(static_cast<int>(std::lround(bgr.cols * scale)), static_cast<int>(std::lround(bgr.rows * scale))), 0,
               0, cv::INTER_AREA);
    cv::Mat predicted, labels, out;
    forest->predict(pixel_features(small, SegmentationDomain::kGround), predicted);
    predicted.convertTo(labels, CV_8U);
    cv::resize(mode_filter(labels.reshape(1, small.rows), window), out, bgr.size(), 0, 0, cv::INTER_NEAREST);
    return out;
  }
};

struct Stages {
  std::map<std::string, std::vector<double>> ms;
  void add(const std::string& stage, double v) { ms[stage].push_back(v); }
};

const char* const kStages[] = {"read scan + image", "obstacle points", "camera labels", "descriptor", "scoring", "tracker", "total"};

}  // namespace

int main(int argc, char** argv) {
  fs::path dataset_dir, models;
  std::string method = "range-semantic";
  int frames = 40, threads = 1;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--dataset") dataset_dir = v;
    else if (k == "--models") models = v;
    else if (k == "--method") method = v;
    else if (k == "--frames") frames = std::atoi(v.c_str());
    else if (k == "--threads") threads = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "bench_frame: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const bool semantic = method == "range-semantic";
  if (dataset_dir.empty() || (semantic && models.empty()) || frames < 1 || threads < 1) {
    std::fprintf(stderr, "usage: bench_frame --dataset D [--models M] [--method range|range-semantic] [--frames N] [--threads T]\n");
    return 2;
  }
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  cv::setNumThreads(threads);

  const Dataset dataset = Dataset::open(dataset_dir);
  std::unique_ptr<LearnedSemantics> learned = semantic ? LearnedSemantics::load(models) : nullptr;
  std::unique_ptr<ReferenceSegmenter> reference = semantic ? std::make_unique<ReferenceSegmenter>(models / "ground.yml") : nullptr;
  LocalizerConfig config;
  config.method = semantic ? Method::kRangeSemantic : Method::kRange;
  const fs::path cache = fs::temp_directory_path() / ("ugvreg_bench_frame_" + std::to_string(::getpid()));
  config.descriptor_cache_dir = cache;

  // Start-up: cold (descriptors computed and cached), then warm (from the cache).
  auto t0 = Clock::now();
  { const MapModel cold = build_map_model(dataset.aerial(), dataset.calibration(), config, learned.get()); }
  const double cold_ms = ms_since(t0);
  t0 = Clock::now();
  const MapModel map = build_map_model(dataset.aerial(), dataset.calibration(), config, learned.get());
  const double warm_ms = ms_since(t0);
  fs::remove_all(cache);

  DescriptorConfig dcfg = config.descriptor;
  dcfg.resolution_m = map.grid.resolution_m;
  ScoreConfig scfg = config.score;
  scfg.use_semantics = semantic;
  const double lidar_z = dataset.calibration().T_base_lidar.translation().z();
  const int half = static_cast<int>(std::ceil(dcfg.max_range_m / dcfg.resolution_m)) + 2;

  LocalizerConfig grid_config = config, paper_config = config;
  grid_config.tracker = TrackerKind::kGrid;
  paper_config.tracker = TrackerKind::kPaper;
  const std::unique_ptr<Tracker> grid = make_tracker(map, grid_config, 1), paper = make_tracker(map, paper_config, 1);

  Stages fast, ref;
  const std::size_t n = dataset.frames().size();
  const std::size_t step = std::max<std::size_t>(1, n / static_cast<std::size_t>(frames));
  int mismatches = 0, measured = 0;
  for (std::size_t k = 0; k < n && measured < frames; k += step, ++measured) {
    for (const bool is_fast : {true, false}) {
      Stages& s = is_fast ? fast : ref;
      const auto t_frame = Clock::now();
      auto t = Clock::now();
      const SensorFrame frame = dataset.load_frame(k);
      s.add("read scan + image", ms_since(t));
      if (!frame.scan) continue;
      t = Clock::now();
      const std::vector<int> obstacles = scan_obstacles(frame.scan->points, config.scan_obstacles);
      s.add("obstacle points", ms_since(t));
      std::vector<std::uint8_t> obstacle_labels;
      std::optional<Surface> surface;
      t = Clock::now();
      if (semantic) {
        if (is_fast) {
          const FrameLabels labels = learned->frame_labels(frame, dataset.calibration(), obstacles);
          for (std::uint8_t l : labels.points) obstacle_labels.push_back(correct_label(l, true));
          surface = labels.surface;
        } else {
          const cv::Mat image_labels = frame.image.empty() ? cv::Mat() : segmenter_to_match(reference->segment(frame.image));
          const std::vector<std::uint8_t> all = project_labels(dataset.calibration(), *frame.scan, image_labels);
          for (int i : obstacles) obstacle_labels.push_back(correct_label(all[static_cast<std::size_t>(i)], true));
          if (!image_labels.empty()) surface = surface_from_labels(image_labels);
        }
      }
      s.add("camera labels", ms_since(t));
      t = Clock::now();
      ScanGrid grid_scan = rasterize_scan(frame.scan->points, obstacles, obstacle_labels, dcfg.resolution_m, half);
      if (semantic) label_crowns(grid_scan, lidar_z, config.canopy);
      const Descriptor ugv = compute_descriptor(grid_scan.obstacles, grid_scan.labels, grid_scan.center_px, dcfg);
      s.add("descriptor", ms_since(t));
      t = Clock::now();
      const std::vector<PixelScore> scores = score_map(map.descriptors, ugv, scfg);
      FrameObservation f;
      f.index = frame.index;
      f.t_s = frame.t_s;
      f.scores.resize(scores.size());
      f.shifts.resize(scores.size());
      for (std::size_t i = 0; i < scores.size(); ++i) f.scores[i] = scores[i].score, f.shifts[i] = scores[i].shift;
      if (semantic && surface && config.surface_gating) {
        for (std::size_t i = 0; i < f.scores.size(); ++i) {
          const std::uint8_t l = map.labels.at<std::uint8_t>(map.descriptors.pixels[i]);
          const bool grass = l == static_cast<std::uint8_t>(MatchClass::kGrass);
          const bool paved = l == static_cast<std::uint8_t>(MatchClass::kRoad) || l == static_cast<std::uint8_t>(MatchClass::kGround);
          if ((*surface == Surface::kRoad && grass) || (*surface == Surface::kGrass && paved)) f.scores[i] = 0.0f;
        }
      }
      f.best = static_cast<std::size_t>(std::max_element(f.scores.begin(), f.scores.end()) - f.scores.begin());
      const cv::Point b = map.descriptors.pixels[f.best];
      f.prediction_map = map.grid.pixel_to_map({b.x + 0.5, b.y + 0.5});
      f.best_score = f.scores[f.best];
      f.heading_rad = scores[f.best].shift * 2.0 * M_PI / dcfg.num_lines;
      s.add("scoring", ms_since(t));
      t = Clock::now();
      (is_fast ? grid : paper)->step(f, frame.slam);
      s.add("tracker", ms_since(t));
      s.add("total", ms_since(t_frame));
      // The fast path must see what the pipeline sees.
      if (is_fast) {
        const FrameObservation pipeline = observe_frame(map, dataset.calibration(), frame, config, learned.get());
        mismatches += pipeline.scores != f.scores;
      }
    }
  }

  std::printf("bench_frame: %s, %d frames (every %zu-th) of %s, %d thread(s), %zu traversable pixels\n", method.c_str(), measured, step,
              dataset_dir.c_str(), threads, map.descriptors.size());
  std::printf("%-20s %12s %12s %8s\n", "stage (median ms)", "fast", "reference", "ratio");
  for (const char* stage : kStages) {
    const double a = median(fast.ms[stage]), b = median(ref.ms[stage]);
    std::printf("%-20s %12.2f %12.2f %7.1fx\n", stage, a, b, a > 0 ? b / a : 0.0);
  }
  std::printf("start-up: cold %.2f s, warm %.2f s (descriptors from the cache)\n", cold_ms / 1e3, warm_ms / 1e3);
  std::printf("fast path vs the pipeline's own observe_frame: %d of %d frames differ\n", mismatches, measured);
  return mismatches == 0 ? 0 : 1;
}
