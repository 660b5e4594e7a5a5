#include "localizer/learned_semantics.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace localizer {
namespace fs = std::filesystem;

namespace {
constexpr std::uint8_t kGroundClass = static_cast<std::uint8_t>(MatchClass::kGround);
constexpr std::uint8_t kBuildingClass = static_cast<std::uint8_t>(MatchClass::kBuilding);
}  // namespace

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
  cv::distanceTransform(seeds, distance, nearest, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
  std::vector<std::uint8_t> class_of_seed(labels.total() + 1, kGroundClass);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (seeds.at<std::uint8_t>(r, c) == 0) class_of_seed[static_cast<std::size_t>(nearest.at<int>(r, c))] = labels.at<std::uint8_t>(r, c);
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (segmented.at<std::uint8_t>(r, c) == kShadowLabel && ground.at<std::uint8_t>(r, c) != 0)
        labels.at<std::uint8_t>(r, c) = class_of_seed[static_cast<std::size_t>(nearest.at<int>(r, c))];
}

}  // namespace

cv::Mat refine_aerial_labels(const cv::Mat& segmented, const cv::Mat& ground, double halo_px) {
  CV_Assert(segmented.type() == CV_8U && ground.type() == CV_8U && segmented.size() == ground.size());
  cv::Mat labels = segmenter_to_match(segmented);
  // §IV-B: shadow is a training class only: building on obstacles, a ground class elsewhere.
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c)
      if (segmented.at<std::uint8_t>(r, c) == kShadowLabel && ground.at<std::uint8_t>(r, c) == 0)
        labels.at<std::uint8_t>(r, c) = kBuildingClass;
  resolve_ground_shadows(segmented, ground, labels);
  return correct_aerial_labels(labels, ground, halo_px);
}

std::vector<std::uint8_t> project_labels(const Calibration& calibration, const PointCloud& cloud, const cv::Mat& match_labels) {
  std::vector<std::uint8_t> labels(cloud.points.size(), kUnknownClass);
  if (!calibration.camera || match_labels.empty()) return labels;
  CV_Assert(match_labels.type() == CV_8U);
  const PinholeIntrinsics& k = *calibration.camera;
  const Eigen::Isometry3d T_camera_lidar = calibration.T_base_camera.inverse() * calibration.T_base_lidar;
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3d p = T_camera_lidar * cloud.points[i].cast<double>();
    if (p.z() <= 0.1) continue;  // as in_camera_view()
    // Integer pixel coordinates are pixel centres (docs/DATASET.md): round to the nearest.
    const long u = std::lround(k.fx_px * p.x() / p.z() + k.cx_px), v = std::lround(k.fy_px * p.y() / p.z() + k.cy_px);
    if (u < 0 || v < 0 || u >= match_labels.cols || v >= match_labels.rows) continue;
    labels[i] = match_labels.at<std::uint8_t>(static_cast<int>(v), static_cast<int>(u));
  }
  return labels;
}

LearnedSemantics::LearnedSemantics(SegmenterModel aerial, SegmenterModel ground, LearnedSemanticsConfig config)
    : aerial_(std::move(aerial)), ground_(std::move(ground)), config_(config) {
  if (aerial_.domain() != SegmentationDomain::kAerial || ground_.domain() != SegmentationDomain::kGround)
    throw std::invalid_argument("LearnedSemantics: needs an aerial and a ground model, in that order");
}

std::unique_ptr<LearnedSemantics> LearnedSemantics::load(const fs::path& model_dir, LearnedSemanticsConfig config) {
  return std::make_unique<LearnedSemantics>(SegmenterModel::load(model_dir / "aerial.yml"), SegmenterModel::load(model_dir / "ground.yml"), config);
}

cv::Mat LearnedSemantics::aerial_labels(const Dataset& dataset) const {
  const AerialMap& map = dataset.aerial();
  const cv::Mat segmented = aerial_.segment(map.orthophoto);
  return refine_aerial_labels(segmented, dem_ground_region(map.dem_m, config_.dem_ground), config_.halo_px);
}

cv::Mat LearnedSemantics::image_labels(const Dataset& dataset, std::size_t frame) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!cached_dataset_.empty() && cached_dataset_ == dataset.dir() && cached_frame_ == frame) return cached_labels_;
  const cv::Mat image = dataset.load_image(frame);
  cached_labels_ = image.empty() ? cv::Mat() : segmenter_to_match(ground_.segment(image));
  cached_dataset_ = dataset.dir();
  cached_frame_ = frame;
  return cached_labels_;
}

std::vector<std::uint8_t> LearnedSemantics::point_labels(const Dataset& dataset, std::size_t frame, const PointCloud& cloud) const {
  const cv::Mat labels = image_labels(dataset, frame);
  if (!labels.empty() && dataset.calibration().camera &&
      (labels.cols != dataset.calibration().camera->width_px || labels.rows != dataset.calibration().camera->height_px))
    throw DatasetError(dataset.frames().at(frame).image, "image size differs from calibration.yaml");
  return project_labels(dataset.calibration(), cloud, labels);
}

std::optional<Surface> LearnedSemantics::surface(const Dataset& dataset, std::size_t frame) const {
  const cv::Mat labels = image_labels(dataset, frame);
  if (labels.empty()) return std::nullopt;
  return surface_from_labels(labels);
}

}  // namespace localizer
