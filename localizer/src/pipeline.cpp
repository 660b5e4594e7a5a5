#include "localizer/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <unistd.h>

namespace localizer {
namespace fs = std::filesystem;

const char* method_name(Method m) { return m == Method::kRange ? "range" : "range-semantic"; }

bool LocalizerConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) { if (why) *why = m; return false; };
  std::string sub;
  if (!descriptor.IsValid(&sub)) return fail("descriptor: " + sub);
  if (!score.IsValid(&sub)) return fail("score: " + sub);
  if (!particle_filter.IsValid(&sub)) return fail("particle_filter: " + sub);
  if (score.range_quantum_m != descriptor.range_quantum_m) return fail("score and descriptor range quanta differ");
  if (min_frames_for_prior < 2) return fail("min_frames_for_prior must be >= 2");
  if (!(ransac.iterations > 0 && ransac.inlier_threshold_m > 0.0 && ransac.min_inliers >= 2))
    return fail("ransac: iterations > 0, inlier_threshold_m > 0, min_inliers >= 2");
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// --- Map descriptors, cached next to the map ----------------------------------------------
std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
  return h;
}
std::uint64_t hash_mat(std::uint64_t h, const cv::Mat& m) {
  if (m.empty()) return fnv1a(h, "empty", 5);
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  const int dims[3] = {c.rows, c.cols, c.type()};
  h = fnv1a(h, dims, sizeof dims);
  return fnv1a(h, c.data, c.total() * c.elemSize());
}
template <typename T>
std::uint64_t hash_value(std::uint64_t h, const T& v) { return fnv1a(h, &v, sizeof v); }

constexpr char kCacheMagic[8] = {'U', 'G', 'V', 'D', 'E', 'S', 'C', '1'};

std::optional<MapDescriptors> read_cache(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  char magic[8];
  std::uint64_t n = 0;
  std::int32_t lines = 0;
  in.read(magic, 8).read(reinterpret_cast<char*>(&n), 8).read(reinterpret_cast<char*>(&lines), 4);
  if (!in || std::memcmp(magic, kCacheMagic, 8) != 0 || n > (1ull << 28)) return std::nullopt;
  MapDescriptors d;
  d.num_lines = lines;
  d.pixels.resize(n);
  d.range.resize(n * kDescriptorStride);
  d.label.resize(n * kDescriptorStride);
  in.read(reinterpret_cast<char*>(d.pixels.data()), static_cast<std::streamsize>(n * sizeof(cv::Point)));
  in.read(reinterpret_cast<char*>(d.range.data()), static_cast<std::streamsize>(d.range.size()));
  in.read(reinterpret_cast<char*>(d.label.data()), static_cast<std::streamsize>(d.label.size()));
  if (!in || in.peek() != EOF) return std::nullopt;  // truncated or foreign: recompute
  return d;
}

void write_cache(const fs::path& file, const MapDescriptors& d) {
  // Best effort (a read-only dataset simply has no cache); atomic by rename.
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  const fs::path tmp = file.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) return;
    const std::uint64_t n = d.pixels.size();
    const std::int32_t lines = d.num_lines;
    out.write(kCacheMagic, 8).write(reinterpret_cast<const char*>(&n), 8).write(reinterpret_cast<const char*>(&lines), 4);
    out.write(reinterpret_cast<const char*>(d.pixels.data()), static_cast<std::streamsize>(n * sizeof(cv::Point)));
    out.write(reinterpret_cast<const char*>(d.range.data()), static_cast<std::streamsize>(d.range.size()));
    out.write(reinterpret_cast<const char*>(d.label.data()), static_cast<std::streamsize>(d.label.size()));
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      return;
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) fs::remove(tmp, ec);
}

struct MapModel {
  cv::Mat ground;   // CV_8U, 255 = traversable (DEM ground region)
  cv::Mat labels;   // CV_8U MatchClass per pixel, empty for RANGE
  MapDescriptors descriptors;
  cv::Mat index_of_pixel;  // CV_32S, index into descriptors or -1
  std::vector<char> gated_out_on_road, gated_out_on_grass;  // per descriptor index
};

MapModel build_map(const Dataset& dataset, const LocalizerConfig& config, const DescriptorConfig& dcfg,
                   const SemanticSource* semantics, LocalizationResult& result) {
  const auto t0 = Clock::now();
  MapModel m;
  m.ground = dem_ground_region(dataset.aerial().dem_m, config.dem_ground);
  if (config.method == Method::kRangeSemantic) m.labels = correct_aerial_labels(semantics->aerial_labels(dataset), m.ground);
  const cv::Mat obstacles = 255 - m.ground;

  std::uint64_t key = 0xCBF29CE484222325ull;
  key = hash_mat(key, dataset.aerial().dem_m);
  key = hash_mat(key, m.labels);
  key = hash_value(key, dcfg.num_lines);
  key = hash_value(key, dcfg.max_range_m);
  key = hash_value(key, dcfg.resolution_m);
  key = hash_value(key, dcfg.range_quantum_m);
  key = hash_value(key, config.dem_ground.edge_step_m);
  key = hash_value(key, config.dem_ground.grow_step_m);
  key = hash_value(key, config.dem_ground.min_region_px);
  char name[64];
  std::snprintf(name, sizeof name, "descriptors-%016llx.bin", static_cast<unsigned long long>(key));
  const fs::path cache = dataset.dir() / "sensor" / "aerial" / ".ugvreg-cache" / name;

  std::optional<MapDescriptors> cached = config.use_descriptor_cache ? read_cache(cache) : std::nullopt;
  result.descriptors_from_cache = cached.has_value();
  m.descriptors = cached ? std::move(*cached) : compute_map_descriptors(obstacles, m.labels, m.ground, dcfg);
  if (!cached && config.use_descriptor_cache) write_cache(cache, m.descriptors);
  if (m.descriptors.pixels.empty()) throw DatasetError(dataset.dir() / "sensor/aerial/dem.tiff", "the DEM has no traversable ground");

  m.index_of_pixel = cv::Mat(m.ground.size(), CV_32S, cv::Scalar(-1));
  m.gated_out_on_road.assign(m.descriptors.size(), 0);
  m.gated_out_on_grass.assign(m.descriptors.size(), 0);
  for (std::size_t i = 0; i < m.descriptors.size(); ++i) {
    const cv::Point p = m.descriptors.pixels[i];
    m.index_of_pixel.at<int>(p) = static_cast<int>(i);
    if (!m.labels.empty()) {
      const std::uint8_t l = m.labels.at<std::uint8_t>(p);
      m.gated_out_on_road[i] = l == static_cast<std::uint8_t>(MatchClass::kGrass);
      m.gated_out_on_grass[i] = l == static_cast<std::uint8_t>(MatchClass::kRoad) || l == static_cast<std::uint8_t>(MatchClass::kGround);
    }
  }
  result.traversable_pixels = m.descriptors.size();
  result.seconds_descriptors = seconds_since(t0);
  return m;
}

// --- One frame's UGV descriptor -----------------------------------------------------------
struct UgvObservation {
  Descriptor descriptor;
  int obstacle_points = 0;
  int valid_labels = 0;
};

UgvObservation describe_scan(const Dataset& dataset, std::size_t frame, const LocalizerConfig& config,
                             const DescriptorConfig& dcfg, const SemanticSource* semantics) {
  const PointCloud cloud = dataset.load_scan(frame);
  const std::vector<int> obstacles = scan_obstacles(cloud.points, config.scan_obstacles);
  std::vector<std::uint8_t> obstacle_labels;
  if (config.method == Method::kRangeSemantic) {
    const std::vector<std::uint8_t> labels = semantics->point_labels(dataset, frame, cloud);
    obstacle_labels.reserve(obstacles.size());
    for (int i : obstacles) obstacle_labels.push_back(correct_label(labels[static_cast<std::size_t>(i)], true));
  }
  const int half = static_cast<int>(std::ceil(dcfg.max_range_m / dcfg.resolution_m)) + 2;
  const ScanGrid grid = rasterize_scan(cloud.points, obstacles, obstacle_labels, dcfg.resolution_m, half);
  UgvObservation obs;
  obs.descriptor = compute_descriptor(grid.obstacles, grid.labels, grid.center_px, dcfg);
  obs.obstacle_points = static_cast<int>(obstacles.size());
  for (int i = 0; i < obs.descriptor.num_lines; ++i) obs.valid_labels += obs.descriptor.label[static_cast<std::size_t>(i)] != kInvalidLabel;
  return obs;
}

Eigen::Vector2d xy(const StampedPose& p) { return p.T.translation().head<2>(); }
double yaw_of(const Eigen::Isometry3d& T) { return std::atan2(T.linear()(1, 0), T.linear()(0, 0)); }

Eigen::Isometry3d map_pose(const Similarity2& T_map_slam, const StampedPose& slam) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const double yaw = T_map_slam.yaw_rad() + yaw_of(slam.T);
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().head<2>() = T_map_slam(xy(slam));
  return T;
}

Eigen::Isometry3d pose_at(const Eigen::Vector2d& p_map, double yaw_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation().head<2>() = p_map;
  return T;
}

}  // namespace

LocalizationResult localize(const Dataset& dataset, const LocalizerConfig& config, const SemanticSource* semantics,
                            const LocalizeOptions& options) {
  const auto t_start = Clock::now();
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("localizer config: " + why);
  if (config.method == Method::kRangeSemantic && semantics == nullptr)
    throw std::invalid_argument("the range-semantic method needs a semantic source");
  const MapGrid& grid = dataset.aerial().grid;
  DescriptorConfig dcfg = config.descriptor;
  dcfg.resolution_m = grid.resolution_m;
  ScoreConfig scfg = config.score;
  scfg.use_semantics = config.method == Method::kRangeSemantic;

  LocalizationResult result;
  const MapModel map = build_map(dataset, config, dcfg, semantics, result);
  const double res = grid.resolution_m;
  auto to_px = [&grid](const Eigen::Vector2d& p_map) { return grid.map_to_pixel(p_map); };
  auto pixel_centre_map = [&grid](const cv::Point& p) { return grid.pixel_to_map({p.x + 0.5, p.y + 0.5}); };

  ParticleFilter filter(config.particle_filter, options.seed);
  filter.init_uniform(map.descriptors.pixels);
  std::vector<Eigen::Vector2d> slam_xy, predictions;
  const std::size_t n = dataset.frames().size();
  for (std::size_t k = 0; k < n; ++k) {
    const auto t_frame = Clock::now();
    FrameResult fr;
    fr.index = dataset.frames()[k].index;
    fr.t_s = dataset.frames()[k].t_s;

    // §III-A: the UGV descriptor and S(p) for every traversable pixel, maximised over heading.
    const UgvObservation obs = describe_scan(dataset, k, config, dcfg, semantics);
    fr.obstacle_points = obs.obstacle_points;
    fr.valid_labels = obs.valid_labels;
    const auto t_score = Clock::now();
    std::vector<PixelScore> scores = score_map(map.descriptors, obs.descriptor, scfg);
    if (scfg.use_semantics && config.surface_gating) {  // §IV-B surface type
      fr.surface = semantics->surface(dataset, k);
      if (fr.surface) {
        const std::vector<char>& gated = *fr.surface == Surface::kRoad ? map.gated_out_on_road : map.gated_out_on_grass;
        for (std::size_t i = 0; i < scores.size(); ++i) {
          if (gated[i]) scores[i].score = 0.0f;
        }
      }
    }
    fr.seconds_scoring = seconds_since(t_score);
    std::size_t best = 0;
    for (std::size_t i = 1; i < scores.size(); ++i) {
      if (scores[i].score > scores[best].score) best = i;
    }
    fr.prediction_map = pixel_centre_map(map.descriptors.pixels[best]);
    fr.best_score = scores[best].score;
    fr.heading_rad = scores[best].shift * 2.0 * M_PI / dcfg.num_lines;
    if (std::find(options.score_map_frames.begin(), options.score_map_frames.end(), fr.index) != options.score_map_frames.end()) {
      cv::Mat s(map.ground.size(), CV_32F, cv::Scalar(0));
      for (std::size_t i = 0; i < scores.size(); ++i) s.at<float>(map.descriptors.pixels[i]) = scores[i].score;
      result.score_maps[fr.index] = s;
    }

    // §III-B: the prior from RANSAC + Procrustes over the previous predictions.
    std::optional<Gaussian2> prior;
    double yaw = fr.heading_rad;  // before a prior: the best shift's heading
    Eigen::Vector2d displacement_px = Eigen::Vector2d::Zero();
    const Eigen::Vector2d slam_now = xy(dataset.slam()[k]);
    if (static_cast<int>(predictions.size()) >= config.min_frames_for_prior) {
      const RansacResult fit = ransac_align(slam_xy, predictions, config.ransac, options.seed ^ (0x9E37ull * (k + 1)));
      if (fit.converged) {
        fr.has_prior = true;
        fr.prior_inliers = static_cast<int>(fit.inliers.size());
        fr.prior_map = fit.T_dst_src(slam_now);
        const Eigen::Matrix2d J = Eigen::Vector2d(1.0 / res, -1.0 / res).asDiagonal();  // map -> pixel axes
        prior = Gaussian2{to_px(fr.prior_map), J * fit.residual_covariance * J.transpose()};
        yaw = fit.T_dst_src.yaw_rad() + yaw_of(dataset.slam()[k].T);
        // The robot's displacement since the last frame under the current fit.
        displacement_px = to_px(fr.prior_map) - to_px(fit.T_dst_src(slam_xy.back()));
      }
    }
    slam_xy.push_back(slam_now);
    predictions.push_back(fr.prediction_map);

    // §III-C: particle filter.
    filter.predict(displacement_px);
    const cv::Mat& index = map.index_of_pixel;
    filter.update(
        [&](const Eigen::Vector2d& y) {
          const int c = static_cast<int>(std::floor(y.x())), r = static_cast<int>(std::floor(y.y()));
          if (c < 0 || r < 0 || c >= index.cols || r >= index.rows) return 0.0;
          const int i = index.at<int>(r, c);
          return i < 0 ? 0.0 : static_cast<double>(scores[static_cast<std::size_t>(i)].score);
        },
        prior);
    const Eigen::Vector2d est_px = filter.estimate();
    fr.estimate_map = grid.pixel_to_map(est_px);
    fr.spread_m = filter.spread_px() * res;
    result.online.push_back({fr.t_s, pose_at(fr.estimate_map, yaw)});
    fr.seconds_frame = seconds_since(t_frame);
    result.frames.push_back(fr);
    if (options.progress) options.progress(k + 1, n);
  }
  // FULL: one fit on all correspondences of the finished mission, applied to the whole SLAM trajectory.
  const RansacResult full = ransac_align(slam_xy, predictions, config.ransac, options.seed ^ 0xF0110ull);
  result.full_inliers = full.converged ? static_cast<int>(full.inliers.size()) : 0;
  if (full.converged) {
    for (std::size_t k = 0; k < n; ++k) result.full.push_back({dataset.slam()[k].t_s, map_pose(full.T_dst_src, dataset.slam()[k])});
  }
  result.seconds_total = seconds_since(t_start);
  return result;
}

}  // namespace localizer
