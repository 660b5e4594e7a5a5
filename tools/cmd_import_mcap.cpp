// `ugvreg import-mcap`: a ROS 2 bag as a dataset's sensor/ (docs/INTEROP.md, "ROS 2 bags
// (MCAP)"): a first pass over the bag's messages but the scans' and images' contents, the checks of
// what it found (scans, odometry, calibration, camera), the frames, then a second pass that writes
// the frames' scans and images. Its pieces are bag_import*.cpp.
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bag_common.hpp"
#include "bag_import.hpp"
#include "cmd_mcap.hpp"
#include "localizer/dataset.hpp"
#include "mcap.hpp"
#include "output.hpp"
#include "ros_msgs.hpp"

namespace ugvreg {
using namespace bags;

namespace {

RawTransform raw(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {to_ros(Eigen::Vector3d(T.translation())), to_ros(q)};
}

// Numbers as the shortest text that reads back as the same double: a bag's values go into the
// dataset unchanged.
std::string tum_line(double t, const RawTransform& T) {
  char time[32];
  std::snprintf(time, sizeof time, "%.9f", t);
  return std::string(time) + " " + num(T.t.x) + " " + num(T.t.y) + " " + num(T.t.z) + " " +
         num(T.q.x) + " " + num(T.q.y) + " " + num(T.q.z) + " " + num(T.q.w) + "\n";
}

std::string yaml_transform(const RawTransform& T) {
  return "{translation_m: [" + num(T.t.x) + ", " + num(T.t.y) + ", " + num(T.t.z) +
         "], rotation_xyzw: [" + num(T.q.x) + ", " + num(T.q.y) + ", " + num(T.q.z) + ", " +
         num(T.q.w) + "]}";
}

// A frame of the dataset: a scan, the image nearest to it, the odometry pose at its time.
struct Row {
  std::int64_t ns;
  std::uint64_t scan;
  std::optional<std::uint64_t> image;
  OdomSample pose;
};

// The lidar's scans in time order, each stamp once, all in one frame.
std::vector<Stamped> sorted_scans(const BagIndex& ix, const ImportMcapArgs& a) {
  const fs::path& bag = a.mcap;
  const std::vector<Stamped>& scans = ix.scans;
  const std::map<std::string, std::string>& topic_types = ix.topic_types;
  if (scans.empty()) {
    std::string clouds;
    for (const auto& [t, type] : topic_types)
      if (type == ros::kPointCloud2) clouds += (clouds.empty() ? "" : ", ") + t;
    throw std::runtime_error(
        bag.string() + ": no sensor_msgs/msg/PointCloud2 messages on the lidar topic " +
        a.lidar_topic + " (the bag's PointCloud2 topics: " + (clouds.empty() ? "none" : clouds) +
        "; choose one with --lidar-topic)");
  }
  std::vector<Stamped> sorted = scans;
  std::stable_sort(sorted.begin(), sorted.end(),
                   [](const Stamped& x, const Stamped& y) { return x.ns < y.ns; });
  for (std::size_t i = 1; i < sorted.size(); ++i)
    if (sorted[i].ns == sorted[i - 1].ns)
      throw std::runtime_error(bag.string() + ": two scans on " + a.lidar_topic +
                               " have the same header stamp " + std::to_string(sorted[i].ns) +
                               " ns");
  const std::string& lidar_frame = sorted.front().frame;
  for (const Stamped& s : sorted)
    if (s.frame != lidar_frame)
      throw std::runtime_error(bag.string() + ": the scans on " + a.lidar_topic +
                               " are in frames '" + lidar_frame + "' and '" + s.frame + "'");
  return sorted;
}

// The odometry (SLAM) trajectory of the base frame, in time order, one pose per stamp;
// `odom_frame` is set to the frame it is given in.
std::vector<OdomSample> odometry_trajectory(const BagIndex& ix, const ImportMcapArgs& a,
                                            std::string& odom_frame) {
  const fs::path& bag = a.mcap;
  const std::vector<ros::Odometry>& odometry = ix.odometry;
  const std::vector<ros::TransformStamped>& tf_base = ix.tf_base;
  const TfTree& statics = ix.statics;
  const bool odom_is_tf = ix.odom_is_tf;
  std::vector<OdomSample> odom;
  if (!odometry.empty()) {
    for (const ros::Odometry& o : odometry) {
      const auto T = isometry(o.pose.position, o.pose.orientation);
      if (!T)
        throw std::runtime_error(
            bag.string() + ": " + a.odom_topic +
            ": a pose that is not finite or whose rotation is not a unit quaternion");
      const auto T_child_base = statics.lookup(o.child_frame_id, a.base_frame);
      if (!T_child_base)
        throw std::runtime_error(bag.string() + ": " + a.odom_topic + " gives the pose of '" +
                                 o.child_frame_id +
                                 "', and /tf_static has no transform from it to the base frame '" +
                                 a.base_frame + "' (--base-frame)");
      if (!odom_frame.empty() && o.header.frame_id != odom_frame)
        throw std::runtime_error(bag.string() + ": " + a.odom_topic + " changes frame from '" +
                                 odom_frame + "' to '" + o.header.frame_id + "'");
      odom_frame = o.header.frame_id;
      std::optional<RawTransform> raw;
      if (o.child_frame_id == a.base_frame) raw = RawTransform{o.pose.position, o.pose.orientation};
      odom.push_back({ros::to_ns(o.header.stamp), *T * *T_child_base, raw});
    }
  } else if (!tf_base.empty()) {
    for (const ros::TransformStamped& t : tf_base) {
      const auto T = isometry(t.translation, t.rotation);
      if (!T)
        throw std::runtime_error(bag.string() + ": /tf: a transform to '" + a.base_frame +
                                 "' that is not finite");
      if (!odom_frame.empty() && t.header.frame_id != odom_frame)
        throw std::runtime_error(bag.string() + ": " +
                                 (odom_is_tf ? a.odom_topic : std::string("/tf")) + ": '" +
                                 a.base_frame + "' has two parents, '" + odom_frame + "' and '" +
                                 t.header.frame_id + "'");
      odom_frame = t.header.frame_id;
      odom.push_back({ros::to_ns(t.header.stamp), *T, RawTransform{t.translation, t.rotation}});
    }
  } else {
    throw std::runtime_error(
        bag.string() + ": no odometry: the bag has no nav_msgs/msg/Odometry on " + a.odom_topic +
        (a.odom_given ? std::string() : " and no odom -> " + a.base_frame + " transforms on /tf") +
        " (name the robot's odometry topic with --odom-topic, its base frame with --base-frame)");
  }
  std::stable_sort(odom.begin(), odom.end(),
                   [](const OdomSample& x, const OdomSample& y) { return x.ns < y.ns; });
  odom.erase(std::unique(odom.begin(), odom.end(),
                         [](const OdomSample& x, const OdomSample& y) { return x.ns == y.ns; }),
             odom.end());
  return odom;
}

// The pose at `ns`: a sample's, or the interpolation of the two around it if they are at most
// 1 s apart; none outside the trajectory.
std::optional<OdomSample> pose_at(const std::vector<OdomSample>& odom, std::int64_t ns) {
  const auto it = std::lower_bound(odom.begin(), odom.end(), ns,
                                   [](const OdomSample& s, std::int64_t t) { return s.ns < t; });
  if (it != odom.end() && it->ns == ns) return *it;
  if (it == odom.begin() || it == odom.end()) return std::nullopt;
  const OdomSample& p = *(it - 1);
  if (it->ns - p.ns > 1000000000) return std::nullopt;  // a gap of more than 1 s: no pose
  const double u = static_cast<double>(ns - p.ns) / static_cast<double>(it->ns - p.ns);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.T.linear())
                   .slerp(u, Eigen::Quaterniond(it->T.linear()))
                   .toRotationMatrix();
  T.translation() = (1 - u) * p.T.translation() + u * it->T.translation();
  return OdomSample{ns, T, std::nullopt};
}

// Pass 2: the scans and images of the frames into `out`; returns the points written.
std::size_t write_scans_and_images(mcap::Reader& reader, const ImportMcapArgs& a,
                                   const std::vector<Row>& rows, const std::string& camera_topic,
                                   const std::optional<ros::CameraInfo>& info,
                                   const OutputFolder& out) {
  const fs::path& bag = a.mcap;
  std::map<std::uint64_t, std::size_t> scan_row, image_row;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    scan_row[rows[i].scan] = i;
    if (rows[i].image) image_row[*rows[i].image] = i;
  }
  cv::Mat K, D;
  if (info) {
    K = (cv::Mat_<double>(3, 3) << info->k[0], info->k[1], info->k[2], info->k[3], info->k[4],
         info->k[5], info->k[6], info->k[7], info->k[8]);
    D = cv::Mat(info->d, true).reshape(1, 1);
  }
  const bool distorted =
      info && std::any_of(info->d.begin(), info->d.end(), [](double v) { return v != 0.0; });
  std::uint64_t scan_ordinal = 0, image_ordinal = 0;
  std::size_t points = 0;
  mcap::Visitor pass2;
  pass2.wants = [&](const mcap::Channel& ch) {
    return ch.topic == a.lidar_topic || ch.topic == camera_topic;
  };
  pass2.on_message = [&](const mcap::MessageView& m) {
    char name[32];
    if (m.channel->topic == a.lidar_topic) {
      const auto it = scan_row.find(scan_ordinal++);
      if (it == scan_row.end()) return;
      std::snprintf(name, sizeof name, "sensor/scans/%06zu.pcd", it->second);
      points +=
          write_scan_pcd(decoded(bag, m, ros::decode_point_cloud2), out.path(name), where(bag, m));
      return;
    }
    const auto it = image_row.find(image_ordinal++);
    if (it == image_row.end()) return;
    std::snprintf(name, sizeof name, "sensor/images/%06zu.png", it->second);
    const std::string at = where(bag, m);
    const int w = static_cast<int>(info->width), h = static_cast<int>(info->height);
    cv::Mat image;
    std::string original_png;
    if (m.schema->name == ros::kImage) {
      image = raw_image(decoded(bag, m, ros::decode_image), at);
    } else {
      const ros::CompressedImage c = decoded(bag, m, ros::decode_compressed_image);
      const auto dims = compressed_size(c.data);
      if (!dims)
        throw std::runtime_error(at + ": CompressedImage format '" + c.format +
                                 "': the data is neither PNG nor JPEG");
      if (dims->first != w || dims->second != h)
        throw std::runtime_error(at + ": the image is " + std::to_string(dims->first) + " x " +
                                 std::to_string(dims->second) + " px, its CameraInfo says " +
                                 std::to_string(w) + " x " + std::to_string(h));
      const cv::Mat decoded_image = cv::imdecode(
          cv::Mat(1, static_cast<int>(c.data.size()), CV_8U, const_cast<char*>(c.data.data())),
          cv::IMREAD_UNCHANGED);
      if (decoded_image.empty())
        throw std::runtime_error(at + ": the compressed image does not decode");
      image = to_bgr8(decoded_image, at);
      if (c.data.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0 && decoded_image.channels() == 3 &&
          decoded_image.depth() == CV_8U && !distorted)
        original_png = c.data;  // kept byte for byte
    }
    if (image.cols != w || image.rows != h)
      throw std::runtime_error(at + ": the image is " + std::to_string(image.cols) + " x " +
                               std::to_string(image.rows) + " px, its CameraInfo says " +
                               std::to_string(w) + " x " + std::to_string(h));
    if (distorted) {
      cv::Mat undistorted;
      if (info->distortion_model == "equidistant")
        cv::fisheye::undistortImage(image, undistorted, K, D, K);
      else
        cv::undistort(image, undistorted, K, D, K);
      image = undistorted;
    }
    if (!original_png.empty()) {
      write_bytes(out.path(name), original_png);
    } else if (!cv::imwrite(out.path(name).string(), image)) {
      throw std::runtime_error(out.path(name).string() + ": cannot be written");
    }
  };
  reader.scan(pass2);
  return points;
}

}  // namespace

int cmd_import_mcap(const ImportMcapArgs& a) {
  if (a.every < 1) throw std::invalid_argument("--every must be >= 1");
  mcap::Reader reader(a.mcap);
  if (a.list) return list_bag(reader);
  OutputFolder out(a.out, "import-mcap", {a.mcap, a.aerial}, a.overwrite);
  const fs::path& bag = a.mcap;

  BagIndex ix = index_bag(reader, a);
  const std::vector<std::string>& camera_candidates = ix.camera_candidates;
  auto& images = ix.images;
  auto& infos = ix.infos;
  const auto& odometry = ix.odometry;
  const TfTree& statics = ix.statics;
  const auto& metadata = ix.metadata;
  const auto& aerial_attachments = ix.aerial_attachments;

  // The scans.
  const std::vector<Stamped> sorted = sorted_scans(ix, a);
  const std::string lidar_frame = sorted.front().frame;

  // The odometry (SLAM) trajectory of the base frame.
  std::string odom_frame;
  const std::vector<OdomSample> odom = odometry_trajectory(ix, a, odom_frame);
  // The calibration.
  const auto T_base_lidar = statics.lookup(a.base_frame, lidar_frame);
  if (!T_base_lidar)
    throw std::runtime_error(bag.string() + ": no transform from the base frame '" + a.base_frame +
                             "' to the lidar's frame '" + lidar_frame +
                             "' on /tf_static (its transforms: " + statics.list() +
                             "; --base-frame names the base)");
  std::string camera_topic;
  for (const auto& t : camera_candidates)
    if (images.count(t) && !images[t].empty()) {
      camera_topic = t;
      break;
    }
  if (a.camera_given && !a.camera_topic.empty() && camera_topic.empty())
    throw std::runtime_error(bag.string() +
                             ": no Image or CompressedImage messages on the camera topic " +
                             a.camera_topic + " (--camera-topic '' imports without images)");
  std::optional<ros::CameraInfo> info;
  std::optional<Eigen::Isometry3d> T_base_camera;
  std::string camera_frame;
  if (!camera_topic.empty()) {
    const std::string info_topic = camera_info_topic(camera_topic);
    if (!infos.count(info_topic))
      throw std::runtime_error(bag.string() + ": the camera " + camera_topic +
                               " has no sensor_msgs/msg/CameraInfo on " + info_topic +
                               " (its intrinsics); --camera-topic '' imports without images");
    info = infos[info_topic];
    camera_frame = images[camera_topic].front().frame;
    T_base_camera = statics.lookup(a.base_frame, camera_frame);
    if (!T_base_camera)
      throw std::runtime_error(bag.string() + ": no transform from the base frame '" +
                               a.base_frame + "' to the camera's frame '" + camera_frame +
                               "' on /tf_static (its transforms: " + statics.list() + ")");
    if (info->binning_x > 1 || info->binning_y > 1)
      throw std::runtime_error(bag.string() + ": " + info_topic +
                               ": binned camera images are not supported");
    const double fx = info->k[0], fy = info->k[4];
    if (!(fx > 0 && fy > 0))
      throw std::runtime_error(bag.string() + ": " + info_topic +
                               ": the intrinsic matrix k has no focal length");
    const bool distorted =
        std::any_of(info->d.begin(), info->d.end(), [](double v) { return v != 0.0; });
    if (distorted && info->distortion_model != "plumb_bob" &&
        info->distortion_model != "rational_polynomial" && info->distortion_model != "equidistant")
      throw std::runtime_error(bag.string() + ": " + info_topic + ": distortion model '" +
                               info->distortion_model +
                               "' is not supported (plumb_bob, rational_polynomial, equidistant)");
  }

  // The frames: every n-th scan that has an odometry pose; the nearest image within 50 ms.
  std::int64_t epoch = sorted.front().ns;
  if (metadata.count("mission_epoch_ns")) {
    try {
      epoch = std::stoll(metadata.at("mission_epoch_ns"));
    } catch (const std::exception&) {
      throw std::runtime_error(bag.string() +
                               ": metadata 'ugvreg': mission_epoch_ns is not a number");
    }
  }
  std::vector<Row> rows;
  std::size_t no_pose = 0;
  const std::vector<Stamped> camera_stamps = camera_topic.empty() ? std::vector<Stamped>{} : [&] {
    std::vector<Stamped> s = images[camera_topic];
    std::stable_sort(s.begin(), s.end(),
                     [](const Stamped& x, const Stamped& y) { return x.ns < y.ns; });
    return s;
  }();
  for (std::size_t k = 0; k < sorted.size(); k += static_cast<std::size_t>(a.every)) {
    const auto T = pose_at(odom, sorted[k].ns);
    if (!T) {
      ++no_pose;
      continue;
    }
    Row r{sorted[k].ns, sorted[k].ordinal, std::nullopt, *T};
    const auto it = std::lower_bound(camera_stamps.begin(), camera_stamps.end(), r.ns,
                                     [](const Stamped& s, std::int64_t t) { return s.ns < t; });
    std::int64_t best = 50000001;
    for (auto j = it == camera_stamps.begin() ? it : it - 1; j != camera_stamps.end() && j <= it;
         ++j)
      if (std::llabs(j->ns - r.ns) < best) best = std::llabs(j->ns - r.ns), r.image = j->ordinal;
    rows.push_back(r);
  }
  if (rows.empty())
    throw std::runtime_error(bag.string() + ": none of the " + std::to_string(sorted.size()) +
                             " scans has an odometry pose (" + std::to_string(odom.size()) +
                             " poses on " + (odometry.empty() ? "/tf" : a.odom_topic) +
                             ", none within 1 s around a scan)");

  // Pass 2: the scans and images of the frames.
  const std::size_t points = write_scans_and_images(reader, a, rows, camera_topic, info, out);

  // frames.csv, slam.txt, calibration.yaml, the aerial map.
  std::string frames = "index,t_s,scan,image\n",
              slam = "# t x y z qx qy qz qw (" + odom_frame + " -> " + a.base_frame + ")\n";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double t = static_cast<double>(rows[i].ns - epoch) * 1e-9;
    char line[128];
    std::snprintf(line, sizeof line, "%zu,%.9f,scans/%06zu.pcd,", i, t, i);
    frames += line;
    if (rows[i].image) {
      std::snprintf(line, sizeof line, "images/%06zu.png", i);
      frames += line;
    }
    frames += "\n";
    slam += tum_line(t, rows[i].pose.raw ? *rows[i].pose.raw : raw(rows[i].pose.T));
  }
  write_bytes(out.path("sensor/frames.csv"), frames);
  write_bytes(out.path("sensor/slam.txt"), slam);
  const auto calibration_of = [&](const std::string& frame, const Eigen::Isometry3d& T) {
    const auto direct = statics.direct(a.base_frame, frame);
    return yaml_transform(direct ? *direct : raw(T));
  };
  std::string calibration =
      "format: ugvreg-calibration-1\nT_base_lidar: " + calibration_of(lidar_frame, *T_base_lidar) +
      "\n";
  if (info) {
    calibration += "T_base_camera: " + calibration_of(camera_frame, *T_base_camera) + "\n";
    char cam[256];
    std::snprintf(cam, sizeof cam, "camera: {model: pinhole, width_px: %u, height_px: %u, ",
                  info->width, info->height);
    calibration += cam + std::string("fx_px: ") + num(info->k[0]) + ", fy_px: " + num(info->k[4]) +
                   ", cx_px: " + num(info->k[2]) + ", cy_px: " + num(info->k[5]) + "}\n";
  }
  if (metadata.count("lidar_model") && metadata.count("lidar_rotation_hz")) {
    YAML::Emitter y;
    y << YAML::Flow << YAML::BeginMap << YAML::Key << "model" << YAML::Value
      << metadata.at("lidar_model") << YAML::Key << "rotation_hz" << YAML::Value
      << metadata.at("lidar_rotation_hz") << YAML::EndMap;
    calibration += std::string("lidar: ") + y.c_str() + "\n";
  }
  write_bytes(out.path("sensor/calibration.yaml"), calibration);
  std::string aerial_source;
  if (!a.aerial.empty()) {
    for (const char* name : kAerialFiles)
      if (fs::is_regular_file(a.aerial / name))
        fs::copy_file(a.aerial / name, out.path(std::string("sensor/aerial/") + name));
    aerial_source = a.aerial.string();
  } else if (!aerial_attachments.empty()) {
    for (const auto& [name, data] : aerial_attachments)
      write_bytes(out.path("sensor/aerial/" + name), data);
    aerial_source = "the bag's attachments";
  }
  if (!aerial_source.empty()) {
    // The whole sensor/ as the localizer will read it: a problem is reported now, not later.
    const localizer::Dataset ds = localizer::Dataset::open(out.staging());
    for (std::size_t i = 0; i < ds.frames().size(); ++i) {
      (void)ds.load_scan(i);
      (void)ds.load_image(i);
    }
  }
  out.commit();
  const std::size_t with_images = static_cast<std::size_t>(
      std::count_if(rows.begin(), rows.end(), [](const Row& r) { return r.image.has_value(); }));
  std::printf(
      "dataset: %s (%zu frames from %zu scans on %s, every %d, %zu without an odometry pose; %zu "
      "points; %zu images from %s; "
      "SLAM from %s; aerial map %s)\n",
      a.out.c_str(), rows.size(), sorted.size(), a.lidar_topic.c_str(), a.every, no_pose, points,
      with_images, camera_topic.empty() ? "no camera" : camera_topic.c_str(),
      odometry.empty() ? "/tf" : a.odom_topic.c_str(),
      aerial_source.empty() ? "missing: add sensor/aerial/ (docs/DATASET.md) or pass --aerial"
                            : ("from " + aerial_source).c_str());
  return 0;
}

}  // namespace ugvreg
