#pragma once
// Parts of the figures a person reads (docs/SCENARIOS.md, "The report"): tick values, colour
// bars with units, class legends, metre axes and scale bars around map pictures, line plots with
// labelled axes. Drawn with OpenCV on BGR images; text with cv::putText.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "localizer/dataset.hpp"

namespace ugvreg {

// Values at a step of 1, 2 or 5 × 10^k, about `count` of them, from the first multiple of the
// step at or above `lo` to the last at or below `hi`. Empty if hi < lo or either is not finite.
std::vector<double> nice_ticks(double lo, double hi, int count);
// The smallest 1, 2 or 5 × 10^k that is >= `value` (> 0).
double nice_ceil(double value);
// `value` with as many decimals as `step` needs ("12.5", "40", "0.02").
std::string tick_label(double value, double step);

// --- Colour bars -----------------------------------------------------------------------------

// A colour map from `lo` (colour 0) to `hi` (colour 255) and what it shows, with its unit.
struct ColourScale {
  double lo = 0.0, hi = 1.0;
  std::string title;                    // e.g. "DEM height (m)"
  int colormap = cv::COLORMAP_VIRIDIS;  // cv::ColormapTypes
};

// The range of the finite values of `values` (CV_32F) where `mask` (CV_8U, optional) is set.
// lo == hi == 0 if there is none.
ColourScale scale_of(const cv::Mat& values, const cv::Mat& mask, std::string title, int colormap);
// `values` mapped onto the scale's colours (CV_8UC3); values outside [lo, hi] take the end colours.
cv::Mat apply_scale(const cv::Mat& values, const ColourScale& scale);

// The labels on a colour bar, top (hi) to bottom (lo): the two ends, then the nice ticks between
// them that do not crowd an end.
struct BarLabel {
  double value;
  std::string text;
};
std::vector<BarLabel> colour_bar_labels(const ColourScale& scale);
// A vertical bar `height_px` tall (hi at the top), its labels on the right and its title above,
// on white. The bar's colours span rows kBarTop .. height_px - kBarBottom - 1, the rows of the
// map in a picture of the same height framed by with_map_axes.
inline constexpr int kBarTop = 28, kBarBottom = 44;
inline constexpr int kBarLeft = 26, kBarWidth = 18;  // the bar's columns
cv::Mat colour_bar(const ColourScale& scale, int height_px);

// --- Class legend ----------------------------------------------------------------------------

// The class ids (sim::SemanticClass values) that occur in `labels` (CV_8U), ascending.
std::vector<int> classes_present(const cv::Mat& labels);
// One row per class, in the order given: a swatch of the class's colour and its name. A row is
// kLegendRow pixels tall; its swatch fills columns 8..27 and rows 4..kLegendRow-5 of the row,
// below a kLegendRow-tall title row.
inline constexpr int kLegendRow = 22;
cv::Mat class_legend(const std::vector<int>& classes, const std::string& title);
// The same for lines: a short stroke of each colour and its name.
cv::Mat line_legend(const std::vector<std::pair<std::string, cv::Scalar>>& entries,
                    const std::string& title);

// --- Map axes and scale bars -----------------------------------------------------------------

// A picture of a map grid, drawn at `scale` picture pixels per grid pixel.
struct MapView {
  localizer::MapGrid grid;
  double scale = 1.0;
  double px_per_m() const { return scale / grid.resolution_m; }
};

// An axis tick: its value (map metres) and where it falls (picture column or row, continuous).
struct AxisTick {
  double value_m;
  double px;
};
std::vector<AxisTick> map_x_ticks(const MapView& view, int count);  // columns, map x (east)
std::vector<AxisTick> map_y_ticks(const MapView& view, int count);  // rows, map y (north)

// A scale bar's length: the longest 1, 2 or 5 × 10^k metres that fits in `max_px`.
double scale_bar_m(double px_per_m, int max_px);
// Draws a scale bar with its length in the picture's bottom-left corner.
void draw_scale_bar(cv::Mat& picture, double px_per_m);
// The picture framed by metre axes (x east below, y north on the left, labelled in map metres)
// with a title above; draws a scale bar into it first.
inline constexpr int kAxisLeft = 76, kAxisBottom = kBarBottom, kAxisTop = kBarTop;  // margins (px)
cv::Mat with_map_axes(const cv::Mat& picture, const MapView& view, const std::string& title);

// --- Layout ----------------------------------------------------------------------------------

// Pictures side by side, top-aligned, `gap_px` of white between them and below the shorter ones.
cv::Mat side_by_side(const std::vector<cv::Mat>& pictures, int gap_px = 12);
// Text turned a quarter to the left (reading bottom to top), on white.
cv::Mat vertical_text(const std::string& text, double size);
// The width (px) of `text` at font size `size`, as put_text draws it.
int text_width(const std::string& text, double size);
// Text in black on `image` at `origin` (baseline left); returns its width (px).
int put_text(cv::Mat& image, const std::string& text, cv::Point origin, double size = 0.45,
             const cv::Scalar& colour = {0, 0, 0});

}  // namespace ugvreg
