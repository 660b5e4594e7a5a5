#pragma once
// `ugvreg export-mcap` and `ugvreg import-mcap` (docs/INTEROP.md, "ROS 2 bags (MCAP)"): a dataset
// as a ROS 2 bag that Foxglove and rosbag2 open, and a ROS 2 bag as a dataset's sensor/.

#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

namespace ugvreg {

struct ExportMcapArgs {
  std::filesystem::path dataset, out,
      estimates;                     // estimates: a localizer's estimates.csv (optional)
  std::string compression = "zstd";  // zstd | lz4 | none
  bool overwrite = false;
};

struct ImportMcapArgs {
  std::filesystem::path mcap, out,
      aerial;  // aerial: a folder with map.yaml, orthophoto.png, dem.tiff (optional)
  std::string lidar_topic = "/velodyne_points";
  std::string
      camera_topic;  // empty: /camera/image_raw, else /camera/image_raw/compressed, else none
  bool camera_given = false, odom_given = false;
  std::string odom_topic = "/odom";
  std::string base_frame = "base_link";
  int every = 1;
  bool list = false, overwrite = false;
};

int cmd_export_mcap(const ExportMcapArgs& args);
int cmd_import_mcap(const ImportMcapArgs& args);

void add_mcap_commands(CLI::App& app);

}  // namespace ugvreg
