#pragma once
// The dataset's files as `ugvreg export-mcap` reads them for a bag (bag_export_files.cpp): each is
// checked and read whole before the bag is started; errors are DatasetError naming the file.

#include <yaml-cpp/yaml.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "bag_common.hpp"
#include "ros_msgs.hpp"

namespace ugvreg::bags {

// A scan as PointCloud2. The localizer's reader checks the file first; a binary PCD then goes
// over as it is (its fields, layout and bytes are PointCloud2's), anything else as the x y z
// (intensity, ring) that reader returns.
ros::PointCloud2 scan_cloud(const fs::path& file, std::int64_t ns);

// CompressedImage's format of an image file: "png", "jpeg", or "" for another kind.
std::string image_format(const fs::path& file);

struct GpsFix {
  double t_s, lat_deg, lon_deg;
};
// truth/gps_wgs84.csv.
std::vector<GpsFix> read_gps_wgs84(const fs::path& file);

struct Estimate {
  std::size_t line = 0;
  double t_s = 0;
  std::string status;
  bool has_pose = false;
  double x = 0, y = 0, yaw = 0, cxx = 0, cxy = 0, cyy = 0, yaw_sigma = 0;
};
// The localizer's estimates.csv. A row without an estimate leaves all seven pose columns empty
// (or nan); otherwise they are finite, the covariance a covariance.
std::vector<Estimate> read_estimates(const fs::path& file);

// A TUM file's values as written (the localizer's reader normalises the quaternion; the bag
// carries the numbers themselves, so an import gives back the same doubles). The file has been
// checked by localizer::read_tum.
std::vector<std::array<double, 8>> raw_tum(const fs::path& file);

// calibration.yaml's T_base_X as written (checked by localizer::read_calibration).
RawTransform raw_calibration(const YAML::Node& calibration, const char* key);

}  // namespace ugvreg::bags
