#pragma once
// The pieces of `ugvreg import-mcap` (cmd_import_mcap.cpp): the static transform tree, the first
// pass over a bag, the checks of its topics, and a PointCloud2 or an image as the dataset's file.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "bag_common.hpp"
#include "cmd_mcap.hpp"
#include "mcap.hpp"
#include "ros_msgs.hpp"

namespace ugvreg::bags {

// Static transforms as a graph: lookup(a, b) = T_a_b through any chain of /tf_static edges.
class TfTree {
 public:
  void add(const std::string& parent, const std::string& child,
           const Eigen::Isometry3d& T_parent_child,
           const std::optional<RawTransform>& raw = std::nullopt) {
    if (raw) direct_[{parent, child}] = *raw;
    edges_[parent].emplace_back(child, T_parent_child);
    edges_[child].emplace_back(parent, T_parent_child.inverse());
    pairs_.insert(parent + " -> " + child);
  }
  std::optional<Eigen::Isometry3d> lookup(const std::string& a, const std::string& b) const {
    if (a == b) return Eigen::Isometry3d::Identity();
    std::map<std::string, Eigen::Isometry3d> seen{{a, Eigen::Isometry3d::Identity()}};
    std::vector<std::string> queue{a};
    for (std::size_t i = 0; i < queue.size(); ++i) {
      const auto it = edges_.find(queue[i]);
      if (it == edges_.end()) continue;
      for (const auto& [next, T] : it->second) {
        if (seen.count(next)) continue;
        const Eigen::Isometry3d T_a_next = seen.at(queue[i]) * T;
        if (next == b) return T_a_next;
        seen.emplace(next, T_a_next);
        queue.push_back(next);
      }
    }
    return std::nullopt;
  }
  // The transform's numbers as the bag has them, where one /tf_static entry gives a -> b.
  std::optional<RawTransform> direct(const std::string& a, const std::string& b) const {
    const auto it = direct_.find({a, b});
    if (it == direct_.end()) return std::nullopt;
    return it->second;
  }
  std::string list() const {
    std::string s;
    for (const std::string& p : pairs_) s += (s.empty() ? "" : ", ") + p;
    return s.empty() ? "none" : s;
  }

 private:
  std::map<std::string, std::vector<std::pair<std::string, Eigen::Isometry3d>>> edges_;
  std::set<std::string> pairs_;
  std::map<std::pair<std::string, std::string>, RawTransform> direct_;
};

struct Stamped {
  std::int64_t ns = 0;
  std::uint64_t ordinal = 0;  // the message's number on its topic, in file order
  std::string frame;
};

struct OdomSample {
  std::int64_t ns = 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::optional<RawTransform> raw;  // the message's own numbers (the pose is the base frame's)
};

// --- pass 1 (bag_import_index.cpp) ---------------------------------------------------------
// What the first pass over a bag finds: everything but the scans' and images' contents.
struct BagIndex {
  std::vector<std::string> camera_candidates;  // the image topics to look for, in order
  std::vector<Stamped> scans;
  std::map<std::string, std::vector<Stamped>> images;  // per candidate topic
  std::map<std::string, ros::CameraInfo> infos;        // the first of each camera_info topic
  std::map<std::string, std::string> topic_types;      // every topic of the bag
  std::vector<ros::Odometry> odometry;
  std::vector<ros::TransformStamped> tf_base;  // /tf transforms whose child is the base frame
  TfTree statics;
  std::map<std::string, std::string> metadata;
  std::map<std::string, std::string> aerial_attachments;
  bool odom_is_tf = false;
};
// Pass 1 of import-mcap over the bag.
BagIndex index_bag(mcap::Reader& reader, const ImportMcapArgs& a);
// The camera_info topic beside an image topic: /camera/image_raw[/compressed] ->
// /camera/camera_info.
std::string camera_info_topic(const std::string& image_topic);

// --- the bag's topics (bag_import_topics.cpp) ---------------------------------------------------
// "BAG: offset N: TOPIC message at log time T ns", for errors about one message.
std::string where(const fs::path& bag, const mcap::MessageView& m);
// The channel must be CDR of the named type.
void require_type(const fs::path& bag, const mcap::Channel& ch, const mcap::Schema* schema,
                  const std::set<std::string>& types);
// A message decoded; a CdrError becomes an error naming the message.
template <class F>
auto decoded(const fs::path& bag, const mcap::MessageView& m, F&& decode) {
  try {
    return decode(m.data);
  } catch (const ros::CdrError& e) {
    throw std::runtime_error(where(bag, m) + ": " + (m.schema ? m.schema->name : std::string("?")) +
                             ": " + e.what());
  }
}
// `import-mcap --list`: the bag's topics, types and message counts, from the summary where it
// has them, else from a pass over the file.
int list_bag(mcap::Reader& reader);

// --- scans (bag_import_cloud.cpp) -----------------------------------------------------------
// PointCloud2 -> the dataset's binary PCD (x y z, and intensity ring time where the cloud has
// them). Non-finite points (an organised cloud's "no return") are dropped. Returns the points.
std::size_t write_scan_pcd(const ros::PointCloud2& c, const fs::path& pcd, const std::string& at);

// --- images (bag_import_image.cpp) ----------------------------------------------------------
// Width and height from a PNG or JPEG header, read before anything is decoded.
std::optional<std::pair<int, int>> compressed_size(const std::string& d);
// A decoded 8-bit image of 1, 3 or 4 channels as BGR.
cv::Mat to_bgr8(const cv::Mat& m, const std::string& at);
// sensor_msgs/Image -> BGR, 8 bits.
cv::Mat raw_image(const ros::Image& im, const std::string& at);

}  // namespace ugvreg::bags
