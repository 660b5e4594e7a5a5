#pragma once
// The ROS 2 messages ugvreg reads and writes in MCAP bags, in CDR (XCDR1, as rosbag2 records them:
// a 4-byte encapsulation header, 00 01 for little-endian, 00 00 for big-endian, then every
// primitive aligned to its size counted from the end of that header), and their ros2msg schemas
// as rosbag2 writes them into a bag (the type's .msg text, then each dependency after a line of
// 80 '=' and "MSG: pkg/Type"). Decoders check every length against the message before they
// allocate and throw CdrError naming the field and the byte; nothing here prints.
//   ros_cdr.hpp/.cpp   the CDR writer and reader
//   ros_schemas.cpp    the ros2msg schema texts
//   ros_msgs.cpp       each message's fields, once, for both the encoder and the decoder

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ros_cdr.hpp"

namespace ugvreg::ros {

// --- messages -------------------------------------------------------------------------------
struct Time {
  std::int32_t sec = 0;
  std::uint32_t nanosec = 0;
};
std::int64_t to_ns(const Time& t);
Time from_ns(std::int64_t ns);  // ns >= 0

struct Header {
  Time stamp;
  std::string frame_id;
};

struct PointField {
  enum Type : std::uint8_t {
    kInt8 = 1,
    kUint8 = 2,
    kInt16 = 3,
    kUint16 = 4,
    kInt32 = 5,
    kUint32 = 6,
    kFloat32 = 7,
    kFloat64 = 8
  };
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = kFloat32;
  std::uint32_t count = 1;
};
std::size_t point_field_size(std::uint8_t datatype);  // 0 for an unknown type

struct PointCloud2 {
  Header header;
  std::uint32_t height = 1, width = 0;
  std::vector<PointField> fields;
  bool is_bigendian = false;
  std::uint32_t point_step = 0, row_step = 0;
  std::string data;
  bool is_dense = true;
};

struct Image {
  Header header;
  std::uint32_t height = 0, width = 0;
  std::string encoding;
  std::uint8_t is_bigendian = 0;
  std::uint32_t step = 0;
  std::string data;
};

struct CompressedImage {
  Header header;
  std::string format;
  std::string data;
};

struct CameraInfo {
  Header header;
  std::uint32_t height = 0, width = 0;
  std::string distortion_model;
  std::vector<double> d;
  std::array<double, 9> k{}, r{};
  std::array<double, 12> p{};
  std::uint32_t binning_x = 0, binning_y = 0;
  std::uint32_t roi_x_offset = 0, roi_y_offset = 0, roi_height = 0, roi_width = 0;
  bool roi_do_rectify = false;
};

struct Vector3 {
  double x = 0, y = 0, z = 0;
};
struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};
struct Pose {
  Vector3 position;  // geometry_msgs/Point: the same three float64
  Quaternion orientation;
};

struct Odometry {
  Header header;
  std::string child_frame_id;
  Pose pose;
  std::array<double, 36> pose_covariance{};
  Vector3 linear, angular;
  std::array<double, 36> twist_covariance{};
};

struct TransformStamped {
  Header header;
  std::string child_frame_id;
  Vector3 translation;
  Quaternion rotation;
};
struct TFMessage {
  std::vector<TransformStamped> transforms;
};

struct NavSatFix {
  Header header;
  std::int8_t status = 0;     // NavSatStatus.status: -1 no fix, 0 fix, 1 SBAS, 2 GBAS
  std::uint16_t service = 1;  // NavSatStatus.service: 1 GPS
  double latitude = 0, longitude = 0, altitude = 0;
  std::array<double, 9> position_covariance{};
  std::uint8_t position_covariance_type =
      0;  // 0 unknown, 1 approximated, 2 diagonal known, 3 known
};

struct PoseWithCovarianceStamped {
  Header header;
  Pose pose;
  std::array<double, 36> covariance{};  // row-major over x, y, z, rotation about x, y, z
};

struct String {
  std::string data;
};

// Schema names, as in the bag ("sensor_msgs/msg/PointCloud2").
inline constexpr const char* kPointCloud2 = "sensor_msgs/msg/PointCloud2";
inline constexpr const char* kImage = "sensor_msgs/msg/Image";
inline constexpr const char* kCompressedImage = "sensor_msgs/msg/CompressedImage";
inline constexpr const char* kCameraInfo = "sensor_msgs/msg/CameraInfo";
inline constexpr const char* kOdometry = "nav_msgs/msg/Odometry";
inline constexpr const char* kTFMessage = "tf2_msgs/msg/TFMessage";
inline constexpr const char* kNavSatFix = "sensor_msgs/msg/NavSatFix";
inline constexpr const char* kPoseWithCovarianceStamped =
    "geometry_msgs/msg/PoseWithCovarianceStamped";
inline constexpr const char* kString = "std_msgs/msg/String";

// The ros2msg schema text of one of the types above, with its dependencies; throws
// std::invalid_argument for another name.
std::string ros2msg_schema(const std::string& type);

std::string encode(const PointCloud2& m);
std::string encode(const Image& m);
std::string encode(const CompressedImage& m);
std::string encode(const CameraInfo& m);
std::string encode(const Odometry& m);
std::string encode(const TFMessage& m);
std::string encode(const NavSatFix& m);
std::string encode(const PoseWithCovarianceStamped& m);
std::string encode(const String& m);

// Decoders throw CdrError; trailing bytes after the last field are allowed (CDR pads a message
// to a multiple of 4, and newer message versions may append fields).
PointCloud2 decode_point_cloud2(std::string_view message);
Image decode_image(std::string_view message);
CompressedImage decode_compressed_image(std::string_view message);
CameraInfo decode_camera_info(std::string_view message);
Odometry decode_odometry(std::string_view message);
TFMessage decode_tf_message(std::string_view message);
NavSatFix decode_nav_sat_fix(std::string_view message);
PoseWithCovarianceStamped decode_pose_with_covariance_stamped(std::string_view message);
String decode_string(std::string_view message);
Header decode_header(
    std::string_view message);  // the std_msgs/Header a stamped message starts with

}  // namespace ugvreg::ros
