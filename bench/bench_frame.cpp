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
#include <malloc.h>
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

const char* const kStages[] = {"read scan + image", "obstacle points", "camera labels", "descriptor", "scoring", "tracker", "total",
                               "tracker, no window"};

}  // namespace

int main(int argc, char** argv) {
  // The per-frame path allocates and frees ~20 MB of image temporaries (segmentation features):
  // with glibc's defaults each is a fresh mmap whose pages fault in again, which cost more than
  // the arithmetic (docs/BENCHMARKS.md). Keep such blocks on the heap and the heap untrimmed.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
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
  LocalizerConfig whole_config = grid_config;  // the grid tracker never keeping only its window
  whole_config.grid.window_mass = 1.0;
  const std::unique_ptr<Tracker> grid = make_tracker(map, grid_config, 1), paper = make_tracker(map, paper_config, 1),
                                 whole = make_tracker(map, whole_config, 1);

  Stages fast, ref;
  const std::size_t n = dataset.frames().size();
  const std::size_t first = std::min<std::size_t>(n - 1, 5);  // past the first fix
  int mismatches = 0, measured = 0;
  for (std::size_t k = 0; k < n && measured < frames; ++k) {
    // Both trackers see every frame (their state depends on it); frames from `first` on are timed.
    const bool timed = k >= first;
    auto t = Clock::now();
    const SensorFrame frame = dataset.load_frame(k);
    const double read_ms = ms_since(t);
    if (!frame.scan) continue;
    // Fast: what Localizer::process runs, the observation asking only for the tracker's region.
    t = Clock::now();
    const std::vector<int> obstacles = scan_obstacles(frame.scan->points, config.scan_obstacles);
    const double obstacles_ms = ms_since(t);
    t = Clock::now();
    const FrameObservation f = observe_frame(map, dataset.calibration(), frame, config, learned.get());
    const double observe_ms = ms_since(t);
    t = Clock::now();
    grid->step(f, frame.slam);
    const double tracker_ms = ms_since(t);
    t = Clock::now();
    whole->step(f, frame.slam);
    const double whole_ms = ms_since(t);
    // Camera labels alone (the observation above includes them).
    double labels_ms = 0.0;
    if (semantic) {
      t = Clock::now();
      (void)learned->frame_labels(frame, dataset.calibration(), obstacles);
      labels_ms = ms_since(t);
    }
    if (timed) {
      fast.add("read scan + image", read_ms);
      fast.add("obstacle points", obstacles_ms);
      fast.add("camera labels", labels_ms);
      fast.add("descriptor", std::max(0.0, observe_ms - obstacles_ms - labels_ms - 1e3 * f.seconds_scoring));
      fast.add("scoring", 1e3 * f.seconds_scoring);
      fast.add("tracker", tracker_ms);
      fast.add("tracker, no window", whole_ms);
      fast.add("total", read_ms + observe_ms + tracker_ms);
    }

    // Reference: the path before the fast paths.
    const auto t_ref = Clock::now();
    t = Clock::now();
    const std::vector<int> ref_obstacles = scan_obstacles(frame.scan->points, config.scan_obstacles);
    const double ref_obstacles_ms = ms_since(t);
    std::vector<std::uint8_t> obstacle_labels;
    std::optional<Surface> surface;
    t = Clock::now();
    if (semantic) {
      const cv::Mat image_labels = frame.image.empty() ? cv::Mat() : segmenter_to_match(reference->segment(frame.image));
      const std::vector<std::uint8_t> all = project_labels(dataset.calibration(), *frame.scan, image_labels);
      for (int i : ref_obstacles) obstacle_labels.push_back(correct_label(all[static_cast<std::size_t>(i)], true));
      if (!image_labels.empty()) surface = surface_from_labels(image_labels);
    }
    const double ref_labels_ms = ms_since(t);
    t = Clock::now();
    ScanGrid grid_scan = rasterize_scan(frame.scan->points, ref_obstacles, obstacle_labels, dcfg.resolution_m, half);
    if (semantic) label_crowns(grid_scan, lidar_z, config.canopy);
    const Descriptor ugv = compute_descriptor(grid_scan.obstacles, grid_scan.labels, grid_scan.center_px, dcfg);
    const double ref_descriptor_ms = ms_since(t);
    t = Clock::now();
    const std::vector<PixelScore> scores = score_map(map.descriptors, ugv, scfg);
    FrameObservation r;
    r.index = frame.index;
    r.t_s = frame.t_s;
    r.scores.resize(scores.size());
    r.shifts.resize(scores.size());
    for (std::size_t i = 0; i < scores.size(); ++i) r.scores[i] = scores[i].score, r.shifts[i] = scores[i].shift;
    if (semantic && surface && config.surface_gating) {
      const std::vector<std::uint8_t>& kept = *surface == Surface::kRoad ? map.kept_on_road : map.kept_on_grass;
      for (std::size_t i = 0; i < r.scores.size(); ++i)
        if (!kept[i]) r.scores[i] = 0.0f;
    }
    r.best = static_cast<std::size_t>(std::max_element(r.scores.begin(), r.scores.end()) - r.scores.begin());
    const cv::Point b = map.descriptors.pixels[r.best];
    r.prediction_map = map.grid.pixel_to_map({b.x + 0.5, b.y + 0.5});
    r.best_score = r.scores[r.best];
    r.heading_rad = scores[r.best].shift * 2.0 * M_PI / dcfg.num_lines;
    const double ref_scoring_ms = ms_since(t);
    t = Clock::now();
    paper->step(r, frame.slam);
    const double ref_tracker_ms = ms_since(t);
    if (timed) {
      ref.add("read scan + image", read_ms);
      ref.add("obstacle points", ref_obstacles_ms);
      ref.add("camera labels", ref_labels_ms);
      ref.add("descriptor", ref_descriptor_ms);
      ref.add("scoring", ref_scoring_ms);
      ref.add("tracker", ref_tracker_ms);
      ref.add("total", read_ms + ms_since(t_ref));
      ++measured;
    }
    // The fast observation must agree with the reference's where it was computed.
    mismatches += f.best != r.best || f.best_score != r.best_score || f.heading_rad != r.heading_rad;
  }

  std::printf("bench_frame: %s, %d frames (from frame %zu) of %s, %d thread(s), %zu traversable pixels\n", method.c_str(), measured, first,
              dataset_dir.c_str(), threads, map.descriptors.size());
  std::printf("%-20s %12s %12s %8s\n", "stage (median ms)", "fast", "reference", "ratio");
  for (const char* stage : kStages) {
    const double a = median(fast.ms[stage]), b = median(ref.ms[stage]);
    std::printf("%-20s %12.2f %12.2f %7.1fx\n", stage, a, b, a > 0 ? b / a : 0.0);
  }
  std::printf("start-up: cold %.2f s, warm %.2f s (descriptors from the cache)\n", cold_ms / 1e3, warm_ms / 1e3);
  std::printf("best pixel, score or heading of the fast path differing from the reference's: %d frames\n", mismatches);
  return mismatches == 0 ? 0 : 1;
}
