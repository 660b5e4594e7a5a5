#include "localizer/localizer.hpp"

#include <string>

#include "ugvreg/check.hpp"

namespace localizer {

Localizer::Localizer(const AerialMap& map, const Calibration& calibration,
                     const LocalizerConfig& config, const SemanticSource* semantics,
                     std::uint64_t seed)
    : calibration_(calibration),
      config_(config),
      semantics_(semantics),
      map_(std::make_unique<MapModel>(build_map_model(map, calibration, config, semantics))),
      tracker_(make_tracker(*map_, config, seed)) {}

FrameResult Localizer::process(const SensorFrame& frame, bool score_everywhere) {
  UGVREG_EXPECTS(
      slam_.empty() || frame.t_s > last_.t_s,
      "Localizer: frame " + std::to_string(frame.index) + " is not after the previous one");
  last_ = observe_frame(*map_, calibration_, frame, config_, semantics_,
                        score_everywhere ? nullptr : tracker_->wanted_pixels());
  slam_.push_back(frame.slam);
  return tracker_->step(last_, frame.slam);
}

std::vector<StampedPose> Localizer::full(int* inliers) const {
  return tracker_->full(slam_, inliers);
}

}  // namespace localizer
