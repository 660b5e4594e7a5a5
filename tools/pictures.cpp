#include "pictures.hpp"

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

void write_frames_csv(const fs::path& file, const localizer::Observations& obs, const localizer::LocalizationResult& r) {
  std::string text =
      "index,t_s,prediction_x_m,prediction_y_m,best_score,heading_deg,has_prior,prior_x_m,prior_y_m,prior_inliers,"
      "estimate_x_m,estimate_y_m,spread_m,obstacle_points,valid_labels,surface,ms_scoring,ms_frame\n";
  char row[512];
  for (std::size_t k = 0; k < obs.frames.size(); ++k) {
    const localizer::FrameObservation& o = obs.frames[k];
    const localizer::FrameResult& f = r.frames[k];
    const char* surface = !o.surface ? "" : *o.surface == localizer::Surface::kRoad ? "road" : "grass";
    std::snprintf(row, sizeof row, "%d,%.3f,%.3f,%.3f,%.3f,%.1f,%d,%.3f,%.3f,%d,%.3f,%.3f,%.3f,%d,%d,%s,%.2f,%.2f\n",
                  o.index, o.t_s, o.prediction_map.x(), o.prediction_map.y(), o.best_score, o.heading_rad * 180.0 / M_PI,
                  f.has_prior ? 1 : 0, f.prior_map.x(), f.prior_map.y(), f.prior_inliers, f.estimate_map.x(),
                  f.estimate_map.y(), f.spread_m, o.obstacle_points, o.valid_labels, surface, o.seconds_scoring * 1e3,
                  o.seconds_frame * 1e3);
    text += row;
  }
  sim::write_text(file, text);
}

void write_errors_csv(const fs::path& file, const TrajectoryErrors& e) {
  std::string text = "t_s,error_truth_m,error_gps_m,heading_error_deg\n";
  char row[128];
  for (std::size_t k = 0; k < e.t_s.size(); ++k) {
    std::snprintf(row, sizeof row, "%.3f,%.3f,%.3f,%.2f\n", e.t_s[k], e.error_truth_m[k], e.error_gps_m[k],
                  e.heading_error_deg[k]);
    text += row;
  }
  sim::write_text(file, text);
}

namespace {

cv::Mat grey_background(const cv::Mat& orthophoto) {
  cv::Mat grey, out;
  cv::cvtColor(orthophoto, grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(grey, out, cv::COLOR_GRAY2BGR);
  return out;
}

// Pictures are drawn at an integer upscale so thin lines stay readable on small maps.
int scale_for(const cv::Mat& image) { return std::max(1, 1200 / std::max(image.cols, image.rows)); }

cv::Point to_pixel(const localizer::MapGrid& grid, const Eigen::Vector2d& p_map, int scale) {
  const Eigen::Vector2d px = grid.map_to_pixel(p_map) * scale;
  return {static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))};
}

}  // namespace

void write_heatmap(const fs::path& file, const localizer::Dataset& dataset, const localizer::Observations& obs,
                   const localizer::LocalizationResult& result, std::size_t frame, const Eigen::Vector2d* truth_map) {
  const localizer::FrameObservation& f = obs.frames.at(frame);
  cv::Mat scores(obs.map.ground.size(), CV_32F, cv::Scalar(0));
  for (std::size_t i = 0; i < f.scores.size(); ++i) scores.at<float>(obs.map.descriptors.pixels[i]) = f.scores[i];
  double lo = 0.0, hi = 0.0;
  const cv::Mat mask = scores > 0;
  cv::minMaxLoc(scores, &lo, &hi, nullptr, nullptr, mask);
  cv::Mat normalised;
  scores.convertTo(normalised, CV_8U, hi > lo ? 255.0 / (hi - lo) : 0.0, hi > lo ? -255.0 * lo / (hi - lo) : 0.0);
  cv::Mat colour;
  cv::applyColorMap(normalised, colour, cv::COLORMAP_JET);
  cv::Mat picture = grey_background(dataset.aerial().orthophoto);
  cv::addWeighted(picture, 0.35, colour, 0.65, 0.0, colour);
  colour.copyTo(picture, mask);
  const int s = scale_for(picture);
  cv::resize(picture, picture, {}, s, s, cv::INTER_NEAREST);
  const localizer::MapGrid& g = dataset.aerial().grid;
  if (truth_map) cv::circle(picture, to_pixel(g, *truth_map, s), 9 * s, {0, 255, 0}, 2 * std::max(1, s));
  cv::drawMarker(picture, to_pixel(g, f.prediction_map, s), {255, 255, 255}, cv::MARKER_CROSS, 8 * s, std::max(1, s));
  cv::circle(picture, to_pixel(g, result.frames.at(frame).estimate_map, s), 6 * s, {255, 0, 255}, std::max(1, s));
  sim::write_image(file, picture);
}

void write_trajectory_picture(const fs::path& file, const localizer::Dataset& dataset,
                              const std::vector<localizer::StampedPose>& online,
                              const std::vector<localizer::StampedPose>& full,
                              const std::vector<localizer::StampedPose>& truth,
                              const std::vector<localizer::StampedPose>& gps) {
  cv::Mat picture = grey_background(dataset.aerial().orthophoto);
  const int s = scale_for(picture);
  cv::resize(picture, picture, {}, s, s, cv::INTER_LINEAR);
  const localizer::MapGrid& g = dataset.aerial().grid;
  auto draw = [&](const std::vector<localizer::StampedPose>& poses, const cv::Scalar& colour) {
    std::vector<cv::Point> line;
    for (const auto& p : poses) line.push_back(to_pixel(g, p.T.translation().head<2>(), s));
    cv::polylines(picture, line, false, colour, std::max(1, s), cv::LINE_AA);
  };
  draw(gps, {255, 128, 0});
  draw(truth, {0, 200, 0});
  draw(full, {0, 220, 255});
  draw(online, {0, 0, 255});
  int y = 20;
  for (const auto& [name, colour] : std::vector<std::pair<const char*, cv::Scalar>>{
           {"truth", {0, 200, 0}}, {"GPS", {255, 128, 0}}, {"online", {0, 0, 255}}, {"full", {0, 220, 255}}}) {
    cv::putText(picture, name, {10, y}, cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2);
    y += 22;
  }
  sim::write_image(file, picture);
}

}  // namespace ugvreg
