#include "localizer/flat_forest.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cfloat>
#include <opencv2/ml.hpp>
#include <stdexcept>
#include <string>

namespace localizer {

namespace {

// Samples walked through a tree in lock step: enough independent chains to keep the core busy
// while their node and feature loads are in flight; the block's features are stored variable-major
// per group, x[var * kGroup + sample], so a node's variable is its row offset.
constexpr std::size_t kGroup = 16;
constexpr int kLanes = static_cast<int>(kGroup);
constexpr std::size_t kGroupsPerBlock = 4;  // a block of 64 samples stays in L1 with the tree
// Checking whether a group is done costs registers; every 4th level it costs nothing measurable
// (checking every level made the walk 45 % slower).
constexpr int kCheckEvery = 4;

std::invalid_argument bad(const std::string& what) {
  return std::invalid_argument("flat forest: " + what);
}

template <typename T>
std::vector<T> vector_of(const cv::Mat& m) {
  std::vector<T> v;
  if (!m.empty()) m.reshape(1, 1).copyTo(v);
  return v;
}

// As OpenCV's readVectorOrMat: a sequence or a stored matrix.
template <typename T>
std::vector<T> read_vector(const cv::FileNode& node) {
  std::vector<T> v;
  if (node.isMap()) {
    cv::Mat m;
    node >> m;
    cv::Mat converted;
    m.convertTo(converted, cv::DataType<T>::type);
    return vector_of<T>(converted);
  }
  if (node.isSeq()) node >> v;
  return v;
}

void check_all_variables(const std::vector<int>& var_idx) {
  for (std::size_t i = 0; i < var_idx.size(); ++i)
    if (var_idx[i] != static_cast<int>(i))
      throw bad("only forests on all input variables in order are handled (var_idx)");
}

}  // namespace

FlatForest::Inputs FlatForest::inputs_of(const cv::ml::TrainData& data) {
  if (data.getResponseType() != cv::ml::VAR_CATEGORICAL)
    throw bad("only classification forests are handled");
  const std::vector<std::uint8_t> types = vector_of<std::uint8_t>(data.getVarType());
  for (int i = 0; i < data.getNAllVars() && i < static_cast<int>(types.size()); ++i)
    if (types[static_cast<std::size_t>(i)] != cv::ml::VAR_ORDERED)
      throw bad("categorical input variables are not handled");
  check_all_variables(vector_of<int>(data.getVarIdx()));
  Inputs in;
  in.class_labels = vector_of<int>(data.getClassLabels());
  in.missing_subst = vector_of<float>(data.getDefaultSubstValues());
  return in;
}

FlatForest::Inputs FlatForest::inputs_of(const cv::FileNode& fn) {
  if (fn.empty() || !fn.isMap()) throw bad("no forest node");
  if (static_cast<int>(fn["is_classifier"]) == 0)
    throw bad("only classification forests are handled");
  if (static_cast<int>(fn["format"]) < 3)
    throw bad("forests written before OpenCV 3 (format < 3) are not handled");
  const std::vector<int> types = read_vector<int>(fn["var_type"]);
  for (std::size_t i = 0; i + 1 < types.size(); ++i)  // the last one is the response's
    if (types[i] != cv::ml::VAR_ORDERED) throw bad("categorical input variables are not handled");
  check_all_variables(read_vector<int>(fn["var_idx"]));
  Inputs in;
  in.class_labels = read_vector<int>(fn["class_labels"]);
  in.missing_subst = read_vector<float>(fn["missing_subst"]);
  return in;
}

FlatForest::FlatForest(const cv::ml::DTrees& forest, const Inputs& inputs) {
  const std::vector<int>& roots = forest.getRoots();
  const std::vector<cv::ml::DTrees::Node>& nodes = forest.getNodes();
  const std::vector<cv::ml::DTrees::Split>& splits = forest.getSplits();
  if (roots.empty()) throw bad("the forest is not trained");
  if (!forest.isClassifier()) throw bad("only classification forests are handled");
  num_vars_ = forest.getVarCount();
  if (num_vars_ < 1 || num_vars_ > 255) throw bad("1 to 255 variables are handled");
  if (inputs.class_labels.empty()) throw bad("no class labels");
  num_classes_ = static_cast<int>(inputs.class_labels.size());
  for (int label : inputs.class_labels) labels_.push_back(static_cast<float>(label));
  if (!inputs.missing_subst.empty() &&
      inputs.missing_subst.size() < static_cast<std::size_t>(num_vars_))
    throw bad("fewer missing-value substitutes than variables");
  missing_subst_ = inputs.missing_subst;

  const int total = static_cast<int>(nodes.size());
  std::vector<int> order, depth;  // one tree breadth first: source node, its depth
  for (int root : roots) {
    if (root < 0 || root >= total) throw bad("a root outside the nodes");
    order.assign(1, root);
    depth.assign(1, 0);
    int deepest = 0;
    tree_offset_.push_back(static_cast<std::uint32_t>(threshold_.size()));
    for (std::size_t i = 0; i < order.size(); ++i) {
      const cv::ml::DTrees::Node& n = nodes[static_cast<std::size_t>(order[i])];
      if (n.split < 0) {
        if (n.classIdx < 0 || n.classIdx >= num_classes_)
          throw bad("a leaf's class index has no label");
        threshold_.push_back(static_cast<float>(n.classIdx));
        var_.push_back(static_cast<std::uint16_t>(static_cast<std::size_t>(num_vars_) * kGroup));
        left_.push_back(static_cast<std::uint32_t>(i));
      } else {
        if (n.split >= static_cast<int>(splits.size()) || n.left < 0 || n.left >= total ||
            n.right < 0 || n.right >= total)
          throw bad("a node's split or children are outside the forest");
        const cv::ml::DTrees::Split& s = splits[static_cast<std::size_t>(n.split)];
        if (s.varIdx < 0 || s.varIdx >= num_vars_)
          throw bad("a split on a variable outside the samples");
        if (order.size() + 2 > nodes.size())
          throw bad("a tree with more nodes than the forest (a cycle)");
        threshold_.push_back(s.c);
        var_.push_back(static_cast<std::uint16_t>(static_cast<std::size_t>(s.varIdx) * kGroup));
        left_.push_back(static_cast<std::uint32_t>(order.size()));
        order.push_back(n.left);
        order.push_back(n.right);
        depth.push_back(depth[i] + 1);
        depth.push_back(depth[i] + 1);
        deepest = std::max(deepest, depth[i] + 1);
      }
      default_left_.push_back(n.defaultDir < 0 ? 1 : 0);
    }
    tree_depth_.push_back(deepest);
  }
}

int FlatForest::predict_missing(const float* sample) const {
  std::vector<int> votes(static_cast<std::size_t>(num_classes_), 0);
  const std::size_t leaf_var = static_cast<std::size_t>(num_vars_) * kGroup;
  for (std::size_t t = 0; t < tree_offset_.size(); ++t) {
    const std::size_t base = tree_offset_[t];
    std::size_t i = 0;
    while (var_[base + i] != leaf_var) {
      const float v = sample[var_[base + i] / kGroup];
      const bool right = v == FLT_MAX ? default_left_[base + i] == 0 : !(v <= threshold_[base + i]);
      i = left_[base + i] + (right ? 1u : 0u);
    }
    ++votes[static_cast<std::size_t>(threshold_[base + i])];
  }
  int best = 0;
  for (int c = 1; c < num_classes_; ++c)
    if (votes[static_cast<std::size_t>(best)] < votes[static_cast<std::size_t>(c)]) best = c;
  return best;
}

template <typename RowFn>
void FlatForest::predict_block(RowFn row, std::size_t count, float* out) const {
  constexpr std::size_t kBlock = kGroup * kGroupsPerBlock;
  const std::size_t nv = static_cast<std::size_t>(num_vars_),
                    nc = static_cast<std::size_t>(num_classes_);
  const std::size_t group_size = (nv + 1) * kGroup;  // the variables and the padding one
  std::vector<float> x(kGroupsPerBlock * group_size);
  std::vector<std::uint32_t> votes(kBlock * nc);
  std::array<bool, kBlock> missing{};
  for (std::size_t start = 0; start < count; start += kBlock) {
    const std::size_t n = std::min(kBlock, count - start), groups = (n + kGroup - 1) / kGroup;
    for (std::size_t s = 0; s < groups * kGroup; ++s) {  // a short group repeats its last sample
      const float* r = row(start + std::min(s, n - 1));
      float* g = &x[s / kGroup * group_size + s % kGroup];
      missing[s] = false;
      for (std::size_t v = 0; v < nv; ++v) {
        float value = r[v];
        if (value == FLT_MAX) {
          if (missing_subst_.empty())
            missing[s] = true;
          else
            value = missing_subst_[v];
        }
        g[v * kGroup] = value;
      }
      g[nv * kGroup] = 0.0f;
    }
    std::fill(votes.begin(), votes.end(), 0u);
    for (std::size_t t = 0; t < tree_offset_.size(); ++t) {
      const float* threshold = threshold_.data() + tree_offset_[t];
      const std::uint16_t* var = var_.data() + tree_offset_[t];
      const std::uint32_t* left = left_.data() + tree_offset_[t];
      for (std::size_t gi = 0; gi < groups; ++gi) {
        const float* g = &x[gi * group_size];
        std::uint32_t at[kGroup] = {};
        for (int d = tree_depth_[t]; d > 0;) {
          // kCheckEvery levels, the last one noting whether any sample moved: a leaf is the only
          // node that leads to itself, so none moving means the whole group is at leaves.
          const int run = std::min(d, kCheckEvery);
          for (int r = 1; r < run; ++r)
#pragma GCC unroll 16
            for (int s = 0; s < kLanes; ++s) {
              const std::uint32_t i = at[s];
              at[s] = left[i] + (g[var[i] + s] <= threshold[i] ? 0u : 1u);  // NaN goes right
            }
          std::uint32_t moved = 0;
#pragma GCC unroll 16
          for (int s = 0; s < kLanes; ++s) {
            const std::uint32_t i = at[s],
                                next = left[i] + (g[var[i] + s] <= threshold[i] ? 0u : 1u);
            moved |= next ^ i;
            at[s] = next;
          }
          d -= run;
          if (moved == 0) break;
        }
        std::uint32_t* v = &votes[gi * kGroup * nc];
        for (std::size_t s = 0; s < kGroup; ++s)
          ++v[s * nc + static_cast<std::size_t>(threshold[at[s]])];
      }
    }
    for (std::size_t s = 0; s < n; ++s) {
      const std::uint32_t* vs = &votes[s * nc];
      std::size_t best = 0;
      for (std::size_t c = 1; c < nc; ++c)
        if (vs[best] < vs[c]) best = c;
      out[start + s] =
          labels_[missing[s] ? static_cast<std::size_t>(predict_missing(row(start + s))) : best];
    }
  }
}

// predict_block over chunks of samples on TBB's threads; each sample's answer is its own, so the
// result does not depend on the thread count.
template <typename RowFn>
void FlatForest::predict_parallel(RowFn row, std::size_t count, float* out) const {
  constexpr std::size_t kChunk = 4096;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, kChunk),
                    [&](const tbb::blocked_range<std::size_t>& b) {
                      predict_block([&row, &b](std::size_t i) { return row(b.begin() + i); },
                                    b.size(), out + b.begin());
                    });
}

cv::Mat FlatForest::predict(const cv::Mat& samples) const {
  if (samples.type() != CV_32F || samples.cols != num_vars_)
    throw std::invalid_argument("flat forest: samples must be CV_32F with " +
                                std::to_string(num_vars_) + " columns");
  cv::Mat out(samples.rows, 1, CV_32F);
  predict_parallel([&samples](std::size_t i) { return samples.ptr<float>(static_cast<int>(i)); },
                   static_cast<std::size_t>(samples.rows), out.ptr<float>());
  return out;
}

void FlatForest::predict_rows(const cv::Mat& samples, const std::vector<int>& rows,
                              float* out) const {
  if (samples.type() != CV_32F || samples.cols != num_vars_)
    throw std::invalid_argument("flat forest: samples must be CV_32F with " +
                                std::to_string(num_vars_) + " columns");
  for (int r : rows)
    if (r < 0 || r >= samples.rows)
      throw std::invalid_argument("flat forest: a row outside the samples");
  predict_parallel([&samples, &rows](std::size_t i) { return samples.ptr<float>(rows[i]); },
                   rows.size(), out);
}

}  // namespace localizer
