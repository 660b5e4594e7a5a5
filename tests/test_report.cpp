// The report's figure parts and page (tools/figure.hpp, pictures.hpp, report.hpp): what can be
// checked without a browser. tests/report_check/run.sh loads a whole report in Chromium.

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "figure.hpp"
#include "pictures.hpp"
#include "report.hpp"
#include "sim/aerial.hpp"
#include "temp_dir.hpp"

using namespace ugvreg;
using json = nlohmann::json;

namespace {

bool is_nice_step(double step) {
  const double p = std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (std::abs(step - m * p) < 1e-9 * step) return true;
  return false;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos;
       at = text.find(what, at + what.size()))
    ++n;
  return n;
}

cv::Vec3b colormap_colour(int index, int colormap) {
  cv::Mat one(1, 1, CV_8U, cv::Scalar(index)), colour;
  cv::applyColorMap(one, colour, colormap);
  return colour.at<cv::Vec3b>(0, 0);
}

}  // namespace

TEST_CASE("nice ticks: evenly spaced at 1, 2 or 5 times a power of ten, covering the range") {
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{
           {0, 40}, {-3.7, 12.2}, {1.37, 23.81}, {100, 100.9}, {-250, -20}}) {
    const std::vector<double> t = nice_ticks(lo, hi, 5);
    INFO(lo << " .. " << hi);
    REQUIRE(t.size() >= 2);
    const double step = t[1] - t[0];
    CHECK(is_nice_step(step));
    CHECK(t.size() <= 6);
    CHECK(t.front() >= lo - 1e-9);
    CHECK(t.front() - lo < step);
    CHECK(t.back() <= hi + 1e-9);
    CHECK(hi - t.back() < step);
    for (std::size_t i = 1; i < t.size(); ++i) CHECK(t[i] - t[i - 1] == Approx(step));
  }
  CHECK(nice_ticks(2, 1, 5).empty());
  CHECK(tick_label(12.5, 0.5) == "12.5");
  CHECK(tick_label(40, 10) == "40");
  CHECK(tick_label(-0.0001, 0.1) == "0.0");
}

TEST_CASE(
    "colour bar: the end labels are the data's minimum and maximum, drawn in the end colours") {
  cv::Mat dem(20, 30, CV_32F, cv::Scalar(5.0f));
  dem.at<float>(3, 4) = 1.37f;
  dem.at<float>(17, 20) = 23.81f;
  dem.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();  // NoData: not part of the range
  dem.at<float>(9, 9) = 99.0f;                                    // masked out below
  cv::Mat mask(dem.size(), CV_8U, cv::Scalar(255));
  mask.at<std::uint8_t>(9, 9) = 0;
  const ColourScale scale = scale_of(dem, mask, "height (m)", cv::COLORMAP_VIRIDIS);
  CHECK(scale.lo == Approx(1.37));
  CHECK(scale.hi == Approx(23.81));
  const std::vector<BarLabel> labels = colour_bar_labels(scale);
  REQUIRE(labels.size() >= 3);
  CHECK(std::stod(labels.front().text) == Approx(23.81).margin(0.05));  // shown to the step's tenth
  CHECK(std::stod(labels.back().text) == Approx(1.37).margin(0.05));
  for (std::size_t i = 1; i < labels.size(); ++i)
    CHECK(labels[i].value < labels[i - 1].value);  // top to bottom
  const cv::Mat bar = colour_bar(scale, 300);
  REQUIRE(bar.rows == 300);
  const int x = kBarLeft + kBarWidth / 2;
  CHECK(bar.at<cv::Vec3b>(kBarTop, x) == colormap_colour(255, cv::COLORMAP_VIRIDIS));
  CHECK(bar.at<cv::Vec3b>(300 - kBarBottom - 1, x) == colormap_colour(0, cv::COLORMAP_VIRIDIS));
  // The mapping the pictures use puts the extreme values at the bar's end colours.
  const cv::Mat colours = apply_scale(dem, scale);
  CHECK(colours.at<cv::Vec3b>(17, 20) == colormap_colour(255, cv::COLORMAP_VIRIDIS));
  CHECK(colours.at<cv::Vec3b>(3, 4) == colormap_colour(0, cv::COLORMAP_VIRIDIS));
}

TEST_CASE("class legend: exactly the classes present, each swatch in its class colour") {
  cv::Mat labels(40, 40, CV_8U, cv::Scalar(3));
  labels(cv::Rect(0, 0, 10, 10)).setTo(1);
  labels.at<std::uint8_t>(39, 39) = 8;
  const std::vector<int> classes = classes_present(labels);
  CHECK(classes == std::vector<int>{1, 3, 8});
  const cv::Mat legend = class_legend(classes, "class");
  CHECK(legend.rows == kLegendRow * 4);
  for (std::size_t i = 0; i < classes.size(); ++i) {
    const cv::Mat id(1, 1, CV_8U, cv::Scalar(classes[i]));
    CHECK(legend.at<cv::Vec3b>(kLegendRow * static_cast<int>(i + 1) + kLegendRow / 2, 16) ==
          sim::label_colours(id).at<cv::Vec3b>(0, 0));
  }
  // The labels RANGE-SEMANTIC matches against (MatchClass 1..6) as dataset classes.
  cv::Mat match(1, 6, CV_8U);
  for (int m = 0; m < 6; ++m) match.at<std::uint8_t>(m) = static_cast<std::uint8_t>(m + 1);
  CHECK(classes_present(match_labels_as_classes(match)) == std::vector<int>{1, 2, 3, 4, 5, 8});
}

TEST_CASE("map labels picture: its legend lists exactly the classes of either panel") {
  const ScopedTempDir scratch("test_report");
  const std::filesystem::path& dir = scratch.path;
  std::filesystem::create_directories(
      dir / "truth/aerial");                    // no sensor/aerial/map.yaml: panels without axes
  cv::Mat match(30, 40, CV_8U, cv::Scalar(1));  // MatchClass 1 (road)
  match(cv::Rect(0, 0, 5, 5)).setTo(6);         // MatchClass 6 (object: vehicle, 8)
  cv::Mat truth(30, 40, CV_8U, cv::Scalar(3));  // grass
  truth.at<std::uint8_t>(29, 39) = 4;           // building
  REQUIRE(cv::imwrite((dir / "truth/aerial/labels.png").string(), truth));
  const cv::Mat picture = map_labels_picture(match, dir / "truth/aerial/labels.png");
  const std::vector<int> expected{1, 3, 4, 8};
  const int x = 2 * (40 + 12);  // the legend, after both panels and their gaps
  REQUIRE(picture.cols > x + 30);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const cv::Mat id(1, 1, CV_8U, cv::Scalar(expected[i]));
    CHECK(picture.at<cv::Vec3b>(kLegendRow * static_cast<int>(i + 1) + kLegendRow / 2, x + 16) ==
          sim::label_colours(id).at<cv::Vec3b>(0, 0));
  }
  const int below =
      kLegendRow * static_cast<int>(expected.size() + 1) + kLegendRow / 2;  // no fifth row
  CHECK(
      (below >= picture.rows || picture.at<cv::Vec3b>(below, x + 16) == cv::Vec3b(255, 255, 255)));
}

TEST_CASE(
    "map axes: each tick label is the map coordinate of the pixel it marks, and the scale bar "
    "fits") {
  localizer::MapGrid grid;
  grid.resolution_m = 0.5;
  grid.origin_x_m = 103.0;
  grid.origin_y_m = 251.0;
  grid.width_px = 300;
  grid.height_px = 200;
  const MapView view{grid, 2.0};
  const std::vector<AxisTick> xs = map_x_ticks(view, 5), ys = map_y_ticks(view, 5);
  REQUIRE(xs.size() >= 3);
  REQUIRE(ys.size() >= 3);
  for (const AxisTick& t : xs) {
    CHECK(grid.pixel_to_map({t.px / view.scale, 0.0}).x() == Approx(t.value_m));
    CHECK(t.px >= 0);
    CHECK(t.px <= grid.width_px * view.scale);
  }
  for (const AxisTick& t : ys) {
    CHECK(grid.pixel_to_map({0.0, t.px / view.scale}).y() == Approx(t.value_m));
    CHECK(t.px >= 0);
    CHECK(t.px <= grid.height_px * view.scale);
  }
  for (const auto& [px_per_m, max_px] :
       std::vector<std::pair<double, int>>{{4.0, 150}, {0.3, 200}, {12.0, 90}}) {
    const double m = scale_bar_m(px_per_m, max_px);
    CHECK(is_nice_step(m));
    CHECK(m * px_per_m <= max_px);
    CHECK(m * px_per_m >=
          max_px / 2.5 - 1e-9);  // else the next nice length (at most 2.5 times longer) would fit
  }
  const cv::Mat framed =
      with_map_axes(cv::Mat(400, 600, CV_8UC3, cv::Scalar(0, 0, 0)), view, "title");
  CHECK(framed.rows == kAxisTop + 400 + kAxisBottom);
  CHECK(framed.at<cv::Vec3b>(kAxisTop + 10, kAxisLeft + 300) ==
        cv::Vec3b(0, 0, 0));  // the map itself, untouched
}

TEST_CASE(
    "error axis: it covers every value unless outliers would squash the rest, then it counts "
    "them") {
  std::vector<ErrorSeries> series{{"A", {}}, {"B", {}}};
  for (int k = 0; k < 100; ++k) {
    series[0].error_m.push_back(0.3 * k);  // up to 29.7 m, spread out: nothing stands out
    series[1].error_m.push_back(1.0 + 0.01 * k);
  }
  const ErrorAxis fit = error_axis(series);
  CHECK(fit.clipped == 0);
  CHECK(fit.y_max_m >= 29.7);
  CHECK(fit.max_m == Approx(29.7));
  // A kidnapping: three frames 180 m off while the rest stays under 3 m.
  for (double& e : series[0].error_m) e = std::fmod(e, 3.0);
  series[0].error_m[50] = series[0].error_m[51] = 180.0;
  series[1].error_m[10] = 150.0;
  const ErrorAxis clip = error_axis(series);
  CHECK(clip.max_m == Approx(180.0));
  CHECK(clip.y_max_m < 150.0);
  CHECK(clip.y_max_m >= 3.0);
  int above = 0;
  for (const ErrorSeries& s : series)
    for (double e : s.error_m) above += e > clip.y_max_m ? 1 : 0;
  CHECK(clip.clipped == above);
  CHECK(clip.clipped == 3);
  // The plot says so in its top strip (dark red text), and only then.
  std::vector<double> t_s(100);
  for (int k = 0; k < 100; ++k) t_s[static_cast<std::size_t>(k)] = k;
  const auto has_note = [](const cv::Mat& plot) {
    for (int r = 0; r < 28; ++r)
      for (int c = 0; c < plot.cols; ++c) {
        const cv::Vec3b p = plot.at<cv::Vec3b>(r, c);
        if (p[2] > 100 && p[0] < 60 && p[1] < 60) return true;
      }
    return false;
  };
  CHECK(has_note(error_plot(series, t_s, clip, {})));
  CHECK_FALSE(has_note(error_plot(series, t_s, error_axis({{"C", {1.0, 2.0, 3.0}}}), {})));
}

namespace {

// metrics.json as run writes it: the paper tracker's variants over `runs` seeds, the grid's once.
json fake_metrics(int runs, bool full_differs) {
  json m = {{"scenario", "unit"},
            {"runs", runs},
            {"frames", 10},
            {"semantics", "oracle"},
            {"faults", json::array()}};
  const auto variant = [](std::vector<double> truth, double se) {
    double mean = 0;
    for (double v : truth) mean += v / static_cast<double>(truth.size());
    return json{{"mean_truth_m", mean},   {"stderr_truth_m", se}, {"runs_truth_m", truth},
                {"mean_gps_m", mean + 3}, {"stderr_gps_m", se},   {"runs_gps_m", truth}};
  };
  const std::vector<double> online{4.0, 5.0, 6.0}, full{2.5, 2.5, full_differs ? 2.6 : 2.5};
  for (const char* v : {"RANGE", "RANGE-SEMANTIC"}) m["variants"][v] = variant(online, 0.577);
  for (const char* v : {"RANGE-FULL", "RANGE-SEMANTIC-FULL"})
    m["variants"][v] = variant(full, full_differs ? 0.033 : 0.0);
  for (const char* v :
       {"RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC-GRID", "RANGE-SEMANTIC-GRID-FULL"})
    m["variants"][v] = variant({1.25}, 0.0);
  m["variants"]["RANGE-SEMANTIC-GRID-FULL"] = variant({0.75}, 0.0);
  return m;
}

}  // namespace

TEST_CASE(
    "report page: Table I in the paper's layout, marks and notes only where they apply, "
    "metrics.json linked") {
  const std::string page =
      report_html(fake_metrics(3, false), {{"figure-01.png", "a caption & more", {640, 480}}},
                  {"RANGE_estimates.csv", "metrics.json"});
  // Eight columns under two trackers, in the paper's order.
  CHECK(page.find("colspan=\"4\">paper tracker") != std::string::npos);
  CHECK(page.find("colspan=\"4\">grid tracker") != std::string::npos);
  CHECK(page.find("<th>RANGE</th><th>RANGE-FULL</th><th>RANGE-SEMANTIC</"
                  "th><th>RANGE-SEMANTIC-FULL</th><th>RANGE-GRID</th>") != std::string::npos);
  // The FULL columns, identical over the runs: marked in both rows and explained once.
  CHECK(count(page, "&plusmn; 0.000&nbsp;*") == 4);
  CHECK(count(page, "deterministic given the observations") == 1);
  CHECK(count(page, "5.000 &plusmn; 0.577</td>") ==
        2);  // the online columns: mean ± standard error
  CHECK(count(page, "8.000 &plusmn; 0.577</td>") == 2);  // and vs GPS
  CHECK(count(page, "&nbsp;&dagger;") == 8);             // one run of the grid tracker
  CHECK(page.find("<td class=\"best\">0.750") != std::string::npos);
  CHECK(count(page, "class=\"best\"") == 2);  // one per row
  // Linked, not dumped.
  CHECK(page.find("<a href=\"../metrics.json\">metrics.json</a>") != std::string::npos);
  CHECK(page.find("\"runs_truth_m\"") == std::string::npos);
  CHECK(page.find("<img src=\"figure-01.png\" width=\"640\" height=\"480\"") != std::string::npos);
  CHECK(page.find("a caption &amp; more") != std::string::npos);
  // FULL runs that differ get their standard error and no note.
  const std::string differs = report_html(fake_metrics(3, true), {}, {});
  CHECK(count(differs, "0.000&nbsp;*") == 0);
  CHECK(count(differs, "deterministic given the observations") == 0);
  CHECK(count(differs, "&plusmn; 0.033</td>") == 4);
}
