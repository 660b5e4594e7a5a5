#include "localizer/semantics.hpp"

#include <yaml-cpp/yaml.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "ugvreg/check.hpp"

namespace localizer {
namespace fs = std::filesystem;

std::uint8_t match_class(std::uint8_t dataset_class) {
  // Dataset ids (docs/DATASET.md): 1 road, 2 sidewalk, 3 grass, 4 building, 5 canopy, 6 trunk,
  // 7 shrub, 8 vehicle, 9 obstacle.
  static constexpr std::array<std::uint8_t, 10> kTable{kUnknownClass, 1, 2, 3, 4, 5, 5, 5, 6, 6};
  return dataset_class < kTable.size() ? kTable[dataset_class] : kUnknownClass;
}

std::uint8_t correct_label(std::uint8_t l, bool on_obstacle) {
  const auto is = [l](MatchClass c) { return l == static_cast<std::uint8_t>(c); };
  if (on_obstacle) {
    if (is(MatchClass::kRoad) || is(MatchClass::kGround))
      return static_cast<std::uint8_t>(MatchClass::kBuilding);
    if (is(MatchClass::kGrass)) return static_cast<std::uint8_t>(MatchClass::kVegetation);
  } else {
    if (is(MatchClass::kBuilding)) return static_cast<std::uint8_t>(MatchClass::kRoad);
    if (is(MatchClass::kVegetation)) return static_cast<std::uint8_t>(MatchClass::kGrass);
  }
  return l;
}

namespace {

// For every pixel, the nearest pixel (L2, 5x5 mask) where `source` is non-zero, as CV_32SC2
// (x, y); `distance` receives the distance. At least one pixel must be a source.
cv::Mat nearest_source(const cv::Mat& source, cv::Mat* distance) {
  cv::Mat labels;
  cv::distanceTransform(source == 0, *distance, labels, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  std::vector<cv::Vec2i> where(static_cast<std::size_t>(source.total()) + 1);
  for (int r = 0; r < source.rows; ++r)
    for (int c = 0; c < source.cols; ++c)
      if (source.at<std::uint8_t>(r, c) != 0)
        where[static_cast<std::size_t>(labels.at<int>(r, c))] = cv::Vec2i(c, r);
  cv::Mat nearest(source.size(), CV_32SC2);
  for (int r = 0; r < source.rows; ++r)
    for (int c = 0; c < source.cols; ++c)
      nearest.at<cv::Vec2i>(r, c) = where[static_cast<std::size_t>(labels.at<int>(r, c))];
  return nearest;
}

cv::Point at(const cv::Mat& nearest, int r, int c) {
  const cv::Vec2i p = nearest.at<cv::Vec2i>(r, c);
  return {p[0], p[1]};
}

}  // namespace

cv::Mat correct_aerial_labels(const cv::Mat& match_labels, const cv::Mat& ground, double halo_px) {
  CV_Assert(match_labels.type() == CV_8U && ground.type() == CV_8U &&
            match_labels.size() == ground.size());
  auto traversable = [](std::uint8_t l) {
    return l == static_cast<std::uint8_t>(MatchClass::kRoad) ||
           l == static_cast<std::uint8_t>(MatchClass::kGround) ||
           l == static_cast<std::uint8_t>(MatchClass::kGrass);
  };
  // The nearest obstacle-class pixel of every pixel.
  cv::Mat seeds(match_labels.size(), CV_8U, cv::Scalar(0));
  for (int r = 0; r < seeds.rows; ++r)
    for (int c = 0; c < seeds.cols; ++c) {
      const std::uint8_t l = match_labels.at<std::uint8_t>(r, c);
      if (ground.at<std::uint8_t>(r, c) == 0 && l != kUnknownClass && !traversable(l))
        seeds.at<std::uint8_t>(r, c) = 255;
    }
  cv::Mat distance(seeds.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat nearest;
  if (cv::countNonZero(seeds) > 0) nearest = nearest_source(seeds, &distance);

  cv::Mat out = match_labels.clone();
  for (int r = 0; r < out.rows; ++r) {
    for (int c = 0; c < out.cols; ++c) {
      std::uint8_t& l = out.at<std::uint8_t>(r, c);
      const bool on_obstacle = ground.at<std::uint8_t>(r, c) == 0;
      if (on_obstacle && traversable(l) && distance.at<float>(r, c) <= halo_px) {
        l = match_labels.at<std::uint8_t>(at(nearest, r, c));
      } else {
        l = correct_label(l, on_obstacle);
      }
    }
  }
  return out;
}

bool CanopyConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (!(crown_base_m >= 0.0 && crown_base_m < 100.0))
    return fail("crown_base_m must be in [0, 100)");
  if (!(lidar_max_elevation_deg > 0.0 && lidar_max_elevation_deg < 90.0))
    return fail("lidar_max_elevation_deg must be in (0, 90)");
  return true;
}

cv::Mat canopy_visible_from_m(const cv::Mat& dem_m, const cv::Mat& ground,
                              const cv::Mat& match_labels, double lidar_height_m,
                              const CanopyConfig& config) {
  CV_Assert(dem_m.type() == CV_32F && ground.type() == CV_8U && match_labels.type() == CV_8U &&
            dem_m.size() == ground.size() && dem_m.size() == match_labels.size());
  ugvreg::validate(config, "canopy_visible_from_m: CanopyConfig");
  cv::Mat visible_from(dem_m.size(), CV_32F, cv::Scalar(0.0f));
  const double reach_m = (config.crown_base_m - lidar_height_m) /
                         std::tan(config.lidar_max_elevation_deg * M_PI / 180.0);
  if (!(reach_m > 0.0) || cv::countNonZero(ground) == 0) return visible_from;
  cv::Mat distance;
  const cv::Mat nearest_ground = nearest_source(ground, &distance);
  // A crown's rim reads low in a smoothed DEM: judge each pixel by the highest point within
  // kRimPx (the DEM ground region's edge band).
  constexpr int kRimPx = 4;
  cv::Mat top, known = dem_m.clone();
  known.setTo(-std::numeric_limits<float>::infinity(),
              dem_m != dem_m);  // NoData never raises a rim
  cv::dilate(known, top,
             cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * kRimPx + 1, 2 * kRimPx + 1}));
  const auto vegetation = static_cast<std::uint8_t>(MatchClass::kVegetation);
  for (int r = 0; r < dem_m.rows; ++r)
    for (int c = 0; c < dem_m.cols; ++c) {
      if (ground.at<std::uint8_t>(r, c) != 0 || match_labels.at<std::uint8_t>(r, c) != vegetation)
        continue;
      const double above = top.at<float>(r, c) - dem_m.at<float>(at(nearest_ground, r, c));
      if (above > config.crown_base_m) visible_from.at<float>(r, c) = static_cast<float>(reach_m);
    }
  return visible_from;
}

void label_crowns(ScanGrid& grid, double lidar_height_m, const CanopyConfig& config) {
  if (grid.labels.empty() || config.crown_base_m <= lidar_height_m) return;
  CV_Assert(grid.lowest_z_m.type() == CV_32F && grid.lowest_z_m.size() == grid.labels.size());
  const auto above = static_cast<float>(config.crown_base_m - lidar_height_m);
  grid.labels.setTo(static_cast<int>(MatchClass::kVegetation), (grid.lowest_z_m > above) &
                                                                   (grid.obstacles != 0) &
                                                                   (grid.labels != kUnknownClass));
}

std::vector<bool> in_camera_view(const Calibration& calibration, const PointCloud& cloud) {
  std::vector<bool> visible(cloud.points.size(), false);
  if (!calibration.camera) return visible;
  const PinholeIntrinsics& k = *calibration.camera;
  const Eigen::Isometry3d T_camera_lidar =
      calibration.T_base_camera.inverse() * calibration.T_base_lidar;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3d p = T_camera_lidar * cloud.points[i].cast<double>();
    if (p.z() <= 0.1) continue;
    const double u = k.fx_px * p.x() / p.z() + k.cx_px, v = k.fy_px * p.y() / p.z() + k.cy_px;
    visible[i] = u >= -0.5 && v >= -0.5 && u < k.width_px - 0.5 && v < k.height_px - 0.5;
  }
  return visible;
}

std::optional<Surface> surface_from_labels(const cv::Mat& match_labels, double bottom_fraction) {
  const int first_row = static_cast<int>(match_labels.rows * (1.0 - bottom_fraction));
  long road = 0, grass = 0;
  for (int r = first_row; r < match_labels.rows; ++r) {
    for (int c = 0; c < match_labels.cols; ++c) {
      const std::uint8_t l = match_labels.at<std::uint8_t>(r, c);
      road += (l == static_cast<std::uint8_t>(MatchClass::kRoad) ||
               l == static_cast<std::uint8_t>(MatchClass::kGround));
      grass += l == static_cast<std::uint8_t>(MatchClass::kGrass);
    }
  }
  if (road == 0 && grass == 0) return std::nullopt;
  return road >= grass ? Surface::kRoad : Surface::kGrass;
}

namespace {

cv::Mat to_match_classes(const cv::Mat& dataset_labels) {
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = match_class(static_cast<std::uint8_t>(i));
  cv::Mat out;
  cv::LUT(dataset_labels, lut, out);
  return out;
}

}  // namespace

cv::Mat OracleSemantics::aerial_labels(const AerialMap& map, const cv::Mat& /*ground*/) const {
  const fs::path file = dir_ / "truth" / "aerial" / "labels.png";
  const cv::Mat labels = read_image(file, cv::IMREAD_GRAYSCALE);
  if (labels.cols != map.grid.width_px || labels.rows != map.grid.height_px)
    throw DatasetError(file, "size differs from map.yaml");
  return to_match_classes(labels);
}

namespace {

// truth/labels.yaml's learning_map: SemanticKITTI id (the .label files) -> dataset class id.
std::vector<std::uint8_t> kitti_to_dataset_class(const fs::path& file) {
  std::vector<std::uint8_t> table(65536, 0);
  try {
    const YAML::Node map = YAML::LoadFile(file.string())["learning_map"];
    if (!map || !map.IsMap())
      throw DatasetError(file, "no learning_map (SemanticKITTI id -> class)");
    for (const auto& entry : map) {
      const int id = entry.first.as<int>(), c = entry.second.as<int>();
      if (id < 0 || id > 65535 || c < 0 || c > 255)
        throw DatasetError(file, "learning_map: " + std::to_string(id) + ": " + std::to_string(c) +
                                     " out of range");
      table[static_cast<std::size_t>(id)] = static_cast<std::uint8_t>(c);
    }
  } catch (const YAML::Exception& e) {
    throw DatasetError(
        file, std::string("not readable (the oracle ablation needs the simulator's truth/): ") +
                  e.what());
  }
  return table;
}

}  // namespace

FrameLabels OracleSemantics::frame_labels(const SensorFrame& frame, const Calibration& calibration,
                                          const std::vector<int>& wanted) const {
  UGVREG_EXPECTS(frame.scan.has_value(), "OracleSemantics: the frame has no scan");
  const PointCloud& cloud = *frame.scan;
  const fs::path file = dir_ / "truth" / "labels" / (frame.name + ".label");
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw DatasetError(file, "file not found (the oracle ablation needs the simulator's truth/)");
  std::vector<std::uint32_t> raw(cloud.points.size());
  in.read(reinterpret_cast<char*>(raw.data()),
          static_cast<std::streamsize>(raw.size() * sizeof(std::uint32_t)));
  if (static_cast<std::size_t>(in.gcount()) != raw.size() * sizeof(std::uint32_t) ||
      in.peek() != EOF)
    throw DatasetError(file, "label count differs from the scan's point count");
  const std::vector<std::uint8_t> classes = kitti_to_dataset_class(dir_ / "truth" / "labels.yaml");
  const std::vector<bool> visible = in_camera_view(calibration, cloud);
  FrameLabels out;
  out.points.assign(wanted.size(), kUnknownClass);
  for (std::size_t k = 0; k < wanted.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(wanted[k]);
    if (i >= raw.size())
      throw std::out_of_range("OracleSemantics::frame_labels: point index out of range");
    if (visible[i] && !frame.image.empty()) out.points[k] = match_class(classes[raw[i] & 0xFFFFu]);
  }
  const fs::path image_labels = dir_ / "truth" / "images" / (frame.name + "_label.png");
  if (!frame.image.empty() && fs::exists(image_labels))
    out.surface =
        surface_from_labels(to_match_classes(read_image(image_labels, cv::IMREAD_GRAYSCALE)));
  return out;
}

}  // namespace localizer
