#pragma once
// A hand-assembled robot log without the simulator (tests/test_real_log.cpp, test_localizer.cpp):
// two box buildings on flat ground, an L-shaped drive, HDL-32E-like scans raycast analytically,
// the DEM and orthophoto of the boxes, and a SLAM trajectory in a frame rotated by 30 deg.
#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "temp_dir.hpp"
#include "ugvreg/constants.hpp"

namespace hand_log {
namespace fs = std::filesystem;

using ugvreg::kPi;
constexpr double kRes_m = 0.34;
constexpr int kSize_px = 150;  // 51 m square; map x east [0, 51], y north [0, 51]
constexpr double kLidarHeight_m = 0.85;

struct Box {
  double x0, x1, y0, y1, height_m;
};
// Two buildings of different footprints and heights.
inline const Box kBuildings[] = {{6.0, 18.0, 30.0, 44.0, 6.0}, {31.0, 45.0, 6.0, 16.0, 4.0}};

struct TruePose {
  double x, y, yaw_rad;
};

// An L-shaped drive: east along y = 22, then north along x = 26, one frame per 2.5 m.
inline std::vector<TruePose> truth() {
  std::vector<TruePose> poses;
  for (int k = 0; k < 8; ++k) poses.push_back({8.0 + 2.5 * k, 22.0, 0.0});
  for (int k = 0; k < 7; ++k) poses.push_back({26.0, 24.5 + 2.5 * k, kPi / 2});
  return poses;
}

// Nearest hit of the ray o + t d (t > 0) with the ground z = 0 or a building, or -1.
inline double cast(const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = d.z() < 0 ? -o.z() / d.z() : -1.0;
  for (const Box& b : kBuildings) {
    const double lo[3] = {b.x0, b.y0, 0.0}, hi[3] = {b.x1, b.y1, b.height_m};
    double t0 = 0.0, t1 = 1e9;
    for (int a = 0; a < 3; ++a) {  // slab method
      if (std::abs(d[a]) < 1e-12) {
        if (o[a] < lo[a] || o[a] > hi[a]) t1 = -1.0;
        continue;
      }
      double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 <= t1 && t1 > 0 && (best < 0 || t0 < best)) best = t0;
  }
  return best;
}

// One HDL-32E-like revolution (32 beams, -30.67..10.67 deg; 0.5 deg azimuth), LiDAR frame.
inline void write_scan(const fs::path& pcd, const TruePose& p) {
  const Eigen::Vector3d origin(p.x, p.y, kLidarHeight_m);
  const Eigen::Matrix3d R_map_lidar =
      Eigen::AngleAxisd(p.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<Eigen::Vector3d> points;
  for (int ring = 0; ring < 32; ++ring) {
    const double el = (-30.67 + ring * (41.34 / 31.0)) * kPi / 180.0;
    for (int i = 0; i < 720; ++i) {
      const double az = i * 0.5 * kPi / 180.0;
      const Eigen::Vector3d d_lidar(std::cos(el) * std::cos(az), -std::cos(el) * std::sin(az),
                                    std::sin(el));
      const double t = cast(origin, R_map_lidar * d_lidar);
      if (t > 0.5 && t < 60.0) points.push_back(t * d_lidar);
    }
  }
  std::ofstream out(pcd);
  out << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " << points.size()
      << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size() << "\nDATA ascii\n";
  char line[96];
  for (const Eigen::Vector3d& q : points) {
    std::snprintf(line, sizeof line, "%.4f %.4f %.4f\n", q.x(), q.y(), q.z());
    out << line;
  }
}

// T_slam_map: the SLAM frame is rotated by 30 deg and offset from the map.
inline Eigen::Isometry2d T_slam_map() {
  Eigen::Isometry2d T = Eigen::Isometry2d::Identity();
  T.rotate(30.0 * kPi / 180.0);
  T.pretranslate(Eigen::Vector2d(5.0, -3.0));
  return T;
}

inline fs::path assemble(const fs::path& dir) {
  const fs::path sensor = dir / "sensor";
  fs::create_directories(sensor / "aerial");
  fs::create_directories(sensor / "scans");
  // DEM: top-surface height per pixel centre; orthophoto: grey ground, dark roofs.
  cv::Mat dem(kSize_px, kSize_px, CV_32F, cv::Scalar(0.0f));
  cv::Mat ortho(kSize_px, kSize_px, CV_8UC3, cv::Scalar(128, 128, 128));
  for (int r = 0; r < kSize_px; ++r) {
    for (int c = 0; c < kSize_px; ++c) {
      const double x = (c + 0.5) * kRes_m, y = kSize_px * kRes_m - (r + 0.5) * kRes_m;
      for (const Box& b : kBuildings) {
        if (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) {
          dem.at<float>(r, c) = static_cast<float>(b.height_m);
          ortho.at<cv::Vec3b>(r, c) = cv::Vec3b(40, 40, 60);
        }
      }
    }
  }
  REQUIRE(cv::imwrite((sensor / "aerial" / "dem.tiff").string(), dem));
  REQUIRE(cv::imwrite((sensor / "aerial" / "orthophoto.png").string(), ortho));
  std::ofstream(sensor / "aerial" / "map.yaml")
      << "format: ugvreg-map-1\nresolution_m: 0.34\norigin_x_m: 0.0\norigin_y_m: "
      << kSize_px * kRes_m << "\nwidth_px: " << kSize_px << "\nheight_px: " << kSize_px << "\n";
  std::ofstream(sensor / "calibration.yaml")
      << "format: ugvreg-calibration-1\n"
         "T_base_lidar: {translation_m: [0.0, 0.0, 0.85], rotation_xyzw: [0.0, 0.0, 0.0, 1.0]}\n"
         "lidar: {model: HDL-32E, rotation_hz: 10}\n";
  std::ofstream frames(sensor / "frames.csv");
  std::ofstream slam(sensor / "slam.txt");
  frames << "index,t_s,scan,image\n";
  slam << "# t x y z qx qy qz qw (T_slam_base)\n";
  const std::vector<TruePose> poses = truth();
  for (std::size_t k = 0; k < poses.size(); ++k) {
    char name[32];
    std::snprintf(name, sizeof name, "scans/%06zu.pcd", k);
    write_scan(sensor / name, poses[k]);
    frames << k << ',' << k << ".0," << name << ",\n";
    const Eigen::Vector2d p_slam = T_slam_map() * Eigen::Vector2d(poses[k].x, poses[k].y);
    const double yaw = poses[k].yaw_rad + 30.0 * kPi / 180.0;
    char row[160];
    std::snprintf(row, sizeof row, "%zu.0 %.6f %.6f 0.0 0.0 0.0 %.9f %.9f\n", k, p_slam.x(),
                  p_slam.y(), std::sin(yaw / 2), std::cos(yaw / 2));
    slam << row;
  }
  return dir;
}

// The log assembled in a fresh temporary folder, removed at the end of the scope.
struct Scratch {
  fs::path dir;
  Scratch(const std::string& test, const std::string& name) : dir(temp_path(test + "_" + name)) {
    assemble(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
};

}  // namespace hand_log
