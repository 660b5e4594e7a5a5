#pragma once
// The learned SemanticSource (paper §IV-B): the aerial model segments the orthophoto and
// the labels are refined with the DEM's ground region; the ground model segments each frame's
// camera image and LiDAR points take the class of the pixel they project to. Reads sensor/ only.

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "localizer/obstacles.hpp"
#include "localizer/segmentation.hpp"
#include "localizer/semantics.hpp"

namespace localizer {

// Segmenter output (training_label() space) -> MatchClass without height data: sky -> unknown,
// shadow -> ground (the "before DEM refinement" labels).
cv::Mat segmenter_to_match(const cv::Mat& segmented);
std::uint8_t segmenter_to_match(std::uint8_t segmented);

// §IV-B with the DEM: shadow becomes building on obstacles and, inside the ground region, the
// ground class (road, ground or grass) of the nearest unshadowed ground-region pixel (kGround if
// there is none). `ground` CV_8U, non-zero = ground region (dem_ground_region()).
cv::Mat resolve_aerial_shadows(const cv::Mat& segmented, const cv::Mat& ground);
// resolve_aerial_shadows, then the traversable/non-traversable corrections of
// correct_aerial_labels() with `halo_px`: the labels the localizer matches on.
cv::Mat refine_aerial_labels(const cv::Mat& segmented, const cv::Mat& ground, double halo_px);

// The class of each point's pixel in `match_labels` (the camera image's size): nearest pixel of
// the pinhole projection with the calibration; kUnknownClass behind or outside the image.
std::vector<std::uint8_t> project_labels(const Calibration& calibration, const PointCloud& cloud,
                                         const cv::Mat& match_labels);

// Thread safety: the calls are const and keep no state; concurrent calls are safe.
class LearnedSemantics final : public SemanticSource {
 public:
  // No settings of its own: the ground region and the halo are the localizer's
  // (LocalizerConfig::dem_ground, label_halo_px). Throws ugvreg::ConfigError unless `aerial` is
  // an aerial and `ground` a ground model.
  LearnedSemantics(SegmenterModel aerial, SegmenterModel ground);
  // MODEL_DIR/aerial.yml and MODEL_DIR/ground.yml (`ugvreg train-segmenter`); throws
  // std::runtime_error naming the file.
  static std::unique_ptr<LearnedSemantics> load(const std::filesystem::path& model_dir);

  // The segmented orthophoto, shadows resolved with `ground` (resolve_aerial_shadows); the
  // localizer applies the corrections (correct_aerial_labels), as for every source.
  cv::Mat aerial_labels(const AerialMap& map, const cv::Mat& ground) const override;
  // Segments only what it needs: the pixels the wanted points project to and the bottom
  // quarter of the image (the surface); the labels equal those of image_labels() there.
  FrameLabels frame_labels(const SensorFrame& frame, const Calibration& calibration,
                           const std::vector<int>& wanted) const override;

  // MatchClass per pixel of a camera image (kUnknownClass for sky); empty for an empty image.
  cv::Mat image_labels(const cv::Mat& image) const;

 private:
  SegmenterModel aerial_, ground_;
};

}  // namespace localizer
