#pragma once
// The streaming localizer a robot runs (and a ROS node would wrap): built from the map side
// once, then one frame in (scan, optional image, SLAM pose), one estimate out. Causal: the
// estimate at a frame depends on that frame and the ones before it only. `ugvreg localize`
// and `ugvreg run` drive it; observe() + track() (pipeline.hpp) run the same stages over a
// whole dataset and give the same estimates (tests/test_localizer.cpp).
//
// Not thread-safe (one Localizer per robot); the semantic source may be shared.

#include <cstdint>
#include <memory>
#include <vector>

#include "localizer/pipeline.hpp"

namespace localizer {

class Localizer {
 public:
  // The map side: DEM ground region, aerial labels (semantic methods), map descriptors (from
  // config.descriptor_cache_dir when cached there). `semantics` must outlive the Localizer.
  // Throws ugvreg::ConfigError for an invalid config (checked here, before any work; process()
  // takes it as valid), DatasetError for an unusable map.
  Localizer(const AerialMap& map, const Calibration& calibration, const LocalizerConfig& config,
            const SemanticSource* semantics, std::uint64_t seed = 1);
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // One frame. Frames must come in time order (ugvreg::ConfigError otherwise). S is computed
  // where the tracker reads it (Tracker::wanted_pixels), or everywhere with score_everywhere (a
  // heat map of the frame; the estimate is the same either way).
  FrameResult process(const SensorFrame& frame, bool score_everywhere = false);
  // The observation of the last processed frame (S, x̂_t, timings).
  const FrameObservation& last_observation() const { return last_; }

  // The FULL fit on the frames so far, applied to their SLAM poses (empty if it fails).
  std::vector<StampedPose> full(int* inliers = nullptr) const;

  // Whether frames need their camera image (the semantic method); Dataset::load_frame's with_image.
  bool needs_images() const { return config_.method == Method::kRangeSemantic; }
  const MapModel& map() const { return *map_; }
  const LocalizerConfig& config() const { return config_; }

 private:
  Calibration calibration_;
  LocalizerConfig config_;
  const SemanticSource* semantics_;
  std::unique_ptr<MapModel> map_;  // stable address: the tracker keeps a reference
  std::unique_ptr<Tracker> tracker_;
  FrameObservation last_;
  std::vector<StampedPose> slam_;
};

}  // namespace localizer
