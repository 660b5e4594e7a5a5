#include "pictures.hpp"

#include <Eigen/Eigenvalues>

#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/aerial.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

std::string frames_csv_header() {
  return "index,t_s,has_scan,prediction_x_m,prediction_y_m,best_score,heading_deg,has_prior,prior_x_m,prior_y_m,prior_inliers,"
         "estimate_x_m,estimate_y_m,spread_m,status,mode_mass,obstacle_points,valid_labels,surface,ms_scoring,ms_frame\n";
}

std::string frames_csv_row(const localizer::FrameObservation& o, const localizer::FrameResult& f) {
  char row[640];
  const char* surface = !o.surface ? "" : *o.surface == localizer::Surface::kRoad ? "road" : "grass";
  std::snprintf(row, sizeof row, "%d,%.3f,%d,%.3f,%.3f,%.3f,%.1f,%d,%.3f,%.3f,%d,%.3f,%.3f,%.3f,%s,%.4f,%d,%d,%s,%.2f,%.2f\n",
                o.index, o.t_s, o.has_scan ? 1 : 0, o.prediction_map.x(), o.prediction_map.y(), o.best_score,
                o.heading_rad * 180.0 / M_PI, f.has_prior ? 1 : 0, f.prior_map.x(), f.prior_map.y(), f.prior_inliers,
                f.estimate_map.x(), f.estimate_map.y(), f.spread_m, localizer::status_name(f.estimate.status),
                f.estimate.mode_mass, o.obstacle_points, o.valid_labels, surface, o.seconds_scoring * 1e3, o.seconds_frame * 1e3);
  return row;
}

void write_frames_csv(const fs::path& file, const std::vector<localizer::FrameObservation>& obs,
                      const std::vector<localizer::FrameResult>& r) {
  std::string text = frames_csv_header();
  for (std::size_t k = 0; k < obs.size(); ++k) text += frames_csv_row(obs[k], r.at(k));
  sim::write_text(file, text);
}

std::string estimates_csv_header() { return "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad\n"; }

std::string estimates_csv_row(int index, double t_s, const localizer::Estimate& e) {
  char row[320];
  std::snprintf(row, sizeof row, "%d,%.6f,%s,%.4f,%.4f,%.5f,%.6g,%.6g,%.6g,%.5f\n", index, t_s, localizer::status_name(e.status),
                e.position_map.x(), e.position_map.y(), e.yaw_rad, e.covariance_m2(0, 0), e.covariance_m2(0, 1),
                e.covariance_m2(1, 1), e.yaw_sigma_rad);
  return row;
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

void write_heatmap(const fs::path& file, const localizer::Dataset& dataset, const localizer::MapModel& map,
                   const localizer::FrameObservation& f, const Eigen::Vector2d& estimate_map, const Eigen::Vector2d* truth_map) {
  cv::Mat scores(map.ground.size(), CV_32F, cv::Scalar(0));
  for (std::size_t i = 0; i < f.scores.size(); ++i) scores.at<float>(map.descriptors.pixels[i]) = f.scores[i];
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
  cv::circle(picture, to_pixel(g, estimate_map, s), 6 * s, {255, 0, 255}, std::max(1, s));
  sim::write_image(file, picture);
}

cv::Mat map_labels_picture(const cv::Mat& match_labels, const fs::path& truth_labels_png) {
  cv::Mat lut(1, 256, CV_8U, cv::Scalar(0));
  const std::uint8_t dataset_id[7] = {0, 1, 2, 3, 4, 5, 8};
  for (int m = 1; m <= 6; ++m) lut.at<std::uint8_t>(m) = dataset_id[m];
  cv::Mat ids, both;
  cv::LUT(match_labels, lut, ids);
  const cv::Mat truth = cv::imread(truth_labels_png.string(), cv::IMREAD_GRAYSCALE);
  if (truth.size() != ids.size()) return sim::label_colours(ids);
  cv::Mat gap(ids.rows, 8, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::hconcat(std::vector<cv::Mat>{sim::label_colours(ids), gap, sim::label_colours(truth)}, both);
  return both;
}

void write_trajectory_picture(const fs::path& file, const localizer::Dataset& dataset,
                              const std::vector<localizer::StampedPose>& online,
                              const std::vector<localizer::StampedPose>& full,
                              const std::vector<localizer::StampedPose>& truth,
                              const std::vector<localizer::StampedPose>& gps,
                              const std::vector<localizer::FrameResult>* estimates) {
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
  if (estimates == nullptr || estimates->size() != online.size()) {
    draw(online, {0, 0, 255});
  } else {
    const auto colour_of = [](localizer::TrackStatus st) {
      return st == localizer::TrackStatus::kTracking ? cv::Scalar(0, 0, 255)
             : st == localizer::TrackStatus::kLost   ? cv::Scalar(255, 0, 255)
                                                     : cv::Scalar(128, 128, 128);
    };
    for (std::size_t k = 1; k < online.size(); ++k)
      cv::line(picture, to_pixel(g, online[k - 1].T.translation().head<2>(), s), to_pixel(g, online[k].T.translation().head<2>(), s),
               colour_of((*estimates)[k].estimate.status), std::max(1, s), cv::LINE_AA);
    // 95 % ellipses (chi-square 5.99, 2 dof) at ten frames spread over the tracking ones.
    std::vector<std::size_t> tracking;
    for (std::size_t k = 0; k < estimates->size(); ++k)
      if ((*estimates)[k].estimate.status == localizer::TrackStatus::kTracking) tracking.push_back(k);
    for (std::size_t n = 0; n < 10 && !tracking.empty(); ++n) {
      const localizer::Estimate& e = (*estimates)[tracking[n * tracking.size() / 10]].estimate;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(e.covariance_m2);
      const Eigen::Vector2d axis = eig.eigenvectors().col(1);
      const double px_per_m = s / g.resolution_m;
      const double major = std::sqrt(5.991 * std::max(0.0, eig.eigenvalues()(1))) * px_per_m;
      const double minor = std::sqrt(5.991 * std::max(0.0, eig.eigenvalues()(0))) * px_per_m;
      const double angle = -std::atan2(axis.y(), axis.x()) * 180.0 / M_PI;  // image rows point south
      cv::ellipse(picture, to_pixel(g, e.position_map, s), cv::Size(std::max(1, static_cast<int>(major)), std::max(1, static_cast<int>(minor))),
                  angle, 0, 360, {255, 255, 255}, std::max(1, s), cv::LINE_AA);
    }
  }
  int y = 20;
  for (const auto& [name, colour] : std::vector<std::pair<const char*, cv::Scalar>>{
           {"truth", {0, 200, 0}}, {"GPS", {255, 128, 0}}, {"online (tracking)", {0, 0, 255}}, {"full", {0, 220, 255}},
           {"online: localizing", {128, 128, 128}}, {"online: lost", {255, 0, 255}}}) {
    cv::putText(picture, name, {10, y}, cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2);
    y += 22;
  }
  sim::write_image(file, picture);
}

}  // namespace ugvreg
