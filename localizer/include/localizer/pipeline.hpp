#pragma once
// The localizer's stages (paper §III): the map side once per map (build_map_model), then per
// frame the UGV descriptor, the heading-searched score map S and the independent prediction
// x̂_t (observe_frame), then a tracker turns observations and SLAM poses into estimates with
// their uncertainty and a status. Two trackers: the paper's (RANSAC+Procrustes prior x̃_t and
// the particle filter's x̄_t, §III-B/C) and the grid tracker (grid_tracker.hpp), the default. At
// the end of a mission one fit maps the whole SLAM trajectory ("FULL" variants).
// localizer.hpp wraps these stages into the streaming Localizer a robot runs; observe() and
// track() run the same stages over a whole dataset (cheap seed repeats).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "localizer/alignment.hpp"
#include "localizer/dataset.hpp"
#include "localizer/descriptor.hpp"
#include "localizer/grid_tracker.hpp"
#include "localizer/obstacles.hpp"
#include "localizer/particle_filter.hpp"
#include "localizer/scorer.hpp"
#include "localizer/semantics.hpp"

namespace localizer {

enum class Method { kRange, kRangeSemantic };
enum class TrackerKind {
  kGrid,
  kPaper
};  // grid_tracker.hpp; the paper's RANSAC prior + particle filter

// Every setting of the localizer, each in one place; every one can be set from a scenario file
// (docs/SCENARIOS.md) except descriptor_cache_dir, which the tools set. The map's resolution is
// not a setting: it is the map's (MapGrid::resolution_m). Checked once, where it enters
// (build_map_model, make_tracker and so the Localizer), by IsValid: every sub-config's own
// IsValid and the rules between them; the per-frame stages take it as valid.
struct LocalizerConfig {
  Method method = Method::kRangeSemantic;
  // Descriptors and scoring (§III-A). The scorer converts its thresholds with the descriptors'
  // range quantum (descriptor.range_quantum_m).
  DescriptorConfig descriptor;
  ScoreConfig score;           // score.use_semantics is set from `method` per frame (observe_frame)
  bool surface_gating = true;  // zero S on the other surface type (road vs grass), semantic only
  // Semantic only: map tree crowns the LiDAR passes under (semantics.hpp); crown_base_m below
  // the LiDAR's height (e.g. 0) turns it off. The LiDAR's height comes from the calibration's
  // T_base_lidar, the base frame's origin being on the ground.
  CanopyConfig canopy;
  // Obstacles (§IV-B). dem_ground's region is also the one the semantic source refines its
  // labels with (SemanticSource::aerial_labels).
  DemGroundConfig dem_ground;
  ScanObstacleConfig scan_obstacles;
  // Semantic only: correct_aerial_labels' halo (semantics.hpp), in map pixels.
  double label_halo_px = 4.0;
  // Prior (§III-B) and particle filter (§III-C).
  RansacConfig ransac;
  int min_frames_for_prior = 3;  // RANSAC runs once this many predictions exist
  ParticleFilterConfig particle_filter;
  TrackerKind tracker = TrackerKind::kGrid;
  GridTrackerConfig grid;
  // Decision (the paper is silent): when the particles' estimate lies farther than this many
  // standard deviations of σ²Σ (plus λ) from the prior x̃_t — a wrong early fit that later
  // predictions have overruled — the particles are redrawn from the prior.
  double relocalize_sigmas = 4.0;
  // Map descriptors are cached in this folder, never in the dataset: one file per map, named
  // by a hash of what the descriptors are computed from (ground region, labels, visibility,
  // descriptor settings), so a cache serves any number of datasets and settings. A file that
  // fails its checks (descriptor.hpp; pixels not those of this map) is recomputed and replaced.
  // Empty: no cache (tools default to $XDG_CACHE_HOME/ugvreg, docs/DATASET.md).
  std::filesystem::path descriptor_cache_dir;

  bool IsValid(std::string* why) const;
};

// What one frame's observation gives, independent of the random seed (§III-A): the UGV
// descriptor's score S(p) over every traversable pixel and the independent prediction x̂_t.
struct FrameObservation {
  int index = 0;
  double t_s = 0.0;
  bool has_scan = true;                  // false: no scan this frame (nothing below is set)
  std::vector<float> scores;             // S per MapModel::descriptors pixel, after surface gating;
                                         // kNotScored (scorer.hpp) where the tracker did not ask
  std::vector<std::uint8_t> shifts;      // the best heading shift per pixel (scorer.hpp)
  std::size_t best = 0;                  // argmax of the scores (ties: lowest index)
  Eigen::Vector2d prediction_map{0, 0};  // x̂_t: centre of the best pixel, map metres
  float best_score = 0.0f;
  double heading_rad = 0.0;  // from the best shift at x̂_t
  int obstacle_points = 0;
  int valid_labels = 0;  // v of the UGV descriptor
  std::optional<Surface> surface;
  double seconds_scoring = 0.0;
  double seconds_frame = 0.0;
};

// The aerial side, computed once per map (and cached on disk).
struct MapModel {
  MapGrid grid;
  cv::Mat ground;  // CV_8U, 255 = traversable (DEM ground region)
  cv::Mat labels;  // CV_8U MatchClass per pixel after the corrections; empty for RANGE
  MapDescriptors descriptors;
  cv::Mat index_of_pixel;  // CV_32S, index into descriptors or -1
  // Semantic only: per descriptor pixel, whether surface gating keeps its score on road / on grass.
  std::vector<std::uint8_t> kept_on_road, kept_on_grass;
  double seconds = 0.0;
  bool descriptors_from_cache = false;
  std::uint64_t descriptor_key = 0;  // map_descriptors_key of its inputs: the cache file's name
};

// The map side for `config.method` (semantics required for kRangeSemantic). Throws
// DatasetError naming map.dem_file for a DEM with too little ground, ugvreg::ConfigError for
// an invalid config (or a map resolution it cannot describe at).
MapModel build_map_model(const AerialMap& map, const Calibration& calibration,
                         const LocalizerConfig& config, const SemanticSource* semantics);

// One frame's observation (§III-A). A frame without a scan gives has_scan = false. `wanted`
// (Tracker::wanted_pixels): score only these pixels; nullptr: all of them.
FrameObservation observe_frame(const MapModel& map, const Calibration& calibration,
                               const SensorFrame& frame, const LocalizerConfig& config,
                               const SemanticSource* semantics,
                               const std::vector<std::uint32_t>* wanted = nullptr);

struct Observations {
  Method method = Method::kRange;
  MapGrid grid;
  MapModel map;
  std::vector<FrameObservation> frames;
  double seconds_descriptors = 0.0;
  bool descriptors_from_cache = false;
};

enum class TrackStatus { kLocalizing, kTracking, kLost };
const char* status_name(TrackStatus s);  // "localizing", "tracking", "lost"

// What a tracker says at a frame: the robot's pose in the map with its uncertainty.
struct Estimate {
  TrackStatus status = TrackStatus::kLocalizing;
  Eigen::Vector2d position_map{0, 0};
  double yaw_rad = 0.0;
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity();  // position covariance, map axes
  double yaw_sigma_rad = M_PI;
  double mode_mass = 0.0;  // share of the belief near the reported position (grid); paper: 1
};

// Per frame, what the seeded part of the method did (frames.csv).
struct FrameResult {
  Estimate estimate;
  // The paper tracker's internals (zero for the grid tracker).
  bool has_prior = false;
  Eigen::Vector2d prior_map{0, 0};  // x̃_t
  int prior_inliers = 0;
  Eigen::Vector2d estimate_map{0, 0};  // = estimate.position_map (x̄_t for the paper tracker)
  double spread_m = 0.0;               // particle spread (grid: sqrt of the covariance's trace)
  bool relocalized = false;            // particles redrawn from the prior (relocalize_sigmas)
};

struct LocalizationResult {
  std::vector<FrameResult> frames;  // one per Observations::frames entry
  std::vector<StampedPose> online;  // T_map_base, online estimates (RANGE / RANGE-SEMANTIC)
  std::vector<StampedPose> full;  // T_map_base, whole trajectory fit (…-FULL); empty if it failed
  int full_inliers = 0;
  double seconds = 0.0;
};

// A tracker: observations and SLAM poses in, one estimate per frame out; causal.
class Tracker {
 public:
  virtual ~Tracker() = default;
  // The map pixels (indices into MapModel::descriptors, ascending) whose scores the next
  // step() reads, or nullptr for all of them; valid until the next step(). A tracker reads no
  // other score, so observations scored everywhere and scored only here give the same steps.
  virtual const std::vector<std::uint32_t>* wanted_pixels() { return nullptr; }
  // `slam` is T_slam_base at the observation's time.
  virtual FrameResult step(const FrameObservation& observation, const StampedPose& slam) = 0;
  // The FULL fit on what the tracker has seen so far, applied to `slam` (every frame's SLAM
  // pose); empty if it does not converge. `inliers` (optional) receives its inlier count.
  virtual std::vector<StampedPose> full(const std::vector<StampedPose>& slam,
                                        int* inliers) const = 0;
};
// config.tracker's tracker over `map` (kept by reference: it must outlive the tracker). Throws
// ugvreg::ConfigError for an invalid config.
std::unique_ptr<Tracker> make_tracker(const MapModel& map, const LocalizerConfig& config,
                                      std::uint64_t seed);
std::unique_ptr<Tracker> make_grid_tracker(const MapModel& map,
                                           const LocalizerConfig& config);  // grid_tracker.cpp

// The seed-independent part over a whole dataset: build_map_model, then observe_frame for each
// frame. progress(done, total) is called after each frame.
Observations observe(const Dataset& dataset, const LocalizerConfig& config,
                     const SemanticSource* semantics,
                     const std::function<void(std::size_t, std::size_t)>& progress = {});

// The seeded part: config.tracker's tracker stepped through the frames, then the FULL fit.
// Same observations + seed -> the same result; the grid tracker does not use the seed.
LocalizationResult track(const Observations& observations, const std::vector<StampedPose>& slam,
                         const LocalizerConfig& config, std::uint64_t seed);

const char* method_name(Method m);

// The yaw of a pose (rotation about z, rad), and the planar pose at p_map with that yaw.
double yaw_of(const Eigen::Isometry3d& T);
Eigen::Isometry3d pose_at(const Eigen::Vector2d& p_map, double yaw_rad);

}  // namespace localizer
