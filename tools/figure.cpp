#include "figure.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sim/aerial.hpp"
#include "sim/semantic_class.hpp"

namespace ugvreg {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

// The largest 1, 2 or 5 × 10^k that is <= `value` (> 0).
double nice_floor(double value) {
  const double p = std::pow(10.0, std::floor(std::log10(value)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * p <= value * (1 + 1e-9)) return m * p;
  return p;
}

void paste(cv::Mat& canvas, const cv::Mat& picture, int x, int y) {
  const cv::Rect where =
      cv::Rect(x, y, picture.cols, picture.rows) & cv::Rect(0, 0, canvas.cols, canvas.rows);
  if (where.area() > 0)
    picture(cv::Rect(where.x - x, where.y - y, where.width, where.height)).copyTo(canvas(where));
}

}  // namespace

cv::Mat vertical_text(const std::string& text, double size) {
  cv::Mat line(20, text_width(text, size) + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  put_text(line, text, {2, 15}, size);
  cv::Mat turned;
  cv::rotate(line, turned, cv::ROTATE_90_COUNTERCLOCKWISE);
  return turned;
}

int text_width(const std::string& text, double size) {
  int baseline = 0;
  return cv::getTextSize(text, kFont, size, 1, &baseline).width;
}

int put_text(cv::Mat& image, const std::string& text, cv::Point origin, double size,
             const cv::Scalar& colour) {
  cv::putText(image, text, origin, kFont, size, colour, 1, cv::LINE_AA);
  return text_width(text, size);
}

double nice_ceil(double value) {
  const double p = std::pow(10.0, std::floor(std::log10(value)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= value * (1 - 1e-9)) return m * p;
  return 10.0 * p;
}

std::vector<double> nice_ticks(double lo, double hi, int count) {
  if (!std::isfinite(lo) || !std::isfinite(hi) || hi < lo) return {};
  if (hi == lo) return {lo};
  const double step = nice_ceil((hi - lo) / std::max(1, count));
  std::vector<double> out;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + 1e-9 * step; k += 1.0)
    out.push_back(k * step + 0.0);
  return out;
}

std::string tick_label(double value, double step) {
  const int decimals =
      step > 0 ? std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9))) : 3;
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  std::string s = text;
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-') s.erase(0, 1);  // no "-0"
  return s;
}

// --- Colour bars -----------------------------------------------------------------------------

ColourScale scale_of(const cv::Mat& values, const cv::Mat& mask, std::string title, int colormap) {
  ColourScale scale{0.0, 0.0, std::move(title), colormap};
  bool any = false;
  for (int r = 0; r < values.rows; ++r)
    for (int c = 0; c < values.cols; ++c) {
      const float v = values.at<float>(r, c);
      if (!std::isfinite(v) || (!mask.empty() && mask.at<std::uint8_t>(r, c) == 0)) continue;
      scale.lo = any ? std::min(scale.lo, double(v)) : v;
      scale.hi = any ? std::max(scale.hi, double(v)) : v;
      any = true;
    }
  return scale;
}

cv::Mat apply_scale(const cv::Mat& values, const ColourScale& scale) {
  const double span = scale.hi > scale.lo ? scale.hi - scale.lo : 1.0;
  cv::Mat index;
  values.convertTo(index, CV_8U, 255.0 / span, -255.0 * scale.lo / span);  // saturates at the ends
  cv::Mat colour;
  cv::applyColorMap(index, colour, scale.colormap);
  return colour;
}

std::vector<BarLabel> colour_bar_labels(const ColourScale& s) {
  if (!(s.hi > s.lo)) return {{s.lo, tick_label(s.lo, 0.001)}};
  const std::vector<double> ticks = nice_ticks(s.lo, s.hi, 5);
  const double step = ticks.size() > 1 ? ticks[1] - ticks[0] : nice_ceil(s.hi - s.lo);
  std::vector<BarLabel> out{{s.hi, tick_label(s.hi, step / 10)}};  // the ends one decimal finer
  for (auto it = ticks.rbegin(); it != ticks.rend(); ++it)
    if (std::min(s.hi - *it, *it - s.lo) > 0.12 * (s.hi - s.lo))
      out.push_back({*it, tick_label(*it, step)});
  out.push_back({s.lo, tick_label(s.lo, step / 10)});
  return out;
}

cv::Mat colour_bar(const ColourScale& scale, int height_px) {
  const std::vector<BarLabel> labels = colour_bar_labels(scale);
  int label_w = 0;
  for (const BarLabel& l : labels) label_w = std::max(label_w, text_width(l.text, 0.4));
  const int width =
      std::max(kBarLeft + kBarWidth + 8 + label_w, text_width(scale.title, 0.45)) + 12;
  const int top = kBarTop, bottom = std::max(top + 1, height_px - kBarBottom - 1);
  cv::Mat bar(bottom + kBarBottom + 1, width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat column(bottom - top + 1, 1, CV_32F);
  for (int r = 0; r < column.rows; ++r)
    column.at<float>(r) =
        static_cast<float>(scale.hi - (scale.hi - scale.lo) * r / std::max(1, column.rows - 1));
  cv::Mat colours = apply_scale(column, scale);
  cv::resize(colours, colours, {kBarWidth, column.rows}, 0, 0, cv::INTER_NEAREST);
  colours.copyTo(bar(cv::Rect(kBarLeft, top, kBarWidth, column.rows)));
  cv::rectangle(bar, {kBarLeft - 1, top - 1}, {kBarLeft + kBarWidth, bottom + 1}, {0, 0, 0});
  const double span = scale.hi > scale.lo ? scale.hi - scale.lo : 1.0;
  for (const BarLabel& l : labels) {
    const int y = top + static_cast<int>(std::lround((scale.hi - l.value) / span * (bottom - top)));
    cv::line(bar, {kBarLeft + kBarWidth, y}, {kBarLeft + kBarWidth + 4, y}, {0, 0, 0});
    put_text(bar, l.text, {kBarLeft + kBarWidth + 7, y + 5}, 0.4);
  }
  put_text(bar, scale.title, {6, 18});
  return bar;
}

// --- Class legend ----------------------------------------------------------------------------

std::vector<int> classes_present(const cv::Mat& labels) {
  bool seen[256] = {};
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) seen[labels.at<std::uint8_t>(r, c)] = true;
  std::vector<int> out;
  for (int id = 0; id < 256; ++id)
    if (seen[id]) out.push_back(id);
  return out;
}

cv::Mat class_legend(const std::vector<int>& classes, const std::string& title) {
  std::vector<std::string> names;
  int width = text_width(title, 0.45);
  for (int id : classes) {
    names.push_back(id < sim::kNumSemanticClasses
                        ? std::string(sim::class_info(static_cast<sim::SemanticClass>(id)).name)
                        : "unknown id " + std::to_string(id));
    width = std::max(width, 36 + text_width(names.back(), 0.45));
  }
  cv::Mat legend(kLegendRow * static_cast<int>(classes.size() + 1), width + 12, CV_8UC3,
                 cv::Scalar(255, 255, 255));
  put_text(legend, title, {6, 16});
  for (std::size_t i = 0; i < classes.size(); ++i) {
    const int y = kLegendRow * static_cast<int>(i + 1);
    const cv::Mat id(1, 1, CV_8U, cv::Scalar(classes[i]));
    const cv::Vec3b colour = sim::label_colours(id).at<cv::Vec3b>(0, 0);
    cv::rectangle(legend, {8, y + 4}, {27, y + kLegendRow - 5},
                  cv::Scalar(colour[0], colour[1], colour[2]), cv::FILLED);
    cv::rectangle(legend, {7, y + 3}, {28, y + kLegendRow - 4}, {90, 90, 90});
    put_text(legend, names[i], {36, y + 16});
  }
  return legend;
}

cv::Mat line_legend(const std::vector<std::pair<std::string, cv::Scalar>>& entries,
                    const std::string& title) {
  int width = text_width(title, 0.45);
  for (const auto& e : entries) width = std::max(width, 44 + text_width(e.first, 0.45));
  cv::Mat legend(kBarTop + kLegendRow * static_cast<int>(entries.size()), width + 12, CV_8UC3,
                 cv::Scalar(255, 255, 255));
  put_text(legend, title, {6, 18});
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const int y = kBarTop + kLegendRow * static_cast<int>(i) + kLegendRow / 2;
    cv::line(legend, {8, y}, {36, y}, {60, 60, 60}, 5,
             cv::LINE_AA);  // outlined, so that white shows
    cv::line(legend, {8, y}, {36, y}, entries[i].second, 3, cv::LINE_AA);
    put_text(legend, entries[i].first, {44, y + 5});
  }
  return legend;
}

// --- Map axes and scale bars -----------------------------------------------------------------

std::vector<AxisTick> map_x_ticks(const MapView& v, int count) {
  const double west = v.grid.origin_x_m, east = west + v.grid.width_px * v.grid.resolution_m;
  std::vector<AxisTick> out;
  for (double x : nice_ticks(west, east, count)) out.push_back({x, (x - west) * v.px_per_m()});
  return out;
}

std::vector<AxisTick> map_y_ticks(const MapView& v, int count) {
  const double north = v.grid.origin_y_m, south = north - v.grid.height_px * v.grid.resolution_m;
  std::vector<AxisTick> out;
  for (double y : nice_ticks(south, north, count)) out.push_back({y, (north - y) * v.px_per_m()});
  return out;
}

double scale_bar_m(double px_per_m, int max_px) {
  return nice_floor(std::max(1, max_px) / px_per_m);
}

void draw_scale_bar(cv::Mat& picture, double px_per_m) {
  const double length_m = scale_bar_m(px_per_m, picture.cols / 4);
  const int length_px = static_cast<int>(std::lround(length_m * px_per_m));
  const std::string label = tick_label(length_m, length_m) + " m";
  const int x = 12, y = picture.rows - 14;
  cv::rectangle(picture, {x - 6, y - 28},
                {x + std::max(length_px, text_width(label, 0.5)) + 6, y + 8}, {255, 255, 255},
                cv::FILLED);
  cv::rectangle(picture, {x, y - 3}, {x + length_px, y + 3}, {0, 0, 0}, cv::FILLED);
  put_text(picture, label, {x, y - 9}, 0.5);
}

cv::Mat with_map_axes(const cv::Mat& picture, const MapView& view, const std::string& title) {
  cv::Mat map = picture.clone();
  draw_scale_bar(map, view.px_per_m());
  cv::Mat out(kAxisTop + map.rows + kAxisBottom, kAxisLeft + map.cols + 24, CV_8UC3,
              cv::Scalar(255, 255, 255));
  paste(out, map, kAxisLeft, kAxisTop);
  cv::rectangle(out, {kAxisLeft - 1, kAxisTop - 1}, {kAxisLeft + map.cols, kAxisTop + map.rows},
                {0, 0, 0});
  put_text(out, title, {kAxisLeft, 19}, 0.5);
  const auto step_of = [](const std::vector<AxisTick>& t) {
    return t.size() > 1 ? t[1].value_m - t[0].value_m : 1.0;
  };
  const int below = kAxisTop + map.rows;
  const std::vector<AxisTick> x_ticks = map_x_ticks(view, std::max(2, map.cols / 110));
  for (const AxisTick& t : x_ticks) {
    const int x = kAxisLeft + static_cast<int>(std::lround(t.px));
    const std::string label = tick_label(t.value_m, step_of(x_ticks));
    cv::line(out, {x, below}, {x, below + 5}, {0, 0, 0});
    put_text(out, label, {x - text_width(label, 0.4) / 2, below + 19}, 0.4);
  }
  put_text(out, "x east (m)", {kAxisLeft + map.cols / 2 - 40, below + 38}, 0.45);
  const std::vector<AxisTick> y_ticks = map_y_ticks(view, std::max(2, map.rows / 90));
  for (const AxisTick& t : y_ticks) {
    const int y = kAxisTop + static_cast<int>(std::lround(t.px));
    const std::string label = tick_label(t.value_m, step_of(y_ticks));
    cv::line(out, {kAxisLeft - 6, y}, {kAxisLeft - 1, y}, {0, 0, 0});
    put_text(out, label, {kAxisLeft - 9 - text_width(label, 0.4), y + 5}, 0.4);
  }
  const cv::Mat y_title = vertical_text("y north (m)", 0.45);
  paste(out, y_title, 2, kAxisTop + map.rows / 2 - y_title.rows / 2);
  return out;
}

// --- Layout ----------------------------------------------------------------------------------

cv::Mat side_by_side(const std::vector<cv::Mat>& pictures, int gap_px) {
  int height = 0, width = 0;
  for (const cv::Mat& p : pictures) {
    height = std::max(height, p.rows);
    width += p.cols + (width > 0 ? gap_px : 0);
  }
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  int x = 0;
  for (const cv::Mat& p : pictures) {
    paste(out, p, x, 0);
    x += p.cols + gap_px;
  }
  return out;
}

}  // namespace ugvreg
