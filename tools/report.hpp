#pragma once
// The HTML report `ugvreg run` writes into results/report/ (docs/SCENARIOS.md, "The report"):
// index.html with Table I, the online, fault, prediction and segmentation tables from
// metrics.json, links to the files beside it, and its figures as figure-NN.png files: the aerial
// map, run's pictures, and the error over time of every variant.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pictures.hpp"

namespace ugvreg {

// A picture with its caption, shown in the order given.
struct ReportFigure {
  std::string caption;
  cv::Mat image;  // BGR; an empty image is left out
};

struct ReportInputs {
  nlohmann::json metrics;             // as written to results/metrics.json
  std::filesystem::path dataset_dir;  // the dataset run localized in (its aerial map)
  std::vector<ReportFigure> figures;  // run's pictures, after the aerial map
  std::vector<double> t_s;            // frame times (s), shared by every series
  std::vector<ErrorSeries> errors;    // one per variant
};

// A figure as the page shows it: its PNG beside index.html.
struct PageFigure {
  std::string file, caption;
  cv::Size size;  // px
};
// The page: `metrics` (metrics.json's content), the figures in order, links to `files` (names of
// files in the page's parent folder).
std::string report_html(const nlohmann::json& metrics, const std::vector<PageFigure>& figures,
                        const std::vector<std::string>& files);

// Writes `dir`/index.html and its figures (the folder is created). `dir` is results/report/: the
// page links the files of its parent folder.
void write_report(const ReportInputs& inputs, const std::filesystem::path& dir);

}  // namespace ugvreg
