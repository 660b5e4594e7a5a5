#include "sim/aerial.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "sim/renderer.hpp"
#include "sim/rng.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/constants.hpp"

namespace sim {
namespace {

// Uniform in (0, 1), a pure function of (seed, stream, index): independent of evaluation order.
double unit(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const std::uint64_t h = splitmix64(splitmix64(seed ^ (stream * 0xD1B54A32D192ED03ull)) + index);
  return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53;
}

void add_noise(cv::Mat& dem, float sigma_m, std::uint64_t seed) {
  if (sigma_m <= 0.0f) return;
  for (int r = 0; r < dem.rows; ++r) {
    float* row = dem.ptr<float>(r);
    for (int c = 0; c < dem.cols; ++c) {
      const auto i = static_cast<std::uint64_t>(r) * static_cast<std::uint64_t>(dem.cols) +
                     static_cast<std::uint64_t>(c);
      const double gauss = std::sqrt(-2.0 * std::log(unit(seed, 1, i))) *
                           std::cos(ugvreg::kTwoPi * unit(seed, 2, i));
      row[c] += static_cast<float>(sigma_m * gauss);
    }
  }
}

// Discs of `radius` px around randomly chosen seed pixels (matching failures).
cv::Mat hole_mask(cv::Size size, float fraction, int radius, std::uint64_t seed) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  if (fraction <= 0.0f) return mask;
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      const auto i = static_cast<std::uint64_t>(r) * static_cast<std::uint64_t>(size.width) +
                     static_cast<std::uint64_t>(c);
      if (unit(seed, 3, i) < fraction)
        cv::circle(mask, {c, r}, radius, cv::Scalar(255), cv::FILLED);
    }
  }
  return mask;
}

// Fills masked pixels from the outside in: each sweep sets every hole pixel that has valid
// 8-neighbours to their mean (all updates of a sweep read the previous sweep: order-free).
void fill_holes(cv::Mat& dem, cv::Mat& mask) {
  std::vector<cv::Point> holes;
  cv::findNonZero(mask, holes);
  std::vector<std::pair<cv::Point, float>> filled;
  while (!holes.empty()) {
    filled.clear();
    std::vector<cv::Point> remaining;
    for (const cv::Point& p : holes) {
      float sum = 0.0f;
      int n = 0;
      for (int dr = -1; dr <= 1; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          const cv::Point q(p.x + dc, p.y + dr);
          if (q.x < 0 || q.y < 0 || q.x >= dem.cols || q.y >= dem.rows || mask.at<std::uint8_t>(q))
            continue;
          sum += dem.at<float>(q);
          ++n;
        }
      }
      if (n > 0)
        filled.emplace_back(p, sum / static_cast<float>(n));
      else
        remaining.push_back(p);
    }
    if (filled.empty()) {  // no valid pixel at all
      for (const cv::Point& p : remaining) dem.at<float>(p) = 0.0f;
      break;
    }
    for (const auto& [p, z] : filled) {
      dem.at<float>(p) = z;
      mask.at<std::uint8_t>(p) = 0;
    }
    holes.swap(remaining);
  }
}

}  // namespace

cv::Mat label_colours(const cv::Mat& labels) {
  cv::Mat lut(1, 256, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int k = 0; k < kNumSemanticClasses; ++k) {
    const ClassInfo& info = class_info(static_cast<SemanticClass>(k));
    lut.at<cv::Vec3b>(0, k) = cv::Vec3b(info.b, info.g, info.r);
  }
  cv::Mat labels3, out;
  cv::cvtColor(labels, labels3, cv::COLOR_GRAY2BGR);
  cv::LUT(labels3, lut, out);
  return out;
}

AerialGrid AerialGrid::covering(const Eigen::AlignedBox2f& bounds, double resolution_m) {
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m) || bounds.isEmpty()) {
    throw std::invalid_argument("AerialGrid::covering: empty bounds or resolution_m <= 0");
  }
  AerialGrid g;
  g.resolution_m = resolution_m;
  g.origin_x_m = bounds.min().x();
  g.origin_y_m = bounds.max().y();
  g.width_px = std::max(1, static_cast<int>(std::ceil(bounds.sizes().x() / resolution_m - 1e-6)));
  g.height_px = std::max(1, static_cast<int>(std::ceil(bounds.sizes().y() / resolution_m - 1e-6)));
  return g;
}

Eigen::Vector2d AerialGrid::pixel_centre(int c, int r) const {
  return {origin_x_m + (c + 0.5) * resolution_m, origin_y_m - (r + 0.5) * resolution_m};
}

bool DemConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why) *why = msg;
    return false;
  };
  if (!std::isfinite(edge_smoothing_px) || edge_smoothing_px < 0.0f || edge_smoothing_px > 50.0f) {
    return fail("edge_smoothing_px must be in [0, 50]");
  }
  if (!std::isfinite(noise_sigma_m) || noise_sigma_m < 0.0f || noise_sigma_m > 10.0f) {
    return fail("noise_sigma_m must be in [0, 10]");
  }
  if (!std::isfinite(hole_fraction) || hole_fraction < 0.0f || hole_fraction > 0.2f) {
    return fail("hole_fraction must be in [0, 0.2]");
  }
  if (hole_radius_px < 0 || hole_radius_px > 50) return fail("hole_radius_px must be in [0, 50]");
  return true;
}

cv::Mat photogrammetric_dem(const cv::Mat& height_m, const DemConfig& dem, std::uint64_t seed) {
  ugvreg::validate(dem, "photogrammetric_dem: invalid DemConfig");
  if (height_m.type() != CV_32F)
    throw std::invalid_argument("photogrammetric_dem: height_m must be CV_32F");
  cv::Mat out = height_m.clone();
  if (!dem.photogrammetric || out.empty()) return out;
  if (dem.edge_smoothing_px > 0.0f) {  // dense matching blurs height steps (building edges)
    cv::GaussianBlur(out, out, cv::Size(0, 0), dem.edge_smoothing_px, dem.edge_smoothing_px,
                     cv::BORDER_REPLICATE);
  }
  add_noise(out, dem.noise_sigma_m, seed);
  cv::Mat mask = hole_mask(out.size(), dem.hole_fraction, dem.hole_radius_px, seed);
  fill_holes(out, mask);
  return out;
}

AerialProducts render_aerial(const FlatScene& scene, const Appearance& appearance,
                             double resolution_m, const DemConfig& dem, std::uint64_t seed) {
  ugvreg::validate(dem, "render_aerial: invalid DemConfig");
  AerialProducts out;
  out.grid = AerialGrid::covering(scene.bounds_m, resolution_m);
  Renderer renderer(scene, appearance);
  Renderer::Ortho ortho = renderer.render_ortho(out.grid);
  out.orthophoto = ortho.rgb;
  out.labels = ortho.labels;
  out.dem_m = photogrammetric_dem(ortho.height_m, dem, seed);
  return out;
}

cv::Mat aerial_overview(const AerialProducts& products) {
  if (products.orthophoto.empty()) return {};
  double lo = 0.0, hi = 0.0;
  cv::minMaxLoc(products.dem_m, &lo, &hi);
  cv::Mat dem8, dem_colour;
  products.dem_m.convertTo(dem8, CV_8U, 255.0 / std::max(hi - lo, 1e-3),
                           -lo * 255.0 / std::max(hi - lo, 1e-3));
  cv::applyColorMap(dem8, dem_colour, cv::COLORMAP_VIRIDIS);
  const cv::Mat gap(products.orthophoto.rows, 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat out;
  cv::hconcat(std::vector<cv::Mat>{products.orthophoto, gap, dem_colour, gap,
                                   label_colours(products.labels)},
              out);
  return out;
}

}  // namespace sim
