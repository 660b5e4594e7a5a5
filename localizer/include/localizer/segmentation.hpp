#pragma once
// Learned per-pixel semantic segmentation (paper §IV-B): a random forest (OpenCV RTrees) on
// colour (CIELab) and texture features, trained on annotated images of other places. One model
// per domain: aerial (orthophoto) and ground (UGV camera). As in the paper, whose ALE models saw
// images only, the aerial DEM enters afterwards, in the refinement (refine_aerial_labels()).
// Features, training and file format: docs/SEGMENTATION.md.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace cv::ml {
class RTrees;
}

namespace localizer {

class FlatForest;

enum class SegmentationDomain { kAerial, kGround };

// The segmenter's classes: MatchClass values (1..6), plus two that only the segmenter knows.
inline constexpr std::uint8_t kSkyLabel = 0;      // ground images: sky / nothing (-> kUnknownClass)
inline constexpr std::uint8_t kShadowLabel = 10;  // aerial: shadowed ground, resolved by the DEM
inline constexpr std::uint8_t kIgnoreLabel = 255;  // training pixels without a usable label

// Training label of a dataset class id (docs/DATASET.md; 10 = the export's shadow class):
// MatchClass for 1..9, kShadowLabel for 10 (aerial only), kSkyLabel for 0 on the ground and
// kIgnoreLabel for 0 in the air and for anything else.
std::uint8_t training_label(std::uint8_t dataset_class, SegmentationDomain domain);

struct SegmenterConfig {
  // Training set: pixels sampled per domain, stratified by class (equal shares, water-filled).
  int samples = 30000;
  // Random forest.
  int num_trees = 40;
  int max_depth = 16;
  int min_sample_count = 4;
  int active_var_count = 4;  // features tried per split
  // Output smoothing: majority over a square window (px, odd); 1 = none.
  int mode_window_px = 5;
  // Ground images are segmented at this scale (features and labels), labels upsampled back.
  double ground_scale = 0.5;
  std::uint64_t seed = 1;  // pixel sampling and the forest's RNG

  bool IsValid(std::string* why = nullptr) const;
};

// An annotated image: `labels` CV_8U in training_label() space (kIgnoreLabel pixels are not used).
struct LabelledImage {
  cv::Mat bgr;
  cv::Mat labels;
};

// Per-pixel features, one CV_32F row per pixel (row-major order), columns:
// Lab mean over 5x5 and 15x15 (6), std of L over 5x5 and 15x15 (2), mean gradient magnitude of L
// over 5x5 and 15x15 (2); ground images also: row position v / height (1).
cv::Mat pixel_features(const cv::Mat& bgr, SegmentationDomain domain);
int num_features(SegmentationDomain domain);

// A trained forest for one domain. segment()/segment_at() are const and may be called from
// several threads at once (the forest is only read). Prediction runs on a FlatForest built from
// the RTrees when the model is trained or loaded: the same labels as RTrees::predict, bit for bit.
class SegmenterModel {
 public:
  // Deterministic: the same images, config and seed give the same model file.
  // Throws std::invalid_argument for an invalid config or unusable training data.
  static SegmenterModel train(const std::vector<LabelledImage>& images, SegmentationDomain domain,
                              const SegmenterConfig& config = {});

  // Class per pixel (CV_8U, the image's size, training_label() space): features of the image
  // (ground: downscaled by ground_scale, INTER_AREA, size rounded), the forest's label per
  // pixel, mode_filter(), then (ground) nearest-neighbour upsampling to the image's size.
  cv::Mat segment(const cv::Mat& bgr) const;

  // Exactly segment(bgr).at<uchar>(p) for each p of `pixels` (x = column, y = row, full
  // resolution), in order, but the forest predicts only the (downscaled) pixels that decide them:
  // the mode windows, with mode_filter()'s BORDER_REFLECT, around the pixels the upsampling reads.
  // The features are still computed over the whole (downscaled) image, as segment() does, so the
  // answers are bit-identical. Throws std::invalid_argument for an image that is not CV_8UC3 or a
  // pixel outside it. Repeated pixels are fine.
  std::vector<std::uint8_t> segment_at(const cv::Mat& bgr,
                                       const std::vector<cv::Point>& pixels) const;

  // Versioned file (YAML via cv::FileStorage, header `format: ugvreg-segmenter-2`).
  // Both throw std::runtime_error naming the file.
  void save(const std::filesystem::path& file) const;
  static SegmenterModel load(const std::filesystem::path& file);

  SegmentationDomain domain() const { return domain_; }

 private:
  SegmenterModel() = default;
  cv::Mat predict_features(const cv::Mat& features, cv::Size size) const;

  SegmentationDomain domain_ = SegmentationDomain::kAerial;
  int mode_window_px_ = 5;
  double ground_scale_ = 0.5;
  cv::Ptr<cv::ml::RTrees> forest_;          // what save() writes
  std::shared_ptr<const FlatForest> flat_;  // what predicts, built from forest_
};

// Majority label over a square window (odd `window_px`); ties keep the smaller id. Labels
// kIgnoreLabel are not voted for.
cv::Mat mode_filter(const cv::Mat& labels, int window_px);

// Reads a training export (docs/SEGMENTATION.md: manifest.csv + images) for one domain, labels
// mapped with training_label(). Throws std::runtime_error naming the file on malformed input.
std::vector<LabelledImage> read_training_set(const std::filesystem::path& dir,
                                             SegmentationDomain domain);

}  // namespace localizer
