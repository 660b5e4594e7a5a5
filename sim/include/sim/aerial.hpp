#pragma once
// UAV aerial products: orthophoto, DEM (height of the top surface) and true label map on one
// north-up grid, rendered top-down with OSMesa (sim::Renderer). Paper: Sec. III, the aerial map.

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

#include "sim/appearance.hpp"
#include "sim/scene.hpp"

namespace sim {

// A north-up raster. Row 0 is the north edge; pixel (c, r) has its centre at
// (origin_x_m + (c + 0.5)·resolution_m, origin_y_m − (r + 0.5)·resolution_m) in the world.
// The localizer's localizer::MapGrid is the same convention, read back from the dataset's
// aerial/map.yaml. Two types on purpose: each is its side's form of that file and carries that
// side's behaviour (here covering(), how the simulator sizes its map; there the continuous
// pixel <-> map conversions for any map a robot brings); the file (docs/DATASET.md) is the
// contract and test_dataset's round trip checks that both sides agree.
struct AerialGrid {
  double resolution_m = 0.34;  // pixel size (the paper's UAV map: 0.34 m/px)
  double origin_x_m = 0.0;     // west edge
  double origin_y_m = 0.0;     // north edge
  int width_px = 0;
  int height_px = 0;

  // The smallest grid with its north-west corner at the box's north-west corner covering `bounds`.
  static AerialGrid covering(const Eigen::AlignedBox2f& bounds, double resolution_m);
  Eigen::Vector2d pixel_centre(int c, int r) const;  // world xy (m)
};

// How the DEM departs from the true top surface, modelled on photogrammetric (dense matching)
// surface models: smoothed height steps, noise, small holes filled by interpolation.
struct DemConfig {
  bool photogrammetric = true;     // false: the exact rendered top surface
  float edge_smoothing_px = 1.5f;  // Gaussian sigma applied to the height (px); 0 = none
  float noise_sigma_m = 0.05f;     // white height noise (m)
  float hole_fraction = 0.002f;    // fraction of pixels that seed a hole, [0, 0.2]
  int hole_radius_px = 2;          // holes are discs of this radius, filled by interpolation

  bool IsValid(std::string* why = nullptr) const;
};

struct AerialProducts {
  AerialGrid grid;
  cv::Mat orthophoto;  // CV_8UC3, BGR
  cv::Mat dem_m;       // CV_32F, height of the top surface above z = 0 (m)
  cv::Mat labels;      // CV_8U, true SemanticClass of the top surface (0 = nothing)
};

// Renders the scene's bounds at `resolution_m`. Deterministic for given inputs and seed (the seed
// drives DEM noise and holes). Throws std::invalid_argument for an invalid config or appearance.
AerialProducts render_aerial(const FlatScene& scene, const Appearance& appearance,
                             double resolution_m, const DemConfig& dem = {},
                             std::uint64_t seed = 1);

// Applies the photogrammetric DEM model to an exact height map (deterministic from the seed).
cv::Mat photogrammetric_dem(const cv::Mat& height_m, const DemConfig& dem, std::uint64_t seed);

// Class ids (CV_8U) in the class table's colours (CV_8UC3, BGR); white for unknown ids.
cv::Mat label_colours(const cv::Mat& labels);

// Orthophoto | DEM (colour-mapped) | label map side by side (CV_8UC3, BGR), for a person to look
// at.
cv::Mat aerial_overview(const AerialProducts& products);

}  // namespace sim
