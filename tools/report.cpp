#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string base64_png(const cv::Mat& image) {
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < png.size(); i += 3) {
    const std::uint32_t n = (std::uint32_t(png[i]) << 16) | (i + 1 < png.size() ? std::uint32_t(png[i + 1]) << 8 : 0) |
                            (i + 2 < png.size() ? std::uint32_t(png[i + 2]) : 0);
    out += k[(n >> 18) & 63];
    out += k[(n >> 12) & 63];
    out += i + 1 < png.size() ? k[(n >> 6) & 63] : '=';
    out += i + 2 < png.size() ? k[n & 63] : '=';
  }
  return "data:image/png;base64," + out;
}

// Error over time for the variants (first run), as a line plot.
cv::Mat error_plot(const std::vector<ErrorSeries>& series, const std::vector<double>& t_s) {
  const int w = 960, h = 360, left = 60, right = 20, top = 20, bottom = 40;
  cv::Mat plot(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  double ymax = 5.0;
  for (const ErrorSeries& v : series)
    for (double e : v.error_m) ymax = std::max(ymax, std::min(e, 40.0));
  ymax = std::ceil(ymax / 5.0) * 5.0;
  const double tmax = t_s.empty() ? 1.0 : std::max(1.0, t_s.back());
  auto px = [&](double t, double e) {
    return cv::Point(left + static_cast<int>((w - left - right) * t / tmax),
                     h - bottom - static_cast<int>((h - top - bottom) * std::min(e, ymax) / ymax));
  };
  for (double y = 0; y <= ymax + 1e-9; y += 5.0) {
    cv::line(plot, px(0, y), px(tmax, y), {225, 225, 225});
    cv::putText(plot, std::to_string(static_cast<int>(y)) + " m", {5, px(0, y).y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
  }
  cv::putText(plot, "time (s), 0 .. " + std::to_string(static_cast<int>(tmax)), {w / 2 - 60, h - 10}, cv::FONT_HERSHEY_SIMPLEX,
              0.45, {0, 0, 0});
  const cv::Scalar colours[] = {{40, 40, 220}, {40, 160, 240}, {200, 80, 30}, {30, 160, 30}, {160, 40, 160}, {120, 120, 120}, {20, 20, 20}, {0, 200, 200}};
  for (std::size_t k = 0; k < series.size(); ++k) {
    std::vector<cv::Point> line;
    for (std::size_t i = 0; i < series[k].error_m.size(); ++i) line.push_back(px(t_s[i], series[k].error_m[i]));
    cv::polylines(plot, line, false, colours[k % 8], 2, cv::LINE_AA);
    cv::putText(plot, series[k].name, {w - 230, top + 18 * static_cast<int>(k + 1)}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                colours[k % 8], 1);
  }
  return plot;
}

std::string html_report(const json& metrics, const std::vector<ReportFigure>& figures) {
  std::string h =
      "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>ugvreg report</title><style>"
      "body{font-family:sans-serif;max-width:1300px;margin:auto;padding:1em}table{border-collapse:collapse}"
      "td,th{border:1px solid #aaa;padding:4px 10px;text-align:center}img{max-width:100%;border:1px solid #ccc}"
      "figure{margin:1em 0}</style></head><body>";
  h += "<h1>ugvreg: " + metrics["scenario"].get<std::string>() + "</h1>";
  h += "<p>" + std::to_string(metrics["runs"].get<int>()) + " runs (seeds 1.." + std::to_string(metrics["runs"].get<int>()) +
       "), " + std::to_string(metrics["frames"].get<int>()) + " frames, semantics: " + metrics["semantics"].get<std::string>() +
       ". Mean error over all positions of a run, mean &plusmn; standard error over runs (the paper's Table I).</p>";
  h += "<table><tr><th></th>";
  for (const char* v : {"RANGE", "RANGE-FULL", "RANGE-SEMANTIC", "RANGE-SEMANTIC-FULL"}) h += std::string("<th>") + v + "</th>";
  h += "</tr>";
  for (const auto& [key, label] : std::vector<std::pair<std::string, std::string>>{{"gps", "difference to GPS (m)"}, {"truth", "error vs truth (m)"}}) {
    h += "<tr><th>" + label + "</th>";
    for (const char* v : {"RANGE", "RANGE-FULL", "RANGE-SEMANTIC", "RANGE-SEMANTIC-FULL"}) {
      char cell[64];
      const json& m = metrics["variants"][v];
      std::snprintf(cell, sizeof cell, "%.3f &plusmn; %.3f", m["mean_" + key + "_m"].get<double>(),
                    m["stderr_" + key + "_m"].get<double>());
      h += std::string("<td>") + cell + "</td>";
    }
    h += "</tr>";
  }
  h += "</table>";
  for (const auto& [caption, image] : figures) {
    if (image.empty()) continue;
    h += "<figure><img src=\"" + base64_png(image) + "\"><figcaption>" + caption + "</figcaption></figure>";
  }
  h += "<h2>metrics.json</h2><pre>" + metrics.dump(2) + "</pre></body></html>\n";
  return h;
}

}  // namespace

void write_report(const ReportInputs& in, const fs::path& dir) {
  std::vector<ReportFigure> figures{{"Orthophoto, DEM and true labels of the UAV flight (the paper's Fig. 4)",
                                     cv::imread((in.dataset_dir / "truth/aerial/overview.png").string(), cv::IMREAD_COLOR)}};
  figures.insert(figures.end(), in.figures.begin(), in.figures.end());
  figures.push_back({"Error vs truth over time, first run", error_plot(in.errors, in.t_s)});
  fs::create_directories(dir);
  sim::write_text(dir / "index.html", html_report(in.metrics, figures));
}

}  // namespace ugvreg
