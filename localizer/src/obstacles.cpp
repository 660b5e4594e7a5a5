#include "localizer/obstacles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <unordered_map>

#include "localizer/delaunay.hpp"
#include "ugvreg/check.hpp"

namespace localizer {
namespace {

constexpr std::uint8_t kNoLabel = 255;
const std::array<cv::Point, 4> kNeighbours4{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}}};

cv::Mat edge_map(const cv::Mat& dem, double step) {
  cv::Mat edges(dem.size(), CV_8U, cv::Scalar(0));
  for (int r = 0; r < dem.rows; ++r) {
    for (int c = 0; c < dem.cols; ++c) {
      const float h = dem.at<float>(r, c);
      if (std::isnan(h)) {  // NoData (dataset.hpp): never ground, and it bounds what is
        edges.at<std::uint8_t>(r, c) = 255;
        continue;
      }
      for (const cv::Point& d : kNeighbours4) {
        const int rr = r + d.y, cc = c + d.x;
        if (rr >= 0 && cc >= 0 && rr < dem.rows && cc < dem.cols &&
            (std::isnan(dem.at<float>(rr, cc)) || std::abs(dem.at<float>(rr, cc) - h) > step)) {
          edges.at<std::uint8_t>(r, c) = 255;
          break;
        }
      }
    }
  }
  return edges;
}

// Breadth-first growth of `ground` (CV_8U, 255 = ground) from the pixels in `queue` over
// 4-neighbours q of p with joins(p, q).
template <typename Joins>
void grow_region(std::deque<cv::Point> queue, cv::Mat& ground, Joins joins) {
  while (!queue.empty()) {
    const cv::Point p = queue.front();
    queue.pop_front();
    for (const cv::Point& d : kNeighbours4) {
      const cv::Point q = p + d;
      if (q.x < 0 || q.y < 0 || q.x >= ground.cols || q.y >= ground.rows) continue;
      std::uint8_t& g = ground.at<std::uint8_t>(q);
      if (g == 0 && joins(p, q)) {
        g = 255;
        queue.push_back(q);
      }
    }
  }
}

// The foot-of-the-step rule of dem_ground_region(), on the grown region `ground`: a blurred step
// is convex (positive Laplacian) below its true edge and concave above it, so the region grows
// on, within band_px of where it stopped, over convex pixels.
void extend_to_step_foot(const cv::Mat& dem, double band_px, cv::Mat& ground) {
  cv::Mat smooth, curvature, distance;
  cv::GaussianBlur(dem, smooth, cv::Size(0, 0), 1.0, 1.0, cv::BORDER_REPLICATE);
  cv::Laplacian(smooth, curvature, CV_32F, 1, 1.0, 0.0, cv::BORDER_REPLICATE);
  cv::distanceTransform(ground == 0, distance, cv::DIST_L2, cv::DIST_MASK_5);
  std::vector<cv::Point> region;
  cv::findNonZero(ground, region);
  grow_region({region.begin(), region.end()}, ground, [&](const cv::Point&, const cv::Point& q) {
    return distance.at<float>(q) <= band_px && curvature.at<float>(q) > 0.0f;
  });
}

}  // namespace

bool DemGroundConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (!(edge_step_m > 0.0) || !std::isfinite(edge_step_m)) return fail("edge_step_m must be > 0");
  if (!(grow_step_m > 0.0) || !std::isfinite(grow_step_m)) return fail("grow_step_m must be > 0");
  if (min_region_px < 0) return fail("min_region_px must be >= 0");
  if (!(edge_band_px >= 0.0 && edge_band_px <= 1000.0))
    return fail("edge_band_px must be in [0, 1000]");
  return true;
}

bool ScanObstacleConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (!(cell_m > 0.0) || !std::isfinite(cell_m)) return fail("cell_m must be > 0");
  if (!(step_m > 0.0) || !std::isfinite(step_m)) return fail("step_m must be > 0");
  if (!(max_range_m > 0.0) || !std::isfinite(max_range_m)) return fail("max_range_m must be > 0");
  if (!(max_range_m / cell_m < 0.5 * kMaxLatticeCoordinate))
    return fail("max_range_m / cell_m must be below 2^22");
  if (!(min_range_m >= 0.0 && min_range_m < max_range_m))
    return fail("min_range_m must be in [0, max_range_m)");
  return true;
}

cv::Mat dem_ground_region(const cv::Mat& dem_m, const DemGroundConfig& config) {
  ugvreg::validate(config, "dem_ground_region: DemGroundConfig");
  UGVREG_EXPECTS(!dem_m.empty() && dem_m.type() == CV_32F, "needs a CV_32F DEM");
  // Seed: the pixel farthest from any edge (largest open area, almost surely ground).
  const cv::Mat edges = edge_map(dem_m, config.edge_step_m);
  cv::Mat distance;
  cv::distanceTransform(255 - edges, distance, cv::DIST_L2, 3);
  cv::Point seed;
  cv::minMaxLoc(distance, nullptr, nullptr, nullptr, &seed);

  cv::Mat ground(dem_m.size(), CV_8U, cv::Scalar(0));
  if (std::isnan(dem_m.at<float>(seed))) return ground;  // nothing but NoData and edges
  ground.at<std::uint8_t>(seed) = 255;
  grow_region({seed}, ground, [&](const cv::Point& p, const cv::Point& q) {
    return std::abs(dem_m.at<float>(q) - dem_m.at<float>(p)) < config.grow_step_m;
  });
  if (config.edge_band_px > 0.0) extend_to_step_foot(dem_m, config.edge_band_px, ground);
  // Small ground islands enclosed by obstacles (roof terraces reached over a smooth ramp,
  // noise) are not traversable from the seed anyway; the region is one component by
  // construction, so only holes need care: obstacle specks smaller than min_region_px that lie
  // inside the ground are DEM noise and become ground.
  cv::Mat obstacle = 255 - ground, labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(obstacle, labels, stats, centroids, 4);
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) < config.min_region_px)
      ground.setTo(255, (labels == k) & (dem_m == dem_m));
  }
  return ground;
}

std::vector<int> scan_obstacles(const std::vector<Eigen::Vector3f>& points_lidar,
                                const ScanObstacleConfig& config) {
  UGVREG_EXPECTS(
      config.cell_m > 0.0 && config.max_range_m / config.cell_m < 0.5 * kMaxLatticeCoordinate,
      "cell_m must be > 0 and max_range_m / cell_m below 2^22");
  // 1. Round xy to the cell size; keep the highest point per cell. Cells are found through a
  //    dense index over the square of side 2 max_range_m (a hash where that would be large).
  const double r2_max = config.max_range_m * config.max_range_m,
               r2_min = config.min_range_m * config.min_range_m;
  const int half = static_cast<int>(std::ceil(config.max_range_m / config.cell_m)) + 1,
            side = 2 * half + 1;
  const bool dense = static_cast<std::int64_t>(side) * side <= (std::int64_t{1} << 24);
  // Kept per thread between calls (2.6 MB at the defaults) and left all −1 again on return.
  thread_local std::vector<int> dense_index;
  if (dense)
    dense_index.resize(static_cast<std::size_t>(side) * static_cast<std::size_t>(side), -1);
  std::vector<std::size_t> used_slots;
  std::unordered_map<std::int64_t, int> sparse_index;
  std::vector<LatticePoint> cells;
  std::vector<float> height;
  std::vector<int> cell_of_point(points_lidar.size(), -1);
  for (std::size_t i = 0; i < points_lidar.size(); ++i) {
    const Eigen::Vector3f& p = points_lidar[i];
    const double r2 = double(p.x()) * p.x() + double(p.y()) * p.y();
    if (!p.allFinite() || r2 > r2_max || r2 < r2_min) continue;
    const auto ix = static_cast<int>(std::lround(p.x() / config.cell_m));
    const auto iy = static_cast<int>(std::lround(p.y() / config.cell_m));
    int* slot = nullptr;
    if (dense) {
      slot = &dense_index[static_cast<std::size_t>(iy + half) * static_cast<std::size_t>(side) +
                          static_cast<std::size_t>(ix + half)];
    } else {
      slot = &sparse_index.emplace((std::int64_t{ix} << 32) ^ (std::int64_t{iy} & 0xffffffff), -1)
                  .first->second;
    }
    if (*slot < 0) {
      if (dense) used_slots.push_back(static_cast<std::size_t>(slot - dense_index.data()));
      *slot = static_cast<int>(cells.size());
      cells.push_back({ix, iy});
      height.push_back(p.z());
    }
    height[static_cast<std::size_t>(*slot)] =
        std::max(height[static_cast<std::size_t>(*slot)], p.z());
    cell_of_point[i] = *slot;
  }
  for (std::size_t slot : used_slots) dense_index[slot] = -1;
  // 2. A Delaunay neighbour (delaunay.hpp: the graph, unique whatever the cells' order) lower
  //    by more than step_m makes a cell an obstacle.
  std::vector<char> is_obstacle(cells.size(), 0);
  for (const auto& [a, b] : delaunay_graph(cells)) {
    const float ha = height[static_cast<std::size_t>(a)], hb = height[static_cast<std::size_t>(b)];
    if (ha - hb > config.step_m) is_obstacle[static_cast<std::size_t>(a)] = 1;
    if (hb - ha > config.step_m) is_obstacle[static_cast<std::size_t>(b)] = 1;
  }
  std::vector<int> obstacles;
  for (std::size_t i = 0; i < points_lidar.size(); ++i)
    if (cell_of_point[i] >= 0 && is_obstacle[static_cast<std::size_t>(cell_of_point[i])])
      obstacles.push_back(static_cast<int>(i));
  return obstacles;
}

ScanGrid rasterize_scan(const std::vector<Eigen::Vector3f>& points_lidar,
                        const std::vector<int>& obstacle_indices,
                        const std::vector<std::uint8_t>& point_labels, double resolution_m,
                        int half_size_px) {
  const int size = 2 * half_size_px + 1;
  ScanGrid grid;
  grid.obstacles = cv::Mat(size, size, CV_8U, cv::Scalar(0));
  grid.lowest_z_m = cv::Mat(size, size, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  grid.center_px = cv::Point2d(half_size_px + 0.5, half_size_px + 0.5);
  const bool with_labels = !point_labels.empty();
  UGVREG_EXPECTS(!with_labels || point_labels.size() == obstacle_indices.size(),
                 "one label per obstacle point");
  std::unordered_map<int, std::array<int, 16>> votes;  // per cell: counts of labels < 16
  for (std::size_t k = 0; k < obstacle_indices.size(); ++k) {
    const Eigen::Vector3f& p = points_lidar[static_cast<std::size_t>(obstacle_indices[k])];
    const int c = static_cast<int>(std::floor(grid.center_px.x + p.x() / resolution_m));
    const int r = static_cast<int>(std::floor(grid.center_px.y - p.y() / resolution_m));
    if (c < 0 || r < 0 || c >= size || r >= size) continue;
    grid.obstacles.at<std::uint8_t>(r, c) = 255;
    float& lowest = grid.lowest_z_m.at<float>(r, c);
    lowest = std::min(lowest, p.z());
    if (with_labels && point_labels[k] < 16) votes[r * size + c][point_labels[k]] += 1;
  }
  if (with_labels) {
    grid.labels = cv::Mat(size, size, CV_8U, cv::Scalar(kNoLabel));
    for (const auto& [cell, counts] : votes) {
      int best = 0;
      for (int l = 1; l < 16; ++l) {
        if (counts[static_cast<std::size_t>(l)] > counts[static_cast<std::size_t>(best)]) best = l;
      }
      grid.labels.at<std::uint8_t>(cell / size, cell % size) = static_cast<std::uint8_t>(best);
    }
  }
  return grid;
}

}  // namespace localizer
