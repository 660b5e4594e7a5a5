#pragma once
// Training data for the learned segmentation (paper §IV-B: classifiers trained on annotated
// images of *other* places): aerial tiles (orthophoto + DEM + labels) and UGV camera images
// (+ labels) from procedural sites whose seeds differ from the test site's, under several
// appearances. Format: docs/SEGMENTATION.md, "Training data".

#include <cstdint>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/aerial.hpp"
#include "sim/appearance.hpp"
#include "sim/renderer.hpp"
#include "sim/scene_generator.hpp"

namespace sim {

// The training-only class id for shadowed ground in aerial label images (the dataset's class
// table stops at 9). Ground images never carry it.
inline constexpr std::uint8_t kShadowTrainingClass = 10;

// Summer, autumn and winter under different suns, one overcast summer, one colour-shifted camera.
std::vector<Appearance> default_training_appearances();

struct TrainingExportConfig {
  std::vector<std::uint64_t> scene_seeds{101, 102, 103};  // generator seeds, one site each
  float size_m = 120.0f;                                  // each site is [0, size_m]²
  SceneGeneratorConfig generator =
      default_generator();  // seed and size_m come from the fields above
  // Aerial tiles.
  double resolution_m = 0.34;  // metres per pixel
  int aerial_tiles_per_scene = 8;
  int tile_px = 256;  // square tiles; clipped to the rendered map
  DemConfig dem;
  // Shadow class (§IV-B): a ground-class pixel whose luminance is below shadow_ratio times its
  // luminance in the overcast render of the same site is labelled kShadowTrainingClass. Off by
  // default: measured, it lowers the learned aerial mIoU (docs/SEGMENTATION.md).
  bool shadow_class = false;
  double shadow_ratio = 0.8;  // sunlit ≈ 1.1-1.3, shadowed ≈ 0.65 (renderer's lighting)
  // Ground images, at poses along the streets (robot on the road, heading along it), and
  // further ones standing on open lawn (heading drawn at random), where close-up grass looks
  // unlike the distant lawns of street views; a site without free lawn gives street views.
  int ground_images_per_scene = 12;
  int lawn_images_per_scene = 4;
  PinholeCamera camera;
  double camera_height_m = 0.70;  // as RobotConfig::default_T_base_camera()
  std::vector<Appearance> appearances = default_training_appearances();  // cycled over tiles/images
  std::uint64_t seed = 1;  // tile positions, poses, DEM noise

  static SceneGeneratorConfig default_generator();  // a small site: 16 vehicles, 3 containers
  bool IsValid(std::string* why = nullptr) const;
};

struct TrainingExportProgress {
  std::string stage;  // "scene", "aerial", "ground", "write"
  std::size_t done = 0, total = 0;
};

struct TrainingExportSummary {
  std::size_t aerial_tiles = 0;
  std::size_t ground_images = 0;
  std::size_t shadow_pixels = 0;
  double seconds_total = 0.0;
};

// Writes out_dir/aerial/NNNNNN_{rgb.png,dem.tiff,label.png}, out_dir/ground/NNNNNN_{rgb,label}.png,
// out_dir/classes.yaml and out_dir/manifest.csv atomically (a hidden sibling folder renamed at
// the end). Deterministic in the config. Throws std::invalid_argument for an invalid config,
// std::runtime_error for I/O and rendering errors.
TrainingExportSummary export_training(
    const TrainingExportConfig& config, const std::filesystem::path& out_dir,
    const std::function<void(const TrainingExportProgress&)>& progress = {});

// Shadow labelling of one aerial render: `labels` (dataset ids) with ground classes (road,
// sidewalk, grass) set to kShadowTrainingClass where luminance(rgb) < ratio ·
// luminance(rgb_overcast). rgb and rgb_overcast are CV_8UC3 renders of the same site with the same
// textures.
cv::Mat label_shadows(const cv::Mat& labels, const cv::Mat& rgb, const cv::Mat& rgb_overcast,
                      double ratio);

}  // namespace sim
