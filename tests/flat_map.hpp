#pragma once
// Test helper: the map side of a hand-made dataset (docs/DATASET.md): a flat DEM and a grey
// orthophoto of 40 x 40 px at 0.5 m (map x [0, 20], y [0, 20]) and a calibration with the
// LiDAR 0.8 m above the base. frames.csv, slam.txt and the scans are left to the test.

#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "command.hpp"

inline std::filesystem::path write_flat_map_side(const std::filesystem::path& d) {
  cli::write(d / "sensor/aerial/map.yaml",
             "format: ugvreg-map-1\nresolution_m: 0.5\norigin_x_m: 0\norigin_y_m: 20\nwidth_px: "
             "40\nheight_px: 40\n");
  cli::write(d / "sensor/calibration.yaml",
             "format: ugvreg-calibration-1\nT_base_lidar: {translation_m: [0, 0, 0.8], "
             "rotation_xyzw: [0, 0, 0, 1]}\n");
  cv::imwrite((d / "sensor/aerial/orthophoto.png").string(),
              cv::Mat(40, 40, CV_8UC3, cv::Scalar(90, 90, 90)));
  cv::imwrite((d / "sensor/aerial/dem.tiff").string(), cv::Mat(40, 40, CV_32F, cv::Scalar(0.0f)));
  return d;
}
