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

namespace sim {

struct StampedPose3 {
  double t_s = 0.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

// Standard-format writers; each throws std::runtime_error naming the file on failure.
void write_pcd(const std::filesystem::path& file, const LidarScan& scan);             // binary PCD
// .label: one uint32 per point, SemanticKITTI class id | instance << 16 (semantic_class.hpp).
void write_semantickitti_labels(const std::filesystem::path& file, const LidarScan& scan);
// truth/labels.yaml in semantic-kitti.yaml's shape: labels (id: name), color_map (B G R),
// learning_map (SemanticKITTI id -> ugvreg class), learning_map_inv, learning_ignore.
void write_semantickitti_yaml(const std::filesystem::path& file);
void write_tum(const std::filesystem::path& file, const std::vector<StampedPose3>& poses);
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
