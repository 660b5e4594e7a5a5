#pragma once
// What `ugvreg export-mcap` (cmd_export_mcap.cpp) and `ugvreg import-mcap` (cmd_import_mcap.cpp)
// share: the frames, topics and epoch of the bags ugvreg writes (docs/INTEROP.md), whole-file
// reads and writes, transforms as ROS messages, and a file renamed onto its name once complete.

#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "ros_msgs.hpp"

namespace ugvreg::bags {
namespace fs = std::filesystem;

// Mission time t is Unix time kEpochNs + t, the epoch of the simulator's lidar.pcap
// (2026-01-01T00:00:00Z; docs/INTEROP.md).
constexpr std::int64_t kEpochNs = 1767225600LL * 1000000000LL;

// The frames of the bags ugvreg writes (docs/INTEROP.md).
constexpr const char* kBaseFrame = "base_link";
constexpr const char* kTruthFrame = "base_link_truth";
constexpr const char* kLidarFrame = "velodyne";
constexpr const char* kCameraFrame = "camera_optical";
constexpr const char* kOdomFrame = "odom";
constexpr const char* kMapFrame = "map";

constexpr const char* kScanTopic = "/velodyne_points";
constexpr const char* kImageTopic = "/camera/image_raw/compressed";
constexpr const char* kCameraInfoTopic = "/camera/camera_info";

// Attachments that carry the aerial map's files (import restores exactly these names).
inline const char* const kAerialFiles[] = {"map.yaml",       "orthophoto.png",        "dem.tiff",
                                           "orthophoto.pgw", "orthophoto.prj",        "dem.tfw",
                                           "dem.prj",        "orthophoto.png.aux.xml"};
constexpr const char* kAerialPrefix = "ugvreg/sensor/aerial/";

// The numbers of a transform exactly as a file or a bag has them.
struct RawTransform {
  ros::Vector3 t;
  ros::Quaternion q;
};

std::string read_bytes(const fs::path& file);
void write_bytes(const fs::path& file, const std::string& bytes);
// The shortest text that reads back as the same double.
std::string num(double v);
// Mission time t_s as Unix nanoseconds; throws DatasetError naming `file` beyond 10^9 s.
std::int64_t stamp_ns(double t_s, const fs::path& file);
ros::Header header(std::int64_t ns, const std::string& frame);
ros::Vector3 to_ros(const Eigen::Vector3d& v);
ros::Quaternion to_ros(const Eigen::Quaterniond& q);
// A transform from a bag: finite, a rotation of near unit length (normalised).
std::optional<Eigen::Isometry3d> isometry(const ros::Vector3& t, const ros::Quaternion& q);
ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const Eigen::Isometry3d& T);
ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const RawTransform& T);
// rosbag2's offered_qos_profiles (Humble's numeric form): reliable, volatile or transient_local.
std::map<std::string, std::string> qos(bool latched);

// A file written beside its final name and renamed onto it only once complete.
class TemporaryFile {
 public:
  explicit TemporaryFile(const fs::path& final_file)
      : final_(final_file),
        tmp_(final_file.parent_path() /
             ("." + final_file.filename().string() + ".tmp-" + std::to_string(::getpid()))) {}
  ~TemporaryFile() {
    std::error_code ignored;
    if (!done_) fs::remove(tmp_, ignored);
  }
  const fs::path& path() const { return tmp_; }
  void commit() {
    std::error_code ec;
    fs::rename(tmp_, final_, ec);
    if (ec) throw std::runtime_error(final_.string() + ": cannot be replaced: " + ec.message());
    done_ = true;
  }

 private:
  fs::path final_, tmp_;
  bool done_ = false;
};

}  // namespace ugvreg::bags
