#pragma once
// Pictures and tables a person looks at: the aerial map (the paper's Fig. 4), score heat maps
// over the orthophoto (Fig. 2), trajectories over the orthophoto (Fig. 5), the error over time,
// per-frame CSV files. Map pictures carry metre axes and a scale bar (figure.hpp).

#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

#include "evaluate.hpp"
#include "figure.hpp"
#include "localizer/pipeline.hpp"

namespace ugvreg {

// Per-frame diagnostics (docs/DATASET.md, "Localizer output"): observation, tracker internals,
// estimate.
std::string frames_csv_header();
std::string frames_csv_row(const localizer::FrameObservation& observation,
                           const localizer::FrameResult& result);
void write_frames_csv(const std::filesystem::path& file,
                      const std::vector<localizer::FrameObservation>& observations,
                      const std::vector<localizer::FrameResult>& results);
// The documented per-frame estimates:
// index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad.
std::string estimates_csv_header();
std::string estimates_csv_row(int index, double t_s, const localizer::Estimate& estimate);
void write_errors_csv(const std::filesystem::path& file, const TrajectoryErrors& errors);

// S over the orthophoto (jet colour map on the traversable pixels, its colour bar beside), x̂ as
// a white cross and the online estimate as a magenta circle.
// `frame` indexes observations.frames; `truth_map` (optional) is drawn as a green circle.
void write_heatmap(const std::filesystem::path& file, const localizer::Dataset& dataset,
                   const localizer::MapModel& map, const localizer::FrameObservation& observation,
                   const Eigen::Vector2d& estimate_map, const Eigen::Vector2d* truth_map = nullptr);

// The map labels RANGE-SEMANTIC matches against (MatchClass values) beside the true labels
// (`truth_labels_png`, a dataset's truth/aerial/labels.png, class ids), both in the colours of
// their dataset classes (object as vehicle, ground as sidewalk), with a legend of the classes in
// either; only the first when the sizes differ. Metre axes when the dataset's
// sensor/aerial/map.yaml is readable.
cv::Mat map_labels_picture(const cv::Mat& match_labels,
                           const std::filesystem::path& truth_labels_png);
// MatchClass values as the dataset classes map_labels_picture draws them in.
cv::Mat match_labels_as_classes(const cv::Mat& match_labels);

// Orthophoto | DEM with its colour bar (m) | true labels with their legend, each with metre axes.
cv::Mat aerial_overview_picture(const localizer::AerialMap& aerial, const cv::Mat& truth_labels);

// One variant's error vs truth per frame, for the error-over-time plot.
struct ErrorSeries {
  std::string name;
  std::vector<double> error_m;
};
// A stretch of time marked on the plot (a fault of truth/faults.yaml).
struct TimeSpan {
  double t0_s = 0.0, t1_s = 0.0;
  std::string label;
};
// The plot's error axis, 0 .. y_max_m. It covers every value unless a few outliers would squash
// the rest: then it ends near twice the 95th percentile of all values, and the `clipped` values
// above it are drawn as triangles on its top edge and counted in the plot.
struct ErrorAxis {
  double y_max_m = 5.0;
  int clipped = 0;     // values above y_max_m
  double max_m = 0.0;  // the largest value
};
ErrorAxis error_axis(const std::vector<ErrorSeries>& series);
// Error over time, every series against `t_s` (one value per frame), with labelled ticks on both
// axes, a legend, and the `faults` shaded.
cv::Mat error_plot(const std::vector<ErrorSeries>& series, const std::vector<double>& t_s,
                   const ErrorAxis& axis, const std::vector<TimeSpan>& faults);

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
