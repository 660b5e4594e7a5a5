#pragma once
// Writes a dataset (docs/DATASET.md) atomically: everything goes into a hidden sibling folder
// that is renamed onto the destination by commit(); a writer destroyed before commit() (an
// exception, a crash of the caller's logic) removes its partial folder, so a failed run never
// leaves half a dataset.

#include <Eigen/Geometry>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/aerial.hpp"
#include "sim/hdl32e.hpp"
#include "ugvreg/stamped_pose.hpp"

namespace sim {

using ugvreg::StampedPose;  // a TUM line: the localizer's type too (ugvreg/stamped_pose.hpp)

// Standard-format writers; each throws std::runtime_error naming the file on failure.
// Binary PCD of the scan's points; of a kDual scan only the strongest returns (pcd_points).
void write_pcd(const std::filesystem::path& file, const LidarScan& scan);
// Whether point i of `scan` goes into its PCD (and .label): all but the second returns of a kDual
// scan.
bool in_pcd(const LidarScan& scan, const LidarPoint& p);

// The SemanticKITTI class ids of instances that are moving actors: instances first_instance ..
// first_instance + kitti_id.size() - 1 get kitti_id[instance - first_instance] (252-259).
struct MovingInstances {
  std::uint32_t first_instance = 0;
  std::vector<std::uint16_t> kitti_id;
};
// .label: one uint32 per PCD point, SemanticKITTI class id | instance << 16 (semantic_class.hpp);
// a moving actor's points carry its moving class id (`moving`, may be null).
void write_semantickitti_labels(const std::filesystem::path& file, const LidarScan& scan,
                                const MovingInstances* moving = nullptr);
// truth/labels.yaml in semantic-kitti.yaml's shape: labels (id: name), color_map (B G R),
// learning_map (SemanticKITTI id -> ugvreg class), learning_map_inv, learning_ignore; with
// `moving_actors` also SemanticKITTI's moving-car, moving-bicyclist and moving-person (252-254).
void write_semantickitti_yaml(const std::filesystem::path& file, bool moving_actors = false);
void write_tum(const std::filesystem::path& file, const std::vector<StampedPose>& poses);
void write_map_yaml(const std::filesystem::path& file, const AerialGrid& grid);  // yaml-cpp emitter
void write_image(const std::filesystem::path& file, const cv::Mat& image);  // PNG or float TIFF
void write_text(const std::filesystem::path& file, const std::string& text);

class DatasetWriter {
 public:
  // `out_dir` is created by commit(); an existing dataset there is replaced at that moment.
  explicit DatasetWriter(std::filesystem::path out_dir);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Path of `relative` inside the partial dataset; parent folders are created.
  std::filesystem::path path(const std::filesystem::path& relative) const;
  void commit();

 private:
  std::filesystem::path out_dir_, partial_dir_;
  bool committed_ = false;
};

}  // namespace sim
