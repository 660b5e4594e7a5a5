// `ugvreg export-mcap`: a dataset (and a localizer's estimates) as a ROS 2 bag, every message in
// time order (docs/INTEROP.md, "ROS 2 bags (MCAP)").
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <vector>

#include "bag_common.hpp"
#include "bag_export.hpp"
#include "cmd_mcap.hpp"
#include "localizer/dataset.hpp"
#include "mcap.hpp"
#include "output.hpp"
#include "ros_msgs.hpp"

namespace ugvreg {
using namespace bags;
using localizer::DatasetError;

namespace {

class BagWriter {
 public:
  BagWriter(const fs::path& file, mcap::WriterOptions options) : w_(file, std::move(options)) {}
  // A channel of one of ros_msgs.hpp's types; its schema written once.
  std::uint16_t channel(const std::string& topic, const std::string& type, bool latched = false) {
    auto it = schemas_.find(type);
    if (it == schemas_.end())
      it = schemas_.emplace(type, w_.add_schema(type, "ros2msg", ros::ros2msg_schema(type))).first;
    return w_.add_channel(it->second, topic, "cdr", qos(latched));
  }
  void write(std::uint16_t channel, std::int64_t ns, const std::string& cdr) {
    const auto t = static_cast<std::uint64_t>(ns);
    w_.write_message(channel, t, t, cdr, sequence_[channel]++);
  }
  mcap::Writer& raw() { return w_; }

 private:
  mcap::Writer w_;
  std::map<std::string, std::uint16_t> schemas_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
};

// Every message as (time, order, kind, index), written in time order.
enum Kind { kStatic, kAerial, kTf, kOdom, kScan, kImage, kTruth, kGps, kEstimate };
struct Event {
  std::int64_t ns;
  int kind;
  std::size_t index;
};

std::vector<Event> events_of(const std::vector<localizer::Frame>& frames,
                             const localizer::Calibration& calib,
                             const std::vector<localizer::StampedPose>& truth,
                             const std::vector<GpsFix>& gps, const std::vector<Estimate>& estimates,
                             const fs::path& dataset, const fs::path& estimates_file) {
  std::vector<Event> events;
  const std::int64_t t0 = stamp_ns(frames.front().t_s, dataset / "sensor/frames.csv");
  events.push_back({t0, kStatic, 0});
  events.push_back({t0, kAerial, 0});
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::int64_t ns = stamp_ns(frames[k].t_s, dataset / "sensor/frames.csv");
    events.push_back({ns, kTf, k});
    events.push_back({ns, kOdom, k});
    events.push_back({ns, kScan, k});
    if (!frames[k].image.empty()) {
      if (!calib.camera)
        throw DatasetError(dataset / "sensor/calibration.yaml",
                           "frames.csv names images, but there is no camera section");
      events.push_back({ns, kImage, k});
    }
  }
  for (std::size_t k = 0; k < truth.size(); ++k)
    events.push_back({stamp_ns(truth[k].t_s, dataset / "truth/poses.txt"), kTruth, k});
  for (std::size_t k = 0; k < gps.size(); ++k)
    events.push_back({stamp_ns(gps[k].t_s, dataset / "truth/gps_wgs84.csv"), kGps, k});
  for (std::size_t k = 0; k < estimates.size(); ++k)
    events.push_back({stamp_ns(estimates[k].t_s, estimates_file), kEstimate, k});
  std::stable_sort(events.begin(), events.end(), [](const Event& x, const Event& y) {
    return x.ns != y.ns ? x.ns < y.ns : x.kind < y.kind;
  });
  return events;
}

// The metadata record "ugvreg": the bag's format, mission epoch and base frame, the lidar.
void write_metadata(mcap::Writer& w, const std::string& lidar_model,
                    const std::optional<double>& lidar_rotation_hz) {
  mcap::Metadata meta;
  meta.name = "ugvreg";
  meta.metadata = {{"format", "ugvreg-mcap-1"},
                   {"mission_epoch_ns", std::to_string(kEpochNs)},
                   {"base_frame", kBaseFrame},
                   {"ugvreg_version", UGVREG_VERSION}};
  if (!lidar_model.empty()) meta.metadata["lidar_model"] = lidar_model;
  if (lidar_rotation_hz) meta.metadata["lidar_rotation_hz"] = num(*lidar_rotation_hz);
  w.write_metadata(meta);
}

// The aerial map's files as attachments (import-mcap restores them by name).
void write_map_files(mcap::Writer& w, const fs::path& map_dir, std::int64_t t0) {
  for (const char* name : kAerialFiles) {
    const fs::path file = map_dir / name;
    if (!fs::is_regular_file(file)) continue;
    mcap::Attachment att;
    att.log_time = static_cast<std::uint64_t>(t0);
    att.name = std::string(kAerialPrefix) + name;
    const std::string ext = file.extension().string();
    att.media_type = ext == ".png"    ? "image/png"
                     : ext == ".tiff" ? "image/tiff"
                     : ext == ".yaml" ? "application/yaml"
                                      : "text/plain";
    att.data = read_bytes(file);
    w.write_attachment(att);
  }
}

// The DEM as a 32FC1 image in the map frame.
ros::Image dem_image(const cv::Mat& dem, std::int64_t ns) {
  ros::Image d;
  d.header = header(ns, kMapFrame);
  d.height = static_cast<std::uint32_t>(dem.rows);
  d.width = static_cast<std::uint32_t>(dem.cols);
  d.encoding = "32FC1";
  d.step = d.width * 4;
  d.data.resize(static_cast<std::size_t>(d.step) * d.height);
  for (int r = 0; r < dem.rows; ++r)
    std::memcpy(d.data.data() + static_cast<std::size_t>(r) * d.step, dem.ptr(r), d.step);
  return d;
}

// A camera image: a PNG or JPEG file as it is, any other image encoded as PNG.
ros::CompressedImage image_message(const cv::Mat& image, const fs::path& file, std::int64_t ns) {
  ros::CompressedImage m;
  m.header = header(ns, kCameraFrame);
  m.format = image_format(file);
  if (m.format.empty()) {
    std::vector<unsigned char> png;
    cv::imencode(".png", image, png);
    m.format = "png";
    m.data.assign(png.begin(), png.end());
  } else {
    m.data = read_bytes(file);
  }
  return m;
}

// The pinhole camera's intrinsics (the dataset's images are undistorted).
ros::CameraInfo camera_info(const localizer::PinholeIntrinsics& k, std::int64_t ns) {
  ros::CameraInfo info;
  info.header = header(ns, kCameraFrame);
  info.width = static_cast<std::uint32_t>(k.width_px);
  info.height = static_cast<std::uint32_t>(k.height_px);
  info.distortion_model = "plumb_bob";
  info.d.assign(5, 0.0);
  info.k = {k.fx_px, 0, k.cx_px, 0, k.fy_px, k.cy_px, 0, 0, 1};
  info.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.p = {k.fx_px, 0, k.cx_px, 0, 0, k.fy_px, k.cy_px, 0, 0, 0, 1, 0};
  return info;
}

// A GPS fix of the base frame, without altitude.
ros::NavSatFix gps_fix(const GpsFix& fix, std::int64_t ns) {
  ros::NavSatFix m;
  m.header = header(ns, kBaseFrame);
  m.status = 0;
  m.service = 1;
  m.latitude = fix.lat_deg;
  m.longitude = fix.lon_deg;
  m.altitude = std::numeric_limits<double>::quiet_NaN();
  return m;
}

// A localizer estimate in the map frame: x, y, yaw and their covariance.
ros::PoseWithCovarianceStamped estimate_pose(const Estimate& est, std::int64_t ns) {
  ros::PoseWithCovarianceStamped m;
  m.header = header(ns, kMapFrame);
  m.pose.position = {est.x, est.y, 0.0};
  m.pose.orientation = {0.0, 0.0, std::sin(est.yaw / 2), std::cos(est.yaw / 2)};
  m.covariance[0] = est.cxx;
  m.covariance[1] = m.covariance[6] = est.cxy;
  m.covariance[7] = est.cyy;
  m.covariance[35] = est.yaw_sigma * est.yaw_sigma;
  return m;
}

}  // namespace

int cmd_export_mcap(const ExportMcapArgs& a) {
  const auto compression = mcap::parse_compression(a.compression);
  if (!compression) throw std::invalid_argument("--compression must be zstd, lz4 or none");
  check_output_file(a.out, {a.dataset, a.estimates}, a.overwrite);
  const fs::path parent = fs::absolute(a.out).parent_path();
  if (!fs::is_directory(parent))
    throw OutputError("--out '" + a.out.string() + "': the folder " + parent.string() +
                      " does not exist");

  // Everything is read and checked before the bag is started.
  const localizer::Dataset ds = localizer::Dataset::open(a.dataset);
  const localizer::Calibration& calib = ds.calibration();
  const fs::path sensor = a.dataset / "sensor";
  std::string lidar_model;
  RawTransform raw_lidar, raw_camera;
  try {
    const YAML::Node calibration = YAML::LoadFile((sensor / "calibration.yaml").string());
    const YAML::Node lidar = calibration["lidar"];
    if (lidar && lidar["model"]) lidar_model = lidar["model"].as<std::string>();
    raw_lidar = raw_calibration(calibration, "T_base_lidar");
    if (calib.camera) raw_camera = raw_calibration(calibration, "T_base_camera");
  } catch (const std::exception& e) {
    throw DatasetError(sensor / "calibration.yaml", e.what());
  }
  std::vector<localizer::StampedPose> truth;
  std::vector<GpsFix> gps;
  if (fs::exists(a.dataset / "truth/poses.txt"))
    truth = localizer::read_tum(a.dataset / "truth/poses.txt");
  if (fs::exists(a.dataset / "truth/gps_wgs84.csv"))
    gps = read_gps_wgs84(a.dataset / "truth/gps_wgs84.csv");
  std::vector<Estimate> estimates;
  if (!a.estimates.empty()) estimates = read_estimates(a.estimates);
  const auto& frames = ds.frames();
  const std::vector<std::array<double, 8>> slam = raw_tum(sensor / "slam.txt");
  if (slam.size() != ds.slam().size())
    throw DatasetError(sensor / "slam.txt", "changed while it was read");
  const fs::path map_dir = sensor / "aerial";

  const std::int64_t t0 = stamp_ns(frames.front().t_s, sensor / "frames.csv");
  const std::vector<Event> events =
      events_of(frames, calib, truth, gps, estimates, a.dataset, a.estimates);

  TemporaryFile tmp(a.out);
  mcap::WriterOptions options;
  options.compression = *compression;
  options.library = "ugvreg " UGVREG_VERSION " export-mcap";
  BagWriter bag(tmp.path(), options);
  const std::uint16_t ch_static = bag.channel("/tf_static", ros::kTFMessage, true);
  const std::uint16_t ch_tf = bag.channel("/tf", ros::kTFMessage);
  const std::uint16_t ch_odom = bag.channel("/odom", ros::kOdometry);
  const std::uint16_t ch_scan = bag.channel(kScanTopic, ros::kPointCloud2);
  const std::uint16_t ch_image = bag.channel(kImageTopic, ros::kCompressedImage);
  const std::uint16_t ch_info = bag.channel(kCameraInfoTopic, ros::kCameraInfo);
  const std::uint16_t ch_ortho =
      bag.channel("/ugvreg/aerial/orthophoto", ros::kCompressedImage, true);
  const std::uint16_t ch_dem = bag.channel("/ugvreg/aerial/dem", ros::kImage, true);
  const std::uint16_t ch_gps = bag.channel("/gps/fix", ros::kNavSatFix);
  const std::uint16_t ch_estimate =
      bag.channel("/ugvreg/estimate", ros::kPoseWithCovarianceStamped);
  const std::uint16_t ch_status = bag.channel("/ugvreg/estimate/status", ros::kString);

  write_metadata(bag.raw(), lidar_model, calib.lidar_rotation_hz);
  write_map_files(bag.raw(), map_dir, t0);

  std::size_t n_scans = 0, n_images = 0;
  for (const Event& e : events) {
    switch (e.kind) {
      case kStatic: {
        ros::TFMessage m;
        m.transforms.push_back(transform(e.ns, kBaseFrame, kLidarFrame, raw_lidar));
        if (calib.camera)
          m.transforms.push_back(transform(e.ns, kBaseFrame, kCameraFrame, raw_camera));
        bag.write(ch_static, e.ns, ros::encode(m));
        break;
      }
      case kAerial: {
        ros::CompressedImage ortho;
        ortho.header = header(e.ns, kMapFrame);
        ortho.format = "png";
        ortho.data = read_bytes(map_dir / "orthophoto.png");
        bag.write(ch_ortho, e.ns, ros::encode(ortho));
        bag.write(ch_dem, e.ns, ros::encode(dem_image(ds.aerial().dem_m, e.ns)));
        break;
      }
      case kTf: {
        ros::TFMessage m;
        const auto& v = slam[e.index];
        m.transforms.push_back(
            transform(e.ns, kOdomFrame, kBaseFrame,
                      RawTransform{{v[1], v[2], v[3]}, {v[4], v[5], v[6], v[7]}}));
        bag.write(ch_tf, e.ns, ros::encode(m));
        break;
      }
      case kTruth: {
        ros::TFMessage m;
        m.transforms.push_back(transform(e.ns, kMapFrame, kTruthFrame, truth[e.index].T));
        bag.write(ch_tf, e.ns, ros::encode(m));
        break;
      }
      case kOdom: {
        ros::Odometry m;
        m.header = header(e.ns, kOdomFrame);
        m.child_frame_id = kBaseFrame;
        const auto& v = slam[e.index];
        m.pose.position = {v[1], v[2], v[3]};
        m.pose.orientation = {v[4], v[5], v[6], v[7]};
        bag.write(ch_odom, e.ns, ros::encode(m));
        break;
      }
      case kScan:
        bag.write(ch_scan, e.ns, ros::encode(scan_cloud(frames[e.index].scan, e.ns)));
        ++n_scans;
        break;
      case kImage: {
        const cv::Mat image = ds.load_image(e.index);  // checked against the camera's size
        bag.write(ch_image, e.ns, ros::encode(image_message(image, frames[e.index].image, e.ns)));
        bag.write(ch_info, e.ns, ros::encode(camera_info(*calib.camera, e.ns)));
        ++n_images;
        break;
      }
      case kGps: {
        bag.write(ch_gps, e.ns, ros::encode(gps_fix(gps[e.index], e.ns)));
        break;
      }
      case kEstimate: {
        const Estimate& est = estimates[e.index];
        if (est.has_pose) {
          bag.write(ch_estimate, e.ns, ros::encode(estimate_pose(est, e.ns)));
        }
        bag.write(ch_status, e.ns, ros::encode(ros::String{est.status}));
        break;
      }
      default:
        break;
    }
  }
  bag.raw().close();
  tmp.commit();
  std::printf(
      "bag: %s (%zu scans, %zu images, %zu SLAM poses, %zu true poses, %zu GPS fixes, %zu "
      "estimates; %s chunks)\n",
      a.out.c_str(), n_scans, n_images, ds.slam().size(), truth.size(), gps.size(),
      estimates.size(),
      *compression == mcap::Compression::kNone ? "uncompressed"
                                               : mcap::compression_name(*compression));
  return 0;
}

}  // namespace ugvreg
