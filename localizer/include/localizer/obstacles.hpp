#pragma once
// Obstacles from height data (paper §IV-B): the aerial DEM's ground region by region growing,
// and the UGV scan's obstacle points by the Delaunay height-step rule. Both feed the same
// descriptor function (descriptor.hpp).

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace localizer {

struct DemGroundConfig {
  double edge_step_m =
      0.5;  // a pixel is an edge if its height differs this much from a 4-neighbour
  double grow_step_m = 0.25;  // region growing joins 4-neighbours closer than this in height
  int min_region_px = 12;     // obstacle specks smaller than this inside the ground become ground
  double edge_band_px = 4.0;  // foot-of-the-step search beyond the grown region; 0 = off
  bool IsValid(std::string* why) const;
};

// The ground region of a DEM (CV_32F, metres): seeded at the pixel farthest from any edge and
// grown over 4-neighbours whose height differs by less than grow_step_m (§IV-B). Returns CV_8U,
// 255 = ground (traversable), 0 = obstacle.
// Decision (docs/METHOD.md; the paper leaves the DEM's blur open): photogrammetry smooths every
// height step over a few pixels, so growing over small steps stops about a metre short of each wall
// and canopy edge. A step blurred by a symmetric kernel is convex below its true edge and concave
// above, so within edge_band_px of where it stopped the region grows on over pixels of positive
// Laplacian (of the DEM smoothed with sigma = 1 px): its zero crossing is the edge, as in the
// Marr-Hildreth detector. (Narrow ridges, concave across, come out a pixel wider.)
// Throws ugvreg::ConfigError for an invalid config or a DEM that is not a non-empty CV_32F.
cv::Mat dem_ground_region(const cv::Mat& dem_m, const DemGroundConfig& config = {});

struct ScanObstacleConfig {
  double cell_m = 0.1;        // xy rounding before the triangulation
  double step_m = 0.2;        // obstacle if higher than a Delaunay neighbour by more than this
  double max_range_m = 40.0;  // points farther away (in xy) are ignored
  double min_range_m = 1.0;   // the robot's own body
  bool IsValid(std::string* why) const;
};

// Indices into `points_lidar` of obstacle points, ascending. Points are rounded to cell_m in
// xy; of the points sharing a cell the highest is kept and stands for the cell (all of them
// share its verdict). A cell is an obstacle if its height exceeds a neighbour's in the cells'
// Delaunay graph (delaunay.hpp: unique, unlike a triangulation of lattice points) by > step_m.
// Called per frame, so it does not validate the config (LocalizerConfig::IsValid does, once):
// its one check, ugvreg::ConfigError unless cell_m > 0 and max_range_m / cell_m < 2^22, keeps
// the lattice inside the Delaunay graph's range.
std::vector<int> scan_obstacles(const std::vector<Eigen::Vector3f>& points_lidar,
                                const ScanObstacleConfig& config = {});

// Rasterises obstacle points (xy in the LiDAR frame) into a square grid of `resolution_m`
// centred on the LiDAR, `half_size_px` cells either side of the centre cell; north-up
// convention of the map (row decreases with +y). Returns CV_8U obstacles (255) and fills
// `labels` (CV_8U, majority label per cell, kInvalidLabel where none) when `point_labels`
// is non-empty (one entry per obstacle point, 255 = unknown).
struct ScanGrid {
  cv::Mat obstacles;
  cv::Mat labels;
  cv::Mat
      lowest_z_m;  // CV_32F, per cell the lowest obstacle point's z (LiDAR frame); +inf where none
  cv::Point2d center_px;  // continuous pixel coordinates of the LiDAR origin
};
ScanGrid rasterize_scan(const std::vector<Eigen::Vector3f>& points_lidar,
                        const std::vector<int>& obstacle_indices,
                        const std::vector<std::uint8_t>& point_labels, double resolution_m,
                        int half_size_px);

}  // namespace localizer
