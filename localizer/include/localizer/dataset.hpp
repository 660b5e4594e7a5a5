#pragma once
// Reads a dataset's sensor/ folder (docs/DATASET.md). Nothing here knows where the data came
// from: the simulator's output and a real robot's converted logs go through the same code.
// Every reader throws DatasetError naming the file and the problem (and the line, point or pixel
// where there is one), never another exception type: a hostile or corrupt file is an error, not
// a crash, and no allocation is made that the file's own size does not justify. The limits each
// reader checks are listed in docs/DATASET.md.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "ugvreg/stamped_pose.hpp"

namespace localizer {

struct DatasetError : std::runtime_error {
  DatasetError(const std::filesystem::path& file, const std::string& problem);
};

// The raster grid of the aerial map. Pixel coordinates are continuous: pixel (c, r) covers
// [c, c+1) x [r, r+1) and its centre is (c + 0.5, r + 0.5). Row 0 is the north edge.
struct MapGrid {
  double resolution_m = 0.34;
  double origin_x_m = 0.0;  // map x of the west edge
  double origin_y_m = 0.0;  // map y of the north edge
  int width_px = 0;
  int height_px = 0;

  Eigen::Vector2d pixel_to_map(const Eigen::Vector2d& p_px) const {
    return {origin_x_m + p_px.x() * resolution_m, origin_y_m - p_px.y() * resolution_m};
  }
  Eigen::Vector2d map_to_pixel(const Eigen::Vector2d& p_map) const {
    return {(p_map.x() - origin_x_m) / resolution_m, (origin_y_m - p_map.y()) / resolution_m};
  }
};

struct AerialMap {
  MapGrid grid;
  cv::Mat orthophoto;  // CV_8UC3, BGR
  // CV_32F, metres. NaN = NoData (no height known: never ground, never traversable). The DEM
  // file's NaN pixels, its -9999 pixels and those equal to its GDAL_NODATA tag all become NaN.
  cv::Mat dem_m;
  std::filesystem::path dem_file;  // where dem_m came from (error messages); may be empty
};

struct PinholeIntrinsics {
  int width_px = 0, height_px = 0;
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
};

struct Calibration {
  Eigen::Isometry3d T_base_lidar = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  std::optional<PinholeIntrinsics> camera;  // absent: the robot has no camera
  std::optional<double> lidar_rotation_hz;  // lidar.rotation_hz; absent without a lidar section
};

struct Frame {
  int index = 0;
  double t_s = 0.0;
  std::filesystem::path scan;   // absolute
  std::filesystem::path image;  // absolute, empty if none
  std::size_t csv_line = 0;     // the frames.csv line it was read from (for error messages)
};

// One line of a TUM trajectory: the same type as the simulator's (ugvreg/stamped_pose.hpp).
using StampedPose = ugvreg::StampedPose;

// One LiDAR revolution: points in the LiDAR frame. `ring` and `intensity` are empty when the
// PCD file has no such field.
struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;
  std::vector<std::uint16_t> ring;
};

// What a robot hands the localizer each frame (localizer.hpp): the frame's LiDAR revolution
// (absent during a LiDAR blackout), its camera image (empty without one) and the SLAM pose
// T_slam_base at t_s. `name` identifies the frame in its log (the scan file's stem, e.g.
// "000042"); only the oracle ablation uses it, to find the simulator's truth.
struct SensorFrame {
  int index = 0;
  double t_s = 0.0;
  std::optional<PointCloud> scan;
  cv::Mat image;  // CV_8UC3 BGR
  StampedPose slam;
  std::string name;
};

// DATA ascii, binary or binary_compressed (PCL's LZF). Points with a non-finite x, y or z are
// PCL's "no return" and are dropped; every other point is kept, in file order.
PointCloud read_pcd(const std::filesystem::path& file);
std::vector<StampedPose> read_tum(const std::filesystem::path& file);
void write_tum(const std::filesystem::path& file, const std::vector<StampedPose>& poses);
MapGrid read_map_grid(const std::filesystem::path& map_yaml);
Calibration read_calibration(const std::filesystem::path& calibration_yaml);
cv::Mat read_image(const std::filesystem::path& file, int imread_flags);  // throws if unreadable

// The sensor/ side of a dataset, opened and validated eagerly (sizes, counts, timestamps,
// plausibility limits); scans and images are loaded on demand, an image checked against the
// camera's intrinsics.
class Dataset {
 public:
  static Dataset open(const std::filesystem::path& dir);
  // Live mode (docs/DATASET.md, "Live mode"): a dataset that a robot's logger or `ugvreg replay`
  // is still writing. The map side and calibration.yaml are read and checked as by open();
  // frames.csv and slam.txt may be missing or hold no frame yet. A last line without its newline
  // is not written yet, and a frame is there once its frames.csv row and its slam.txt pose both
  // are.
  static Dataset open_growing(const std::filesystem::path& dir);
  // Live mode: reads what has been appended to frames.csv and slam.txt since the last call (only
  // that: the cost of a call does not grow with the mission) and appends the frames that have
  // arrived; returns how many. The files may only grow: one that is replaced, shortened or whose
  // last line read has changed is a DatasetError, as is any error open() would report for the new
  // lines. Only for a dataset from open_growing() (std::logic_error otherwise).
  std::size_t refresh();

  const std::filesystem::path& dir() const { return dir_; }
  const AerialMap& aerial() const { return aerial_; }
  const Calibration& calibration() const { return calibration_; }
  const std::vector<Frame>& frames() const { return frames_; }
  const std::vector<StampedPose>& slam() const { return slam_; }  // one per frame, T_slam_base

  PointCloud load_scan(std::size_t frame) const;
  cv::Mat load_image(std::size_t frame) const;  // empty if the frame has none
  // The frame as the localizer takes it: scan (absent where frames.csv names none), image
  // (not read unless with_image: RANGE needs none), SLAM pose.
  SensorFrame load_frame(std::size_t frame, bool with_image = true) const;

 private:
  std::filesystem::path dir_;
  AerialMap aerial_;
  Calibration calibration_;
  std::vector<Frame> frames_;
  std::vector<StampedPose> slam_;
  // Live mode: how far refresh() has read frames.csv and slam.txt, and what it has read ahead.
  struct GrowingFile {
    bool exists = false;
    std::uintmax_t size = 0, inode = 0;
    std::int64_t mtime_ns = 0;
    std::uintmax_t offset = 0;  // bytes read: complete lines only
    std::size_t lines = 0;      // lines read
    std::string last_line;      // the last line read, with its newline: it must still be there
  };
  bool growing_ = false;
  GrowingFile frames_file_, slam_file_;
  std::vector<Frame> rows_ahead_;         // frames.csv rows whose slam.txt pose has not come yet
  std::vector<StampedPose> poses_ahead_;  // slam.txt poses whose row has not come yet
  void read_map_side();
};

}  // namespace localizer
