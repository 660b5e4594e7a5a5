#pragma once
// Pictures and tables a person looks at: score heat maps over the orthophoto (the paper's
// Fig. 2), trajectories over the orthophoto (Fig. 5), per-frame CSV files.

#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

#include "evaluate.hpp"
#include "localizer/pipeline.hpp"

namespace ugvreg {

// Per-frame diagnostics (docs/DATASET.md, "Localizer output"): observation, tracker internals, estimate.
std::string frames_csv_header();
std::string frames_csv_row(const localizer::FrameObservation& observation, const localizer::FrameResult& result);
void write_frames_csv(const std::filesystem::path& file, const std::vector<localizer::FrameObservation>& observations,
                      const std::vector<localizer::FrameResult>& results);
// The documented per-frame estimates: index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad.
std::string estimates_csv_header();
std::string estimates_csv_row(int index, double t_s, const localizer::Estimate& estimate);
void write_errors_csv(const std::filesystem::path& file, const TrajectoryErrors& errors);

// S over the orthophoto (jet colour map on the traversable pixels), x̂ as a white cross and
// the online estimate as a magenta circle.
// `frame` indexes observations.frames; `truth_map` (optional) is drawn as a green circle.
void write_heatmap(const std::filesystem::path& file, const localizer::Dataset& dataset, const localizer::MapModel& map,
                   const localizer::FrameObservation& observation, const Eigen::Vector2d& estimate_map,
                   const Eigen::Vector2d* truth_map = nullptr);

// The map labels RANGE-SEMANTIC matches against (MatchClass values) beside the true labels
// (`truth_labels_png`, dataset class ids), both in the colours of their dataset classes (object as
// vehicle, ground as sidewalk); only the first when the sizes differ.
cv::Mat map_labels_picture(const cv::Mat& match_labels, const std::filesystem::path& truth_labels_png);

// Truth (green), GPS (blue), online (red) and full (yellow) trajectories over the orthophoto.
void write_trajectory_picture(const std::filesystem::path& file, const localizer::Dataset& dataset,
                              const std::vector<localizer::StampedPose>& online,
                              const std::vector<localizer::StampedPose>& full,
                              const std::vector<localizer::StampedPose>& truth,
                              const std::vector<localizer::StampedPose>& gps,
                              const std::vector<localizer::FrameResult>* estimates = nullptr);
// With `estimates`, the online trajectory is drawn in the colour of each frame's status
// (tracking red, localizing grey, lost magenta) and the 95 % covariance ellipses of a few
// tracking frames in white.

}  // namespace ugvreg
