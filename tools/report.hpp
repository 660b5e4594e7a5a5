#pragma once
// The HTML report `ugvreg run` writes into results/report/ (docs/SCENARIOS.md, "The report"):
// Table I from metrics.json, the figures run drew, and the error over time of every variant.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ugvreg {

// One variant's error vs truth per frame (first run), for the error-over-time plot.
struct ErrorSeries {
  std::string name;
  std::vector<double> error_m;
};

// A picture with its caption, shown in the order given.
struct ReportFigure {
  std::string caption;
  cv::Mat image;  // BGR; an empty image is left out
};

struct ReportInputs {
  nlohmann::json metrics;               // as written to results/metrics.json
  std::filesystem::path dataset_dir;    // the dataset run localized in (truth/aerial/ pictures)
  std::vector<ReportFigure> figures;    // run's pictures, after the dataset's overview
  std::vector<double> t_s;              // frame times (s), shared by every series
  std::vector<ErrorSeries> errors;      // one per variant
};

// Writes `dir`/index.html (the folder is created).
void write_report(const ReportInputs& inputs, const std::filesystem::path& dir);

}  // namespace ugvreg
