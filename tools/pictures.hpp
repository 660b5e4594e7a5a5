#pragma once
// Pictures and tables a person looks at: score heat maps over the orthophoto (the paper's
// Fig. 2), trajectories over the orthophoto (Fig. 5), per-frame CSV files.

#include <filesystem>
#include <vector>

#include "evaluate.hpp"
#include "localizer/pipeline.hpp"

namespace ugvreg {

void write_frames_csv(const std::filesystem::path& file, const localizer::Observations& observations,
                      const localizer::LocalizationResult& result);
void write_errors_csv(const std::filesystem::path& file, const TrajectoryErrors& errors);

// S over the orthophoto (jet colour map on the traversable pixels), x̂ as a white cross and
// the online estimate as a magenta circle.
// `frame` indexes observations.frames; `truth_map` (optional) is drawn as a green circle.
void write_heatmap(const std::filesystem::path& file, const localizer::Dataset& dataset,
                   const localizer::Observations& observations, const localizer::LocalizationResult& result,
                   std::size_t frame, const Eigen::Vector2d* truth_map = nullptr);

// Truth (green), GPS (blue), online (red) and full (yellow) trajectories over the orthophoto.
void write_trajectory_picture(const std::filesystem::path& file, const localizer::Dataset& dataset,
                              const std::vector<localizer::StampedPose>& online,
                              const std::vector<localizer::StampedPose>& full,
                              const std::vector<localizer::StampedPose>& truth,
                              const std::vector<localizer::StampedPose>& gps);

}  // namespace ugvreg
