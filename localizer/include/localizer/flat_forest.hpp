#pragma once
// A classification forest of OpenCV's ml module (cv::ml::RTrees / DTrees) copied into compact
// arrays for fast prediction, with exactly the answers of RTrees::predict(samples, results) (flags
// 0, OpenCV 4.6's DTreesImpl::predictTrees), bit for bit:
//   - each tree: from its root, a node with a split goes left iff value <= split.c, right
//     otherwise (so NaN goes right), to a leaf; the tree votes for the leaf's class index. As in
//     OpenCV, Split::inversed is not looked at (a model file's "gt" split still goes left on <=)
//     and surrogate splits (Split::next) are ignored;
//   - a value equal to FLT_MAX (TrainData::missingValue()) is missing: it is replaced with the
//     variable's substitute (Inputs::missing_subst, always 0 for a forest trained on a TrainData
//     without a missing mask); without substitutes it follows the node's defaultDir (< 0 left);
//   - the answer is the label of the class index with the most votes, the smallest class index on
//     ties (a single tree: its leaf's class), as float.
// Not handled, rejected with std::invalid_argument when building: regression forests,
// categorical input variables, a var_idx that is not all input variables in order.
// Internally every tree's nodes are stored breadth first with both children side by side (10
// bytes each, structure of arrays), a leaf pointing to itself, and groups of 16 samples walk a
// tree in lock step, branch free, until all 16 are at leaves, while the tree stays in L1.

#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace cv::ml {
class DTrees;
class TrainData;
}  // namespace cv::ml

namespace localizer {

class FlatForest {
 public:
  // What RTrees::predict reads beside the trees, which the cv::ml::DTrees interface does not give.
  struct Inputs {
    std::vector<int> class_labels;     // label of each class index (TrainData::getClassLabels())
    std::vector<float> missing_subst;  // per variable: what replaces a missing value; empty: none
  };
  // From the data a forest was trained on, or from the node RTrees::read() read the forest from
  // (the `forest:` node of a segmenter model file). Throw std::invalid_argument where the forest
  // uses what FlatForest does not handle (categorical inputs, a variable subset).
  static Inputs inputs_of(const cv::ml::TrainData& data);
  static Inputs inputs_of(const cv::FileNode& forest);

  // Throws std::invalid_argument for an untrained or regression forest, a malformed tree, a
  // class index outside `inputs.class_labels`, more than 255 variables, or fewer substitutes than
  // variables.
  FlatForest(const cv::ml::DTrees& forest, const Inputs& inputs);

  int num_vars() const { return num_vars_; }
  int num_trees() const { return static_cast<int>(tree_offset_.size()); }

  // The label RTrees::predict gives each row of `samples` (CV_32F, num_vars() columns): CV_32F,
  // one row per sample. Throws std::invalid_argument for another type or width.
  cv::Mat predict(const cv::Mat& samples) const;
  // The same for the listed rows only: out[i] is the label of row rows[i] (each in [0, rows)).
  void predict_rows(const cv::Mat& samples, const std::vector<int>& rows, float* out) const;

  // const and thread-safe: any number of threads may predict at once. Each call spreads its
  // samples over TBB's threads (the answers do not depend on how many).

 private:
  template <typename RowFn>
  void predict_block(RowFn row, std::size_t count, float* out) const;
  template <typename RowFn>
  void predict_parallel(RowFn row, std::size_t count, float* out) const;
  int predict_missing(
      const float* sample) const;  // one sample with a missing value, no substitutes

  int num_vars_ = 0;
  int num_classes_ = 0;
  // Nodes, structure of arrays, each tree breadth first from its root with a node's two children
  // side by side; indices relative to the tree's first node. A leaf's threshold is its class
  // index, its variable the padding one (always 0, so it goes "left"), its left child itself.
  std::vector<float> threshold_;
  std::vector<std::uint16_t> var_;  // variable * 16: its row in a group's sample block
  std::vector<std::uint32_t> left_;
  std::vector<std::uint8_t> default_left_;  // a missing value goes left (defaultDir < 0)
  std::vector<std::uint32_t> tree_offset_;  // first node of each tree
  std::vector<int> tree_depth_;             // steps from the root to the deepest leaf
  std::vector<float> labels_;               // class index -> label as predict returns it
  std::vector<float> missing_subst_;        // per variable; empty: none
};

}  // namespace localizer
