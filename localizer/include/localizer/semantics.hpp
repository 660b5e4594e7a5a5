#pragma once
// Where the localizer's semantic labels come from. The default pipeline uses a learned
// segmentation of the sensor data; `OracleSemantics` is an explicitly named ablation that reads
// a dataset's truth/ labels (the simulator's ground truth) to bound what perfect labels give.

#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "localizer/dataset.hpp"
#include "localizer/obstacles.hpp"

namespace localizer {

// The classes the descriptors match on, coarser than the dataset's class table
// (docs/DATASET.md): what a segmentation can tell apart from the air and from the ground.
enum class MatchClass : std::uint8_t {
  kRoad = 1,
  kGround = 2,
  kGrass = 3,
  kBuilding = 4,
  kVegetation = 5,
  kObject = 6
};
inline constexpr std::uint8_t kUnknownClass = 255;
// Dataset class id -> MatchClass value (kUnknownClass for 0 = unlabeled and unknown ids).
std::uint8_t match_class(std::uint8_t dataset_class);

enum class Surface { kRoad, kGrass };  // what the UGV drives on (§IV-B): gates S

// One frame's labels: MatchClass of the requested scan points (kUnknownClass outside the
// camera's view or without an image) and the surface under the robot (nullopt if unknown).
struct FrameLabels {
  std::vector<std::uint8_t> points;
  std::optional<Surface> surface;
};

// Implementations must be safe to call concurrently (they are const).
class SemanticSource {
 public:
  virtual ~SemanticSource() = default;
  // MatchClass per map pixel (CV_8U, the map grid's size). `ground` is the localizer's DEM
  // ground region (dem_ground_region with LocalizerConfig::dem_ground, CV_8U, non-zero =
  // traversable), for a source that refines its labels with it; the localizer then applies
  // correct_aerial_labels to whatever the source returns.
  virtual cv::Mat aerial_labels(const AerialMap& map, const cv::Mat& ground) const = 0;
  // Labels of the points `wanted` (indices into frame.scan->points, in that order; the
  // localizer asks only for the obstacle points its descriptor uses) and the surface, from the
  // frame's image. frame.scan must be present.
  virtual FrameLabels frame_labels(const SensorFrame& frame, const Calibration& calibration,
                                   const std::vector<int>& wanted) const = 0;
};

// The ablation: reads DATASET/truth/aerial/labels.png, truth/labels/NAME.label (SemanticKITTI ids,
// turned into dataset classes by truth/labels.yaml's learning_map; kept only for
// points that project into the camera image, as a camera-based segmentation would be) and
// truth/images/NAME_label.png, NAME being SensorFrame::name.
class OracleSemantics final : public SemanticSource {
 public:
  explicit OracleSemantics(std::filesystem::path dataset_dir) : dir_(std::move(dataset_dir)) {}
  cv::Mat aerial_labels(const AerialMap& map, const cv::Mat& ground) const override;
  FrameLabels frame_labels(const SensorFrame& frame, const Calibration& calibration,
                           const std::vector<int>& wanted) const override;

 private:
  std::filesystem::path dir_;
};

// The rule-based corrections of §IV-B, with obstacles known from height data: a traversable
// class (road, ground, grass) on an obstacle becomes the non-traversable class it is confused
// with (road/ground -> building, grass -> vegetation), and the reverse off obstacles
// (building -> road, vegetation -> grass). Unknown stays unknown; objects are left alone.
std::uint8_t correct_label(std::uint8_t match_label, bool on_obstacle);
// The aerial version. Decision (docs/METHOD.md; the paper leaves it open): a DEM's smoothed height
// steps make obstacles a pixel or two wider than their true footprint, and those halo pixels look
// like the ground around them; a traversable label on an obstacle therefore first takes the class
// of the nearest non-traversable-labelled pixel of that obstacle within `halo_px`, and only then
// the fixed rule above. `ground` is CV_8U, non-zero = not an obstacle. The localizer's halo is
// LocalizerConfig::label_halo_px. Applying it twice with the same ground and halo gives what
// applying it once does: every label left on an obstacle is no longer traversable.
cv::Mat correct_aerial_labels(const cv::Mat& match_labels, const cv::Mat& ground, double halo_px);

// What a LiDAR on the robot sees of the map's obstacles. Decision (the paper is silent; measured
// in docs/RESULTS.md): from the air a tree is its crown, but a LiDAR `lidar_height_m` above the
// ground whose highest beam rises at `lidar_max_elevation_deg` only reaches a crown whose lowest
// leaves hang `crown_base_m` above the ground from d >= (crown_base_m - lidar_height_m) / tan(elev)
// away; nearer, it looks under the crown at the trunk and at whatever stands behind. Vegetation
// pixels standing higher than crown_base_m above the surrounding ground therefore get that
// distance; lower vegetation (shrubs, hedges) and every other obstacle block from anywhere.
struct CanopyConfig {
  double crown_base_m = 4.0;               // lowest leaves; street trees are pruned to 2.5-4.5 m
  double lidar_max_elevation_deg = 10.67;  // the HDL-32E sees +10.67 to -30.67 deg
  bool IsValid(std::string* why) const;
};
// CV_32F distances for descriptor.hpp's visible_from_m. dem_m: CV_32F metres; ground: CV_8U,
// non-zero = traversable (the DEM ground region); match_labels: CV_8U MatchClass per pixel.
// The height above ground is the DEM minus the height of the nearest ground pixel. Throws
// ugvreg::ConfigError for an invalid config.
cv::Mat canopy_visible_from_m(const cv::Mat& dem_m, const cv::Mat& ground,
                              const cv::Mat& match_labels, double lidar_height_m,
                              const CanopyConfig& config = {});

// The UGV side of the same model: an obstacle cell of a scan grid whose lowest point stands
// higher than crown_base_m above the ground (lidar_height_m below the LiDAR) has nothing under it
// but air: a crown seen from below or afar. If the camera labelled it, the label becomes
// vegetation whatever the camera said (through bare winter branches it sees the sky or the
// façade behind); cells outside the camera's view keep no label. `grid` comes from
// rasterize_scan with labels. Called per frame: `config` must be valid (CanopyConfig::IsValid;
// LocalizerConfig::IsValid checks it once).
void label_crowns(ScanGrid& grid, double lidar_height_m, const CanopyConfig& config = {});

// Which points project into the camera image (calibration), as a per-point mask.
std::vector<bool> in_camera_view(const Calibration& calibration, const PointCloud& cloud);

// Surface type from a label image (MatchClass or dataset ids mapped): mode of the bottom
// `fraction` of the rows over road/ground vs grass pixels; nullopt when neither is present.
inline constexpr double kSurfaceBottomFraction = 0.25;
std::optional<Surface> surface_from_labels(const cv::Mat& match_labels,
                                           double bottom_fraction = kSurfaceBottomFraction);

}  // namespace localizer
