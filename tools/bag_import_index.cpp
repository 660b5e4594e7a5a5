#include <algorithm>
#include <cstring>

#include "bag_import.hpp"

namespace ugvreg::bags {

std::string camera_info_topic(const std::string& image_topic) {
  std::string t = image_topic;
  for (const char* suffix : {"/compressed"})
    if (t.size() > std::strlen(suffix) &&
        t.compare(t.size() - std::strlen(suffix), std::string::npos, suffix) == 0)
      t.resize(t.size() - std::strlen(suffix));
  const std::size_t slash = t.rfind('/');
  return (slash == std::string::npos ? std::string() : t.substr(0, slash)) + "/camera_info";
}

BagIndex index_bag(mcap::Reader& reader, const ImportMcapArgs& a) {
  const fs::path& bag = a.mcap;
  BagIndex ix;
  ix.camera_candidates = a.camera_given
                             ? std::vector<std::string>{a.camera_topic}
                             : std::vector<std::string>{"/camera/image_raw", kImageTopic};
  const std::vector<std::string>& camera_candidates = ix.camera_candidates;
  std::set<std::string> info_topics;
  for (const auto& t : camera_candidates)
    if (!t.empty()) info_topics.insert(camera_info_topic(t));
  auto& scans = ix.scans;
  auto& images = ix.images;
  auto& infos = ix.infos;
  auto& topic_types = ix.topic_types;
  auto& odometry = ix.odometry;
  auto& tf_base = ix.tf_base;
  auto& statics = ix.statics;
  auto& metadata = ix.metadata;
  auto& aerial_attachments = ix.aerial_attachments;
  bool& odom_is_tf = ix.odom_is_tf;
  mcap::Visitor pass1;
  pass1.on_message = [&](const mcap::MessageView& m) {
    const std::string& topic = m.channel->topic;
    if (topic == a.lidar_topic) {
      require_type(bag, *m.channel, m.schema, {ros::kPointCloud2});
      const ros::Header h = decoded(bag, m, ros::decode_header);
      scans.push_back({ros::to_ns(h.stamp), scans.size(), h.frame_id});
    } else if (std::find(camera_candidates.begin(), camera_candidates.end(), topic) !=
               camera_candidates.end()) {
      require_type(bag, *m.channel, m.schema, {ros::kImage, ros::kCompressedImage});
      const ros::Header h = decoded(bag, m, ros::decode_header);
      auto& list = images[topic];
      list.push_back({ros::to_ns(h.stamp), list.size(), h.frame_id});
    } else if (info_topics.count(topic)) {
      require_type(bag, *m.channel, m.schema, {ros::kCameraInfo});
      if (!infos.count(topic)) infos[topic] = decoded(bag, m, ros::decode_camera_info);
    } else if (topic == a.odom_topic) {
      require_type(bag, *m.channel, m.schema, {ros::kOdometry, ros::kTFMessage});
      if (m.schema->name == ros::kOdometry) {
        odometry.push_back(decoded(bag, m, ros::decode_odometry));
      } else {
        odom_is_tf = true;
        for (auto& t : decoded(bag, m, ros::decode_tf_message).transforms)
          if (t.child_frame_id == a.base_frame) tf_base.push_back(t);
      }
    } else if (topic == "/tf_static") {
      require_type(bag, *m.channel, m.schema, {ros::kTFMessage});
      for (const auto& t : decoded(bag, m, ros::decode_tf_message).transforms) {
        const auto T = isometry(t.translation, t.rotation);
        if (!T)
          throw std::runtime_error(where(bag, m) + ": transform " + t.header.frame_id + " -> " +
                                   t.child_frame_id +
                                   " is not finite or its rotation is not a unit quaternion");
        statics.add(t.header.frame_id, t.child_frame_id, *T,
                    RawTransform{t.translation, t.rotation});
      }
    } else if (topic == "/tf" && !a.odom_given) {
      require_type(bag, *m.channel, m.schema, {ros::kTFMessage});
      for (auto& t : decoded(bag, m, ros::decode_tf_message).transforms)
        if (t.child_frame_id == a.base_frame && t.header.frame_id == kOdomFrame)
          tf_base.push_back(t);
    }
  };
  pass1.on_metadata = [&](const mcap::Metadata& m) {
    if (m.name == "ugvreg") metadata = m.metadata;
  };
  pass1.on_attachment = [&](const mcap::Attachment& at) {
    for (const char* name : kAerialFiles)
      if (at.name == std::string(kAerialPrefix) + name) aerial_attachments[name] = at.data;
  };
  const mcap::ScanSummary contents = reader.scan(pass1);
  for (const auto& [id, ch] : contents.channels) {
    const auto sc = contents.schemas.find(ch.schema_id);
    topic_types[ch.topic] = sc == contents.schemas.end() ? "" : sc->second.name;
  }
  return ix;
}

}  // namespace ugvreg::bags
