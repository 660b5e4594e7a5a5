#include "localizer/learned_semantics.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "ugvreg/check.hpp"

namespace localizer {
namespace fs = std::filesystem;

namespace {
constexpr std::uint8_t kGroundClass = static_cast<std::uint8_t>(MatchClass::kGround);
constexpr std::uint8_t kBuildingClass = static_cast<std::uint8_t>(MatchClass::kBuilding);
}  // namespace

std::uint8_t segmenter_to_match(std::uint8_t segmented) {
  if (segmented >= 1 && segmented <= 6) return segmented;
  return segmented == kShadowLabel ? kGroundClass : kUnknownClass;
}

cv::Mat segmenter_to_match(const cv::Mat& segmented) {
  CV_Assert(segmented.type() == CV_8U);
  cv::Mat lut(1, 256, CV_8U, cv::Scalar(kUnknownClass));
  for (int c = 1; c <= 6; ++c) lut.at<std::uint8_t>(c) = static_cast<std::uint8_t>(c);
  lut.at<std::uint8_t>(kShadowLabel) = kGroundClass;
  cv::Mat out;
  cv::LUT(segmented, lut, out);
  return out;
}

namespace {

bool traversable(std::uint8_t l) {
  return l == static_cast<std::uint8_t>(MatchClass::kRoad) || l == kGroundClass ||
         l == static_cast<std::uint8_t>(MatchClass::kGrass);
}

// Decision (§IV-B says "shadow in ground regions -> ground" and leaves open which ground class):
// a shadow on the ground region takes the class of the nearest non-shadow pixel of the ground
// region labelled road, ground or grass (the surface the shadow falls on), kGround if none.
void resolve_ground_shadows(const cv::Mat& segmented, const cv::Mat& ground, cv::Mat& labels) {
  cv::Mat seeds(labels.size(), CV_8U, cv::Scalar(255));
  bool any_seed = false;
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (ground.at<std::uint8_t>(r, c) != 0 && segmented.at<std::uint8_t>(r, c) != kShadowLabel &&
          traversable(labels.at<std::uint8_t>(r, c)))
        seeds.at<std::uint8_t>(r, c) = 0, any_seed = true;
  if (!any_seed) return;
  cv::Mat distance, nearest;
  cv::distanceTransform(seeds, distance, nearest, cv::DIST_L2, cv::DIST_MASK_5,
                        cv::DIST_LABEL_PIXEL);
  std::vector<std::uint8_t> class_of_seed(labels.total() + 1, kGroundClass);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (seeds.at<std::uint8_t>(r, c) == 0)
        class_of_seed[static_cast<std::size_t>(nearest.at<int>(r, c))] =
            labels.at<std::uint8_t>(r, c);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (segmented.at<std::uint8_t>(r, c) == kShadowLabel && ground.at<std::uint8_t>(r, c) != 0)
        labels.at<std::uint8_t>(r, c) =
            class_of_seed[static_cast<std::size_t>(nearest.at<int>(r, c))];
}

}  // namespace

cv::Mat resolve_aerial_shadows(const cv::Mat& segmented, const cv::Mat& ground) {
  CV_Assert(segmented.type() == CV_8U && ground.type() == CV_8U &&
            segmented.size() == ground.size());
  cv::Mat labels = segmenter_to_match(segmented);
  // §IV-B: shadow is a training class only: building on obstacles, a ground class elsewhere.
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (segmented.at<std::uint8_t>(r, c) == kShadowLabel && ground.at<std::uint8_t>(r, c) == 0)
        labels.at<std::uint8_t>(r, c) = kBuildingClass;
  resolve_ground_shadows(segmented, ground, labels);
  return labels;
}

cv::Mat refine_aerial_labels(const cv::Mat& segmented, const cv::Mat& ground, double halo_px) {
  return correct_aerial_labels(resolve_aerial_shadows(segmented, ground), ground, halo_px);
}

namespace {
// The pixel a LiDAR point projects to (nearest pixel centre), or nullopt behind or outside the
// image.
std::optional<cv::Point> project_point(const PinholeIntrinsics& k,
                                       const Eigen::Isometry3d& T_camera_lidar,
                                       const Eigen::Vector3f& point, cv::Size image) {
  const Eigen::Vector3d p = T_camera_lidar * point.cast<double>();
  if (p.z() <= 0.1) return std::nullopt;  // as in_camera_view()
  // Integer pixel coordinates are pixel centres (docs/DATASET.md): round to the nearest.
  const double u = std::round(k.fx_px * p.x() / p.z() + k.cx_px),
               v = std::round(k.fy_px * p.y() / p.z() + k.cy_px);
  if (!(u >= 0 && v >= 0 && u < image.width && v < image.height)) return std::nullopt;
  return cv::Point(static_cast<int>(u), static_cast<int>(v));
}
}  // namespace

std::vector<std::uint8_t> project_labels(const Calibration& calibration, const PointCloud& cloud,
                                         const cv::Mat& match_labels) {
  std::vector<std::uint8_t> labels(cloud.points.size(), kUnknownClass);
  if (!calibration.camera || match_labels.empty()) return labels;
  CV_Assert(match_labels.type() == CV_8U);
  const Eigen::Isometry3d T_camera_lidar =
      calibration.T_base_camera.inverse() * calibration.T_base_lidar;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const std::optional<cv::Point> px =
        project_point(*calibration.camera, T_camera_lidar, cloud.points[i], match_labels.size());
    if (px) labels[i] = match_labels.at<std::uint8_t>(*px);
  }
  return labels;
}

LearnedSemantics::LearnedSemantics(SegmenterModel aerial, SegmenterModel ground)
    : aerial_(std::move(aerial)), ground_(std::move(ground)) {
  UGVREG_EXPECTS(aerial_.domain() == SegmentationDomain::kAerial &&
                     ground_.domain() == SegmentationDomain::kGround,
                 "LearnedSemantics needs an aerial and a ground model, in that order");
}

std::unique_ptr<LearnedSemantics> LearnedSemantics::load(const fs::path& model_dir) {
  return std::make_unique<LearnedSemantics>(SegmenterModel::load(model_dir / "aerial.yml"),
                                            SegmenterModel::load(model_dir / "ground.yml"));
}

cv::Mat LearnedSemantics::aerial_labels(const AerialMap& map, const cv::Mat& ground) const {
  return resolve_aerial_shadows(aerial_.segment(map.orthophoto), ground);
}

cv::Mat LearnedSemantics::image_labels(const cv::Mat& image) const {
  return image.empty() ? cv::Mat() : segmenter_to_match(ground_.segment(image));
}

FrameLabels LearnedSemantics::frame_labels(const SensorFrame& frame, const Calibration& calibration,
                                           const std::vector<int>& wanted) const {
  UGVREG_EXPECTS(frame.scan.has_value(), "LearnedSemantics: the frame has no scan");
  FrameLabels out;
  out.points.assign(wanted.size(), kUnknownClass);
  if (frame.image.empty()) return out;
  if (calibration.camera && (frame.image.cols != calibration.camera->width_px ||
                             frame.image.rows != calibration.camera->height_px))
    throw ugvreg::ConfigError(
        "LearnedSemantics::frame_labels: the image's size differs from the calibration's camera");
  // The pixels to label: where the wanted points land, then the bottom quarter
  // (surface_from_labels).
  std::vector<cv::Point> pixels;
  std::vector<int> slot(wanted.size(), -1);
  if (calibration.camera) {
    const Eigen::Isometry3d T_camera_lidar =
        calibration.T_base_camera.inverse() * calibration.T_base_lidar;
    for (std::size_t k = 0; k < wanted.size(); ++k) {
      const std::size_t i = static_cast<std::size_t>(wanted[k]);
      if (i >= frame.scan->points.size())
        throw std::out_of_range("LearnedSemantics::frame_labels: point index out of range");
      if (const auto px = project_point(*calibration.camera, T_camera_lidar, frame.scan->points[i],
                                        frame.image.size())) {
        slot[k] = static_cast<int>(pixels.size());
        pixels.push_back(*px);
      }
    }
  }
  const std::size_t first_bottom = pixels.size();
  const int first_row = static_cast<int>(frame.image.rows * (1.0 - kSurfaceBottomFraction));
  for (int r = first_row; r < frame.image.rows; ++r)
    for (int c = 0; c < frame.image.cols; ++c) pixels.emplace_back(c, r);
  const std::vector<std::uint8_t> segmented = ground_.segment_at(frame.image, pixels);
  for (std::size_t k = 0; k < wanted.size(); ++k)
    if (slot[k] >= 0)
      out.points[k] = segmenter_to_match(segmented[static_cast<std::size_t>(slot[k])]);
  cv::Mat bottom(frame.image.rows - first_row, frame.image.cols, CV_8U);
  for (std::size_t i = first_bottom; i < pixels.size(); ++i)
    bottom.at<std::uint8_t>(pixels[i].y - first_row, pixels[i].x) =
        segmenter_to_match(segmented[i]);
  out.surface = surface_from_labels(bottom, 1.0);
  return out;
}

}  // namespace localizer
