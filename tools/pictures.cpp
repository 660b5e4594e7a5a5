#include "pictures.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "sim/aerial.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;

std::string frames_csv_header() {
  return "index,t_s,has_scan,prediction_x_m,prediction_y_m,best_score,heading_deg,has_prior,prior_"
         "x_m,prior_y_m,prior_inliers,"
         "estimate_x_m,estimate_y_m,spread_m,status,mode_mass,obstacle_points,valid_labels,surface,"
         "ms_scoring,ms_frame\n";
}

std::string frames_csv_row(const localizer::FrameObservation& o, const localizer::FrameResult& f) {
  char row[640];
  const char* surface = !o.surface                                ? ""
                        : *o.surface == localizer::Surface::kRoad ? "road"
                                                                  : "grass";
  std::snprintf(
      row, sizeof row,
      "%d,%.3f,%d,%.3f,%.3f,%.3f,%.1f,%d,%.3f,%.3f,%d,%.3f,%.3f,%.3f,%s,%.4f,%d,%d,%s,%.2f,%.2f\n",
      o.index, o.t_s, o.has_scan ? 1 : 0, o.prediction_map.x(), o.prediction_map.y(), o.best_score,
      o.heading_rad * 180.0 / M_PI, f.has_prior ? 1 : 0, f.prior_map.x(), f.prior_map.y(),
      f.prior_inliers, f.estimate_map.x(), f.estimate_map.y(), f.spread_m,
      localizer::status_name(f.estimate.status), f.estimate.mode_mass, o.obstacle_points,
      o.valid_labels, surface, o.seconds_scoring * 1e3, o.seconds_frame * 1e3);
  return row;
}

void write_frames_csv(const fs::path& file, const std::vector<localizer::FrameObservation>& obs,
                      const std::vector<localizer::FrameResult>& r) {
  std::string text = frames_csv_header();
  for (std::size_t k = 0; k < obs.size(); ++k) text += frames_csv_row(obs[k], r.at(k));
  sim::write_text(file, text);
}

std::string estimates_csv_header() {
  return "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad\n";
}

std::string estimates_csv_row(int index, double t_s, const localizer::Estimate& e) {
  char row[320];
  std::snprintf(row, sizeof row, "%d,%.6f,%s,%.4f,%.4f,%.5f,%.6g,%.6g,%.6g,%.5f\n", index, t_s,
                localizer::status_name(e.status), e.position_map.x(), e.position_map.y(), e.yaw_rad,
                e.covariance_m2(0, 0), e.covariance_m2(0, 1), e.covariance_m2(1, 1),
                e.yaw_sigma_rad);
  return row;
}

void write_errors_csv(const fs::path& file, const TrajectoryErrors& e) {
  std::string text = "t_s,error_truth_m,error_gps_m,heading_error_deg\n";
  char row[128];
  for (std::size_t k = 0; k < e.t_s.size(); ++k) {
    std::snprintf(row, sizeof row, "%.3f,%.3f,%.3f,%.2f\n", e.t_s[k], e.error_truth_m[k],
                  e.error_gps_m[k], e.heading_error_deg[k]);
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
// The overview's panels: an integer upscale of a small map, a downscale of a large one.
double fit_scale(const cv::Mat& image, int size_px) {
  const double s = static_cast<double>(size_px) / std::max(image.cols, image.rows);
  return s >= 1.0 ? std::floor(s) : s;
}

cv::Point to_pixel(const localizer::MapGrid& grid, const Eigen::Vector2d& p_map, int scale) {
  const Eigen::Vector2d px = grid.map_to_pixel(p_map) * scale;
  return {static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y()))};
}

}  // namespace

void write_heatmap(const fs::path& file, const localizer::Dataset& dataset,
                   const localizer::MapModel& map, const localizer::FrameObservation& f,
                   const Eigen::Vector2d& estimate_map, const Eigen::Vector2d* truth_map) {
  cv::Mat scores(map.ground.size(), CV_32F, cv::Scalar(0));
  for (std::size_t i = 0; i < f.scores.size(); ++i)
    scores.at<float>(map.descriptors.pixels[i]) = f.scores[i];
  const cv::Mat mask = scores > 0;
  const ColourScale scale = scale_of(scores, mask, "score S (matched lines)", cv::COLORMAP_JET);
  cv::Mat colour = apply_scale(scores, scale);
  cv::Mat picture = grey_background(dataset.aerial().orthophoto);
  cv::addWeighted(picture, 0.35, colour, 0.65, 0.0, colour);
  colour.copyTo(picture, mask);
  const int s = scale_for(picture);
  cv::resize(picture, picture, {}, s, s, cv::INTER_NEAREST);
  const localizer::MapGrid& g = dataset.aerial().grid;
  if (truth_map)
    cv::circle(picture, to_pixel(g, *truth_map, s), 9 * s, {0, 255, 0}, 2 * std::max(1, s));
  cv::drawMarker(picture, to_pixel(g, f.prediction_map, s), {255, 255, 255}, cv::MARKER_CROSS,
                 8 * s, std::max(1, s));
  cv::circle(picture, to_pixel(g, estimate_map, s), 6 * s, {255, 0, 255}, std::max(1, s));
  const cv::Mat framed = with_map_axes(picture, {g, static_cast<double>(s)},
                                       "score S at frame " + std::to_string(f.index));
  sim::write_image(file, side_by_side({framed, colour_bar(scale, framed.rows)}, 0));
}

cv::Mat match_labels_as_classes(const cv::Mat& match_labels) {
  cv::Mat lut(1, 256, CV_8U, cv::Scalar(0));
  const std::uint8_t dataset_id[7] = {0, 1, 2, 3, 4, 5, 8};
  for (int m = 1; m <= 6; ++m) lut.at<std::uint8_t>(m) = dataset_id[m];
  cv::Mat ids;
  cv::LUT(match_labels, lut, ids);
  return ids;
}

cv::Mat map_labels_picture(const cv::Mat& match_labels, const fs::path& truth_labels_png) {
  const cv::Mat ids = match_labels_as_classes(match_labels);
  const cv::Mat truth = cv::imread(truth_labels_png.string(), cv::IMREAD_GRAYSCALE);
  const bool both = truth.size() == ids.size();
  std::vector<int> classes = classes_present(ids);
  if (both) {
    const std::vector<int> more = classes_present(truth);
    classes.insert(classes.end(), more.begin(), more.end());
    std::sort(classes.begin(), classes.end());
    classes.erase(std::unique(classes.begin(), classes.end()), classes.end());
  }
  const fs::path map_yaml =
      truth_labels_png.parent_path().parent_path().parent_path() / "sensor/aerial/map.yaml";
  std::optional<MapView> view;
  try {
    view = MapView{localizer::read_map_grid(map_yaml), 1};
  } catch (const std::exception&) {  // a picture without axes rather than none
  }
  const auto panel = [&](const cv::Mat& labels, const std::string& title) {
    cv::Mat picture = sim::label_colours(labels);
    if (!view) return picture;
    view->scale = fit_scale(picture, 540);
    cv::resize(picture, picture, {}, view->scale, view->scale, cv::INTER_NEAREST);
    return with_map_axes(picture, *view, title);
  };
  std::vector<cv::Mat> panels{panel(ids, "matched against")};
  if (both) panels.push_back(panel(truth, "true labels"));
  panels.push_back(class_legend(classes, "class"));
  return side_by_side(panels);
}

cv::Mat aerial_overview_picture(const localizer::AerialMap& aerial, const cv::Mat& truth_labels) {
  MapView view{aerial.grid, fit_scale(aerial.orthophoto, 400)};
  const auto panel = [&view](cv::Mat picture, const std::string& title) {
    cv::resize(picture, picture, {}, view.scale, view.scale,
               view.scale < 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
    return with_map_axes(picture, view, title);
  };
  std::vector<cv::Mat> panels{panel(aerial.orthophoto, "orthophoto")};
  const ColourScale dem = scale_of(aerial.dem_m, {}, "height (m)", cv::COLORMAP_VIRIDIS);
  cv::Mat dem_colour = apply_scale(aerial.dem_m, dem);
  dem_colour.setTo(cv::Scalar(255, 255, 255), aerial.dem_m != aerial.dem_m);  // NoData (NaN) white
  panels.push_back(panel(dem_colour, "DEM"));
  panels.push_back(colour_bar(dem, panels.back().rows));
  if (truth_labels.size() == aerial.orthophoto.size()) {
    panels.push_back(panel(sim::label_colours(truth_labels), "true labels"));
    panels.push_back(class_legend(classes_present(truth_labels), "class"));
  }
  return side_by_side(panels);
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
      cv::line(picture, to_pixel(g, online[k - 1].T.translation().head<2>(), s),
               to_pixel(g, online[k].T.translation().head<2>(), s),
               colour_of((*estimates)[k].estimate.status), std::max(1, s), cv::LINE_AA);
    // 95 % ellipses (chi-square 5.99, 2 dof) at ten frames spread over the tracking ones.
    std::vector<std::size_t> tracking;
    for (std::size_t k = 0; k < estimates->size(); ++k)
      if ((*estimates)[k].estimate.status == localizer::TrackStatus::kTracking)
        tracking.push_back(k);
    for (std::size_t n = 0; n < 10 && !tracking.empty(); ++n) {
      const localizer::Estimate& e = (*estimates)[tracking[n * tracking.size() / 10]].estimate;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(e.covariance_m2);
      const Eigen::Vector2d axis = eig.eigenvectors().col(1);
      const double px_per_m = s / g.resolution_m;
      const double major = std::sqrt(5.991 * std::max(0.0, eig.eigenvalues()(1))) * px_per_m;
      const double minor = std::sqrt(5.991 * std::max(0.0, eig.eigenvalues()(0))) * px_per_m;
      const double angle =
          -std::atan2(axis.y(), axis.x()) * 180.0 / M_PI;  // image rows point south
      cv::ellipse(
          picture, to_pixel(g, e.position_map, s),
          cv::Size(std::max(1, static_cast<int>(major)), std::max(1, static_cast<int>(minor))),
          angle, 0, 360, {255, 255, 255}, std::max(1, s), cv::LINE_AA);
    }
  }
  std::vector<std::pair<std::string, cv::Scalar>> legend{
      {"truth", {0, 200, 0}}, {"GPS", {255, 128, 0}}, {"full", {0, 220, 255}}};
  if (estimates == nullptr || estimates->size() != online.size()) {
    legend.push_back({"online", {0, 0, 255}});
  } else {
    legend.insert(legend.end(), {{"online: tracking", {0, 0, 255}},
                                 {"online: localizing", {128, 128, 128}},
                                 {"online: lost", {255, 0, 255}},
                                 {"95 % ellipse", {255, 255, 255}}});
  }
  const cv::Mat framed = with_map_axes(picture, {g, static_cast<double>(s)}, "trajectories");
  sim::write_image(file, side_by_side({framed, line_legend(legend, "")}));
}

// --- Error over time -------------------------------------------------------------------------

namespace {

// The axis end for values up to `value`: the next multiple of a nice step, at least 1 m.
double round_up(double value) {
  const double step = nice_ceil(std::max(1.0, value) / 5.0);
  return std::ceil(std::max(1.0, value) / step - 1e-9) * step;
}

struct PlotFrame {
  cv::Rect area;  // the plot's inside
  double t0_s, t1_s, y_max_m;
  cv::Point at(double t_s, double e_m) const {
    const double x = area.x + area.width * (t_s - t0_s) / std::max(1e-9, t1_s - t0_s);
    const double y = area.y + area.height * (1.0 - std::min(e_m, y_max_m) / y_max_m);
    return {static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y))};
  }
};

void draw_axes(cv::Mat& plot, const PlotFrame& f) {
  const std::vector<double> y_ticks = nice_ticks(0.0, f.y_max_m, 6),
                            t_ticks = nice_ticks(f.t0_s, f.t1_s, 10);
  const double y_step = y_ticks.size() > 1 ? y_ticks[1] - y_ticks[0] : 1.0;
  const double t_step = t_ticks.size() > 1 ? t_ticks[1] - t_ticks[0] : 1.0;
  for (double y : y_ticks) {
    const cv::Point p = f.at(f.t0_s, y);
    cv::line(plot, p, {f.area.x + f.area.width, p.y}, {225, 225, 225});
    cv::line(plot, {p.x - 5, p.y}, p, {0, 0, 0});
    const std::string label = tick_label(y, y_step);
    put_text(plot, label, {p.x - 9 - text_width(label, 0.4), p.y + 5}, 0.4);
  }
  for (double t : t_ticks) {
    const cv::Point p = f.at(t, 0.0);
    cv::line(plot, p, {p.x, p.y + 5}, {0, 0, 0});
    const std::string label = tick_label(t, t_step);
    put_text(plot, label, {p.x - text_width(label, 0.4) / 2, p.y + 19}, 0.4);
  }
  cv::rectangle(plot, f.area, {0, 0, 0});
  put_text(plot, "time (s)", {f.area.x + f.area.width / 2 - 30, f.area.y + f.area.height + 40});
  const cv::Mat title = vertical_text("error vs truth (m)", 0.45);
  title.copyTo(
      plot(cv::Rect(4, f.area.y + f.area.height / 2 - title.rows / 2, title.cols, title.rows)));
}

void draw_series(cv::Mat& plot, const PlotFrame& f, const ErrorSeries& s,
                 const std::vector<double>& t_s, const cv::Scalar& colour) {
  std::vector<cv::Point> line;
  const auto flush = [&] {
    if (line.size() > 1) cv::polylines(plot, line, false, colour, 2, cv::LINE_AA);
    line.clear();
  };
  for (std::size_t i = 0; i < s.error_m.size() && i < t_s.size(); ++i) {
    if (!std::isfinite(s.error_m[i])) {
      flush();
      continue;
    }
    const cv::Point p = f.at(t_s[i], s.error_m[i]);
    line.push_back(p);
    if (s.error_m[i] > f.y_max_m) {  // clipped: a triangle on the top edge
      const std::vector<cv::Point> tri{{p.x, p.y - 1}, {p.x - 5, p.y + 8}, {p.x + 5, p.y + 8}};
      cv::fillConvexPoly(plot, tri, colour, cv::LINE_AA);
    }
  }
  flush();
}

}  // namespace

ErrorAxis error_axis(const std::vector<ErrorSeries>& series) {
  std::vector<double> all;
  for (const ErrorSeries& s : series)
    for (double e : s.error_m)
      if (std::isfinite(e)) all.push_back(e);
  ErrorAxis axis;
  if (all.empty()) return axis;
  std::sort(all.begin(), all.end());
  axis.max_m = all.back();
  const double p95 = all[static_cast<std::size_t>(0.95 * static_cast<double>(all.size() - 1))];
  const double fit = round_up(axis.max_m), clip = round_up(std::max(5.0, 2.0 * p95));
  axis.y_max_m = fit > 2.0 * clip ? clip : fit;
  axis.clipped =
      static_cast<int>(all.end() - std::upper_bound(all.begin(), all.end(), axis.y_max_m));
  return axis;
}

cv::Mat error_plot(const std::vector<ErrorSeries>& series, const std::vector<double>& t_s,
                   const ErrorAxis& axis, const std::vector<TimeSpan>& faults) {
  const int w = 1240, h = 420;
  cv::Mat plot(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double t0 = t_s.empty() ? 0.0 : std::min(0.0, t_s.front());
  const PlotFrame f{cv::Rect(72, 34, w - 72 - 290, h - 34 - 56), t0,
                    t_s.empty() ? 1.0 : std::max(t0 + 1.0, t_s.back()), axis.y_max_m};
  for (const TimeSpan& span : faults) {
    const cv::Point a = f.at(span.t0_s, f.y_max_m),
                    b = f.at(std::max(span.t1_s, span.t0_s + 0.5), 0.0);
    cv::rectangle(plot, a, b, {215, 215, 255}, cv::FILLED);
    put_text(plot, span.label, {a.x + 2, a.y + 14}, 0.4, {0, 0, 160});
  }
  draw_axes(plot, f);
  const cv::Scalar colours[] = {{180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
                                {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {34, 189, 188}};
  for (std::size_t k = 0; k < series.size(); ++k) {
    const cv::Scalar& colour = colours[k % 8];
    draw_series(plot, f, series[k], t_s, colour);
    const int y = f.area.y + 12 + 22 * static_cast<int>(k);
    cv::line(plot, {f.area.x + f.area.width + 16, y - 4}, {f.area.x + f.area.width + 40, y - 4},
             colour, 2, cv::LINE_AA);
    put_text(plot, series[k].name, {f.area.x + f.area.width + 46, y});
  }
  if (axis.clipped > 0) {
    char note[160];
    std::snprintf(note, sizeof note,
                  "%d values above %s m (largest %.1f m) drawn as triangles on the top edge",
                  axis.clipped, tick_label(axis.y_max_m, 1.0).c_str(), axis.max_m);
    put_text(plot, note, {f.area.x, 22}, 0.45, {0, 0, 160});
  }
  return plot;
}

}  // namespace ugvreg
