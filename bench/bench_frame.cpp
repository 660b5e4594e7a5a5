// The whole per-frame path of the localizer, stage by stage, on a generated dataset (issue 15):
// read scan and image, obstacle points, camera labels, descriptor (rasterise, crowns,
// lines), scoring (S where the grid tracker asks for it, surface gating), tracker update: what
// Localizer::process runs. Beside it, in the same run, the reference: the path as it was before
// the fast paths (both files read, the obstacle rule on OpenCV's Subdiv2D, the camera image
// segmented whole by OpenCV's RTrees, every point projected, S over every traversable pixel; the
// paper's particle filter), so the ratio holds on any machine. One thread: stages in process CPU
// time (a shared machine's other programs do not count); more: wall time. Start-up (map side)
// is timed once, warm (descriptors from the cache) and cold. It also prints how far the two
// obstacle rules disagree, and checks that the fast path's S equals, wherever it scored, the
// same frame's S scored everywhere (exit 1 otherwise).
//
//   build/bench/bench_frame --dataset D [--models M] [--method range|range-semantic]
//                           [--frames 40] [--threads 1]
//   (taskset -c 0 for one core; results in docs/BENCHMARKS.md)
// A paper-site dataset and models: `ugvreg simulate --scenario scenarios/paper-site.yaml --out D`,
// `ugvreg export-training --out T && ugvreg train-segmenter --data T --out M`.
#include <malloc.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iterator>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "localizer/learned_semantics.hpp"
#include "localizer/localizer.hpp"
#include "localizer/obstacles.hpp"
#include "localizer/scorer.hpp"

using namespace localizer;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

// On one thread the stages are timed in process CPU time: the machine may be shared, and a
// preempted stage would count other programs' time. With more threads, wall time.
bool g_cpu_clock = true;
double now_ms() {
  if (!g_cpu_clock)
    return std::chrono::duration<double, std::milli>(Clock::now().time_since_epoch()).count();
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}
struct Mark {
  double ms = now_ms();
};
double ms_since(const Mark& t0) { return now_ms() - t0.ms; }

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
    cv::resize(bgr, small,
               cv::Size(static_cast<int>(std::lround(bgr.cols * scale)),
                        static_cast<int>(std::lround(bgr.rows * scale))),
               0, 0, cv::INTER_AREA);
    cv::Mat predicted, labels, out;
    forest->predict(pixel_features(small, SegmentationDomain::kGround), predicted);
    predicted.convertTo(labels, CV_8U);
    cv::resize(mode_filter(labels.reshape(1, small.rows), window), out, bgr.size(), 0, 0,
               cv::INTER_NEAREST);
    return out;
  }
};

// The scan obstacle rule as it was: OpenCV's Subdiv2D triangulation of the cells, whose
// diagonal of a cocircular lattice square depends on the insertion order (obstacles.cpp before
// issue 15 used this; it now uses the Delaunay graph, delaunay.hpp).
std::vector<int> subdiv2d_obstacles(const std::vector<Eigen::Vector3f>& points_lidar,
                                    const ScanObstacleConfig& config) {
  // 1. Round xy to the cell size; keep the highest point per cell.
  struct Cell {
    float h;
    std::vector<int> members;
  };
  std::unordered_map<std::int64_t, int> cell_of_key;
  std::vector<Cell> cells;
  std::vector<cv::Point2f> cell_xy;
  const double r2_max = config.max_range_m * config.max_range_m,
               r2_min = config.min_range_m * config.min_range_m;
  for (std::size_t i = 0; i < points_lidar.size(); ++i) {
    const Eigen::Vector3f& p = points_lidar[i];
    const double r2 = double(p.x()) * p.x() + double(p.y()) * p.y();
    if (!p.allFinite() || r2 > r2_max || r2 < r2_min) continue;
    const auto ix = static_cast<std::int64_t>(std::lround(p.x() / config.cell_m));
    const auto iy = static_cast<std::int64_t>(std::lround(p.y() / config.cell_m));
    const std::int64_t key = static_cast<std::int64_t>(
        (static_cast<std::uint64_t>(ix) << 32) ^ (static_cast<std::uint64_t>(iy) & 0xffffffffu));
    auto [it, inserted] = cell_of_key.emplace(key, static_cast<int>(cells.size()));
    if (inserted) {
      cells.push_back({p.z(), {}});
      cell_xy.emplace_back(static_cast<float>(ix * config.cell_m),
                           static_cast<float>(iy * config.cell_m));
    }
    Cell& cell = cells[static_cast<std::size_t>(it->second)];
    cell.h = std::max(cell.h, p.z());
    cell.members.push_back(static_cast<int>(i));
  }
  if (cells.size() < 3) return {};

  // 2. Delaunay triangulation of the unique cells in the xy plane.
  const float extent = static_cast<float>(config.max_range_m + 1.0);
  cv::Subdiv2D subdiv(cv::Rect2f(-extent, -extent, 2 * extent, 2 * extent));
  std::vector<int> vertex_to_cell;
  for (std::size_t k = 0; k < cell_xy.size(); ++k) {
    const int vertex = subdiv.insert(cell_xy[k]);
    if (vertex >= static_cast<int>(vertex_to_cell.size()))
      vertex_to_cell.resize(static_cast<std::size_t>(vertex) + 1, -1);
    vertex_to_cell[static_cast<std::size_t>(vertex)] = static_cast<int>(k);
  }
  // 3. An edge (i, j) makes the higher end an obstacle when the step exceeds step_m.
  std::vector<char> is_obstacle(cells.size(), 0);
  std::vector<int> edge_ids;
  std::vector<cv::Vec4f> edge_list;
  subdiv.getEdgeList(edge_list);
  for (int e = 0; e < static_cast<int>(edge_list.size()); ++e) {
    const int edge = 4 * (e + 1);  // Subdiv2D's first 4 edges are the virtual outer ones
    cv::Point2f a, b;
    const int va = subdiv.edgeOrg(edge, &a), vb = subdiv.edgeDst(edge, &b);
    if (va < 4 || vb < 4 || va >= static_cast<int>(vertex_to_cell.size()) ||
        vb >= static_cast<int>(vertex_to_cell.size()))
      continue;  // an edge to the bounding triangle
    const int ca = vertex_to_cell[static_cast<std::size_t>(va)],
              cb = vertex_to_cell[static_cast<std::size_t>(vb)];
    if (ca < 0 || cb < 0) continue;
    const float ha = cells[static_cast<std::size_t>(ca)].h,
                hb = cells[static_cast<std::size_t>(cb)].h;
    if (ha - hb > config.step_m) is_obstacle[static_cast<std::size_t>(ca)] = 1;
    if (hb - ha > config.step_m) is_obstacle[static_cast<std::size_t>(cb)] = 1;
  }
  std::vector<int> obstacles;
  for (std::size_t k = 0; k < cells.size(); ++k) {
    if (is_obstacle[k])
      obstacles.insert(obstacles.end(), cells[k].members.begin(), cells[k].members.end());
  }
  std::sort(obstacles.begin(), obstacles.end());
  return obstacles;
}

struct Stages {
  std::map<std::string, std::vector<double>> ms;
  void add(const std::string& stage, double v) { ms[stage].push_back(v); }
};

const char* const kStages[] = {
    "read scan + image", "obstacle points", "camera labels", "descriptor",
    "scoring",           "tracker",         "total",         "tracker, no window"};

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
    if (k == "--dataset")
      dataset_dir = v;
    else if (k == "--models")
      models = v;
    else if (k == "--method")
      method = v;
    else if (k == "--frames")
      frames = std::atoi(v.c_str());
    else if (k == "--threads")
      threads = std::atoi(v.c_str());
    else {
      std::fprintf(stderr, "bench_frame: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const bool semantic = method == "range-semantic";
  if (dataset_dir.empty() || (semantic && models.empty()) || frames < 1 || threads < 1) {
    std::fprintf(stderr,
                 "usage: bench_frame --dataset D [--models M] [--method range|range-semantic] "
                 "[--frames N] [--threads T]\n");
    return 2;
  }
  g_cpu_clock = threads == 1;
  tbb::global_control parallelism(tbb::global_control::max_allowed_parallelism,
                                  static_cast<std::size_t>(threads));
  cv::setNumThreads(threads);

  const Dataset dataset = Dataset::open(dataset_dir);
  std::unique_ptr<LearnedSemantics> learned = semantic ? LearnedSemantics::load(models) : nullptr;
  std::unique_ptr<ReferenceSegmenter> reference =
      semantic ? std::make_unique<ReferenceSegmenter>(models / "ground.yml") : nullptr;
  LocalizerConfig config;
  config.method = semantic ? Method::kRangeSemantic : Method::kRange;
  const fs::path cache =
      fs::temp_directory_path() / ("ugvreg_bench_frame_" + std::to_string(::getpid()));
  config.descriptor_cache_dir = cache;

  // Start-up: cold (descriptors computed and cached), then warm (from the cache).
  Mark t0;
  {
    const MapModel cold =
        build_map_model(dataset.aerial(), dataset.calibration(), config, learned.get());
  }
  const double cold_ms = ms_since(t0);
  t0 = Mark{};
  const MapModel map =
      build_map_model(dataset.aerial(), dataset.calibration(), config, learned.get());
  const double warm_ms = ms_since(t0);
  fs::remove_all(cache);

  const DescriptorConfig& dcfg = config.descriptor;
  const double resolution_m = map.grid.resolution_m;
  ScoreConfig scfg = config.score;
  scfg.use_semantics = semantic;
  const double lidar_z = dataset.calibration().T_base_lidar.translation().z();
  const int half = static_cast<int>(std::ceil(dcfg.max_range_m / resolution_m)) + 2;

  LocalizerConfig grid_config = config, paper_config = config;
  grid_config.tracker = TrackerKind::kGrid;
  paper_config.tracker = TrackerKind::kPaper;
  LocalizerConfig whole_config = grid_config;  // the grid tracker never keeping only its window
  whole_config.grid.window_mass = 1.0;
  const std::unique_ptr<Tracker> grid = make_tracker(map, grid_config, 1),
                                 paper = make_tracker(map, paper_config, 1),
                                 whole = make_tracker(map, whole_config, 1);

  Stages fast, ref;
  const std::size_t n = dataset.frames().size();
  const std::size_t first = std::min<std::size_t>(n - 1, 5);  // past the first fix
  int mismatches = 0, measured = 0, partial_frames = 0, best_moved = 0;
  std::size_t obstacle_points = 0, obstacle_disagreements = 0;
  for (std::size_t k = 0; k < n && measured < frames; ++k) {
    // Both trackers see every frame (their state depends on it); frames from `first` on are timed.
    const bool timed = k >= first;
    Mark t;
    const SensorFrame frame = dataset.load_frame(k, semantic);  // RANGE reads no image
    const double read_ms = ms_since(t);
    t = Mark{};
    const SensorFrame ref_frame = dataset.load_frame(k);
    const double ref_read_ms = ms_since(t);
    if (!frame.scan) continue;
    // Fast: what Localizer::process runs, the observation asking only for the tracker's region.
    t = Mark{};
    const std::vector<int> obstacles = scan_obstacles(frame.scan->points, config.scan_obstacles);
    const double obstacles_ms = ms_since(t);
    t = Mark{};
    const std::vector<std::uint32_t>* wanted = grid->wanted_pixels();
    const FrameObservation f =
        observe_frame(map, dataset.calibration(), frame, config, learned.get(), wanted);
    const double observe_ms = ms_since(t);
    t = Mark{};
    grid->step(f, frame.slam);
    const double tracker_ms = ms_since(t);
    // Camera labels and the descriptor alone (the observation above includes them); scoring is
    // what remains of the observation.
    double labels_ms = 0.0;
    std::vector<std::uint8_t> fast_labels;
    if (semantic) {
      t = Mark{};
      for (std::uint8_t l : learned->frame_labels(frame, dataset.calibration(), obstacles).points)
        fast_labels.push_back(correct_label(l, true));
      labels_ms = ms_since(t);
    }
    t = Mark{};
    {
      ScanGrid g = rasterize_scan(frame.scan->points, obstacles, fast_labels, resolution_m, half);
      if (semantic) label_crowns(g, lidar_z, config.canopy);
      (void)compute_descriptor(g.obstacles, g.labels, g.center_px, resolution_m, dcfg);
    }
    const double descriptor_ms = ms_since(t);
    if (timed) {
      fast.add("read scan + image", read_ms);
      fast.add("obstacle points", obstacles_ms);
      fast.add("camera labels", labels_ms);
      fast.add("descriptor", descriptor_ms);
      fast.add("scoring", std::max(0.0, observe_ms - obstacles_ms - labels_ms - descriptor_ms));
      fast.add("tracker", tracker_ms);
      fast.add("total", read_ms + observe_ms + tracker_ms);
      partial_frames += wanted != nullptr;
    }

    // Reference: the path before the fast paths.
    const Mark t_ref;
    t = Mark{};
    const std::vector<int> ref_obstacles =
        subdiv2d_obstacles(ref_frame.scan->points, config.scan_obstacles);
    const double ref_obstacles_ms = ms_since(t);
    {  // how far the two obstacle rules disagree: points in one set only
      std::vector<int> only;
      std::set_symmetric_difference(obstacles.begin(), obstacles.end(), ref_obstacles.begin(),
                                    ref_obstacles.end(), std::back_inserter(only));
      if (timed) obstacle_points += obstacles.size(), obstacle_disagreements += only.size();
    }
    std::vector<std::uint8_t> obstacle_labels;
    std::optional<Surface> surface;
    t = Mark{};
    if (semantic) {
      const cv::Mat image_labels = ref_frame.image.empty()
                                       ? cv::Mat()
                                       : segmenter_to_match(reference->segment(ref_frame.image));
      const std::vector<std::uint8_t> all =
          project_labels(dataset.calibration(), *ref_frame.scan, image_labels);
      for (int i : ref_obstacles)
        obstacle_labels.push_back(correct_label(all[static_cast<std::size_t>(i)], true));
      if (!image_labels.empty()) surface = surface_from_labels(image_labels);
    }
    const double ref_labels_ms = ms_since(t);
    t = Mark{};
    ScanGrid grid_scan =
        rasterize_scan(ref_frame.scan->points, ref_obstacles, obstacle_labels, resolution_m, half);
    if (semantic) label_crowns(grid_scan, lidar_z, config.canopy);
    const Descriptor ugv = compute_descriptor(grid_scan.obstacles, grid_scan.labels,
                                              grid_scan.center_px, resolution_m, dcfg);
    const double ref_descriptor_ms = ms_since(t);
    t = Mark{};
    const std::vector<PixelScore> scores = score_map(map.descriptors, ugv, scfg);
    FrameObservation r;
    r.index = frame.index;
    r.t_s = frame.t_s;
    r.scores.resize(scores.size());
    r.shifts.resize(scores.size());
    for (std::size_t i = 0; i < scores.size(); ++i)
      r.scores[i] = scores[i].score, r.shifts[i] = scores[i].shift;
    if (semantic && surface && config.surface_gating) {
      const std::vector<std::uint8_t>& kept =
          *surface == Surface::kRoad ? map.kept_on_road : map.kept_on_grass;
      for (std::size_t i = 0; i < r.scores.size(); ++i)
        if (!kept[i]) r.scores[i] = 0.0f;
    }
    r.best = static_cast<std::size_t>(std::max_element(r.scores.begin(), r.scores.end()) -
                                      r.scores.begin());
    const cv::Point b = map.descriptors.pixels[r.best];
    r.prediction_map = map.grid.pixel_to_map({b.x + 0.5, b.y + 0.5});
    r.best_score = r.scores[r.best];
    r.heading_rad = scores[r.best].shift * 2.0 * M_PI / dcfg.num_lines;
    const double ref_scoring_ms = ms_since(t);
    t = Mark{};
    paper->step(r, frame.slam);
    const double ref_tracker_ms = ms_since(t);
    // The grid tracker on the whole map (never keeping only its window), not part of either path.
    t = Mark{};
    whole->step(r, frame.slam);
    const double whole_ms = ms_since(t);
    if (timed) {
      fast.add("tracker, no window", whole_ms);
      ref.add("read scan + image", ref_read_ms);
      ref.add("obstacle points", ref_obstacles_ms);
      ref.add("camera labels", ref_labels_ms);
      ref.add("descriptor", ref_descriptor_ms);
      ref.add("scoring", ref_scoring_ms);
      ref.add("tracker", ref_tracker_ms);
      ref.add("total", ref_read_ms + ms_since(t_ref) - whole_ms);
      ++measured;
    }
    // The fast observation scored everywhere (untimed): where the fast path scored, the same S.
    const FrameObservation everywhere =
        observe_frame(map, dataset.calibration(), frame, config, learned.get(), nullptr);
    for (std::size_t i = 0; i < f.scores.size(); ++i)
      if (f.scores[i] != kNotScored &&
          (f.scores[i] != everywhere.scores[i] || f.shifts[i] != everywhere.shifts[i])) {
        ++mismatches;
        break;
      }
    if (timed) best_moved += everywhere.best != r.best;
  }

  std::printf(
      "bench_frame: %s, %d frames (from frame %zu) of %s, %d thread(s), %zu traversable pixels, %s "
      "time\n",
      method.c_str(), measured, first, dataset_dir.c_str(), threads, map.descriptors.size(),
      g_cpu_clock ? "CPU" : "wall");
  std::printf("%-20s %12s %12s %8s\n", "stage (median ms)", "fast", "reference", "ratio");
  for (const char* stage : kStages) {
    const double a = median(fast.ms[stage]), b = median(ref.ms[stage]);
    std::printf("%-20s %12.2f %12.2f %7.1fx\n", stage, a, b, a > 0 ? b / a : 0.0);
  }
  std::printf("start-up: cold %.2f s, warm %.2f s (descriptors from the cache)\n", cold_ms / 1e3,
              warm_ms / 1e3);
  std::printf("frames scoring only the tracker's window and the coarse lattice: %d of %d\n",
              partial_frames, measured);
  std::printf(
      "obstacle points of one rule only (Delaunay graph vs Subdiv2D): %zu of %zu (%.3f %%)\n",
      obstacle_disagreements, obstacle_points,
      obstacle_points > 0 ? 100.0 * static_cast<double>(obstacle_disagreements) /
                                static_cast<double>(obstacle_points)
                          : 0.0);
  std::printf(
      "frames whose best pixel moved with the obstacle rule (fast path scored everywhere vs "
      "reference): %d of %d\n",
      best_moved, measured);
  std::printf(
      "frames whose fast S differs from S scored everywhere where the fast path scored: %d\n",
      mismatches);
  return mismatches == 0 ? 0 : 1;
}
