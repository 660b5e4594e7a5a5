#include "ros_msgs.hpp"

#include <cstring>
#include <map>
#include <set>

namespace ugvreg::ros {

namespace {

template <class T>
T byteswap(T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// --- schemas --------------------------------------------------------------------------------
// Each type's own .msg fields and the types it names (in order of first use).
struct Definition {
  const char* text;
  std::vector<const char*> uses;
};

const std::map<std::string, Definition>& definitions() {
  static const std::map<std::string, Definition> d = {
      {"builtin_interfaces/Time", {"int32 sec\nuint32 nanosec\n", {}}},
      {"std_msgs/Header",
       {"builtin_interfaces/Time stamp\nstring frame_id\n", {"builtin_interfaces/Time"}}},
      {"std_msgs/String", {"string data\n", {}}},
      {"sensor_msgs/PointField",
       {"uint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\nuint8 INT32 = "
        "5\nuint8 UINT32 = 6\n"
        "uint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\n\nstring name\nuint32 offset\nuint8 "
        "datatype\nuint32 count\n",
        {}}},
      {"sensor_msgs/PointCloud2",
       {"std_msgs/Header header\nuint32 height\nuint32 width\nsensor_msgs/PointField[] "
        "fields\nbool is_bigendian\n"
        "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n",
        {"std_msgs/Header", "sensor_msgs/PointField"}}},
      {"sensor_msgs/Image",
       {"std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 "
        "is_bigendian\nuint32 step\nuint8[] data\n",
        {"std_msgs/Header"}}},
      {"sensor_msgs/CompressedImage",
       {"std_msgs/Header header\nstring format\nuint8[] data\n", {"std_msgs/Header"}}},
      {"sensor_msgs/RegionOfInterest",
       {"uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n", {}}},
      {"sensor_msgs/CameraInfo",
       {"std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] "
        "d\nfloat64[9] k\n"
        "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 "
        "binning_y\nsensor_msgs/RegionOfInterest roi\n",
        {"std_msgs/Header", "sensor_msgs/RegionOfInterest"}}},
      {"geometry_msgs/Point", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/Vector3", {"float64 x\nfloat64 y\nfloat64 z\n", {}}},
      {"geometry_msgs/Quaternion", {"float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", {}}},
      {"geometry_msgs/Pose",
       {"geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        {"geometry_msgs/Point", "geometry_msgs/Quaternion"}}},
      {"geometry_msgs/PoseWithCovariance",
       {"geometry_msgs/Pose pose\nfloat64[36] covariance\n", {"geometry_msgs/Pose"}}},
      {"geometry_msgs/Twist",
       {"geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
        {"geometry_msgs/Vector3"}}},
      {"geometry_msgs/TwistWithCovariance",
       {"geometry_msgs/Twist twist\nfloat64[36] covariance\n", {"geometry_msgs/Twist"}}},
      {"geometry_msgs/Transform",
       {"geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        {"geometry_msgs/Vector3", "geometry_msgs/Quaternion"}}},
      {"geometry_msgs/TransformStamped",
       {"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        {"std_msgs/Header", "geometry_msgs/Transform"}}},
      {"geometry_msgs/PoseWithCovarianceStamped",
       {"std_msgs/Header header\ngeometry_msgs/PoseWithCovariance pose\n",
        {"std_msgs/Header", "geometry_msgs/PoseWithCovariance"}}},
      {"tf2_msgs/TFMessage",
       {"geometry_msgs/TransformStamped[] transforms\n", {"geometry_msgs/TransformStamped"}}},
      {"nav_msgs/Odometry",
       {"std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n",
        {"std_msgs/Header", "geometry_msgs/PoseWithCovariance",
         "geometry_msgs/TwistWithCovariance"}}},
      {"sensor_msgs/NavSatStatus",
       {"int8 STATUS_NO_FIX = -1\nint8 STATUS_FIX = 0\nint8 STATUS_SBAS_FIX = 1\nint8 "
        "STATUS_GBAS_FIX = 2\n"
        "uint16 SERVICE_GPS = 1\nuint16 SERVICE_GLONASS = 2\nuint16 SERVICE_COMPASS = 4\nuint16 "
        "SERVICE_GALILEO = 8\n\n"
        "int8 status\nuint16 service\n",
        {}}},
      {"sensor_msgs/NavSatFix",
       {"std_msgs/Header header\nsensor_msgs/NavSatStatus status\nfloat64 latitude\nfloat64 "
        "longitude\nfloat64 altitude\n"
        "float64[9] position_covariance\nuint8 COVARIANCE_TYPE_UNKNOWN = 0\nuint8 "
        "COVARIANCE_TYPE_APPROXIMATED = 1\n"
        "uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN = 2\nuint8 COVARIANCE_TYPE_KNOWN = 3\nuint8 "
        "position_covariance_type\n",
        {"std_msgs/Header", "sensor_msgs/NavSatStatus"}}},
  };
  return d;
}

void collect(const std::string& type, std::vector<std::string>& order,
             std::set<std::string>& seen) {
  for (const char* dep : definitions().at(type).uses) {
    if (!seen.insert(dep).second) continue;
    order.push_back(dep);
    collect(dep, order, seen);
  }
}

// --- decoding helpers -----------------------------------------------------------------------
Time read_time(CdrReader& r) {
  Time t;
  t.sec = r.i32("header.stamp.sec");
  t.nanosec = r.u32("header.stamp.nanosec");
  return t;
}
Header read_header(CdrReader& r) {
  Header h;
  h.stamp = read_time(r);
  h.frame_id = r.string("header.frame_id");
  return h;
}
void write_header(CdrWriter& w, const Header& h) {
  w.i32(h.stamp.sec);
  w.u32(h.stamp.nanosec);
  w.string(h.frame_id);
}
Vector3 read_vector3(CdrReader& r, const char* field) {
  Vector3 v;
  v.x = r.f64(field);
  v.y = r.f64(field);
  v.z = r.f64(field);
  return v;
}
void write_vector3(CdrWriter& w, const Vector3& v) {
  w.f64(v.x);
  w.f64(v.y);
  w.f64(v.z);
}
Quaternion read_quaternion(CdrReader& r, const char* field) {
  Quaternion q;
  q.x = r.f64(field);
  q.y = r.f64(field);
  q.z = r.f64(field);
  q.w = r.f64(field);
  return q;
}
void write_quaternion(CdrWriter& w, const Quaternion& q) {
  w.f64(q.x);
  w.f64(q.y);
  w.f64(q.z);
  w.f64(q.w);
}
Pose read_pose(CdrReader& r) {
  Pose p;
  p.position = read_vector3(r, "pose.position");
  p.orientation = read_quaternion(r, "pose.orientation");
  return p;
}
void write_pose(CdrWriter& w, const Pose& p) {
  write_vector3(w, p.position);
  write_quaternion(w, p.orientation);
}

}  // namespace

// --- CDR ------------------------------------------------------------------------------------
CdrWriter::CdrWriter() { buf_.assign("\x00\x01\x00\x00", 4); }

void CdrWriter::align(std::size_t n) {
  while ((buf_.size() - 4) % n != 0) buf_.push_back('\0');
}
template <class T>
void CdrWriter::put(T v) {
  align(sizeof(T));
  char b[sizeof(T)];
  std::memcpy(b, &v,
              sizeof(T));  // this project builds for little-endian machines only (x86-64, arm64)
  buf_.append(b, sizeof(T));
}
void CdrWriter::string(std::string_view s) {
  u32(static_cast<std::uint32_t>(s.size() + 1));
  buf_.append(s);
  buf_.push_back('\0');
}
void CdrWriter::bytes(std::string_view data) {
  u32(static_cast<std::uint32_t>(data.size()));
  buf_.append(data);
}
void CdrWriter::f64_array(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) f64(v[i]);
}
void CdrWriter::f64_sequence(const std::vector<double>& v) {
  u32(static_cast<std::uint32_t>(v.size()));
  f64_array(v.data(), v.size());
}

CdrReader::CdrReader(std::string_view message) : data_(message) {
  if (message.size() < 4)
    throw CdrError("shorter than the 4-byte CDR encapsulation header (" +
                   std::to_string(message.size()) + " bytes)");
  const unsigned id = static_cast<unsigned>(static_cast<unsigned char>(message[0])) << 8 |
                      static_cast<unsigned char>(message[1]);
  if (id == 0x0001)
    little_ = true;
  else if (id == 0x0000)
    little_ = false;
  else {
    char buf[96];
    std::snprintf(
        buf, sizeof buf,
        "CDR encapsulation 0x%04X is not plain XCDR1 (0x0001 little-endian or 0x0000 big-endian)",
        id);
    throw CdrError(buf);
  }
}

void CdrReader::fail(const char* field, const std::string& problem) const {
  throw CdrError(std::string("field '") + field + "' at byte " + std::to_string(pos_) + ": " +
                 problem);
}
void CdrReader::align(std::size_t n, const char* field) {
  const std::size_t pad = (n - (pos_ - 4) % n) % n;
  if (pad > remaining())
    fail(field, "the message ends (" + std::to_string(data_.size()) + " bytes)");
  pos_ += pad;
}
std::string_view CdrReader::take(std::size_t n, const char* field) {
  if (n > remaining())
    fail(field, "needs " + std::to_string(n) + " bytes, the message has " +
                    std::to_string(remaining()) + " left");
  const std::string_view v = data_.substr(pos_, n);
  pos_ += n;
  return v;
}
template <class T>
T CdrReader::get(const char* field) {
  align(sizeof(T), field);
  T v;
  std::memcpy(&v, take(sizeof(T), field).data(), sizeof(T));
  return little_ ? v : byteswap(v);
}
std::uint8_t CdrReader::u8(const char* field) {
  return static_cast<std::uint8_t>(take(1, field)[0]);
}
bool CdrReader::boolean(const char* field) {
  const std::uint8_t v = u8(field);
  if (v > 1) fail(field, "a bool of value " + std::to_string(v));
  return v == 1;
}
std::string CdrReader::string(const char* field) {
  const std::uint32_t n = u32(field);
  if (n == 0) return {};  // some writers send an empty string without its NUL
  const std::string_view s = take(n, field);
  if (s.back() != '\0') fail(field, "a string without its terminating NUL");
  return std::string(s.substr(0, s.size() - 1));
}
std::string_view CdrReader::bytes(const char* field) { return take(u32(field), field); }
void CdrReader::f64_array(double* v, std::size_t n, const char* field) {
  for (std::size_t i = 0; i < n; ++i) v[i] = f64(field);
}
std::vector<double> CdrReader::f64_sequence(const char* field) {
  const std::uint32_t n = sequence_length(field, 8);
  std::vector<double> v(n);
  f64_array(v.data(), n, field);
  return v;
}
std::uint32_t CdrReader::sequence_length(const char* field, std::size_t min_bytes) {
  const std::uint32_t n = u32(field);
  if (min_bytes > 0 && n > remaining() / min_bytes)
    fail(field, "a sequence of " + std::to_string(n) + " elements in " +
                    std::to_string(remaining()) + " bytes");
  return n;
}

// --- messages -------------------------------------------------------------------------------
std::int64_t to_ns(const Time& t) {
  return static_cast<std::int64_t>(t.sec) * 1000000000 + t.nanosec;
}
Time from_ns(std::int64_t ns) {
  Time t;
  t.sec = static_cast<std::int32_t>(ns / 1000000000);
  t.nanosec = static_cast<std::uint32_t>(ns % 1000000000);
  return t;
}

std::size_t point_field_size(std::uint8_t datatype) {
  switch (datatype) {
    case PointField::kInt8:
    case PointField::kUint8:
      return 1;
    case PointField::kInt16:
    case PointField::kUint16:
      return 2;
    case PointField::kInt32:
    case PointField::kUint32:
    case PointField::kFloat32:
      return 4;
    case PointField::kFloat64:
      return 8;
    default:
      return 0;
  }
}

std::string ros2msg_schema(const std::string& type) {
  // "sensor_msgs/msg/PointCloud2" -> "sensor_msgs/PointCloud2"
  const std::size_t slash = type.find("/msg/");
  const std::string key =
      slash == std::string::npos ? type : type.substr(0, slash) + "/" + type.substr(slash + 5);
  if (!definitions().count(key))
    throw std::invalid_argument("no ros2msg schema for '" + type + "'");
  std::string text = definitions().at(key).text;
  std::vector<std::string> order;
  std::set<std::string> seen{key};
  collect(key, order, seen);
  for (const std::string& dep : order)
    text += "\n" + std::string(80, '=') + "\nMSG: " + dep + "\n" + definitions().at(dep).text;
  return text;
}

std::string encode(const PointCloud2& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.u32(m.height);
  w.u32(m.width);
  w.sequence_length(m.fields.size());
  for (const PointField& f : m.fields) {
    w.string(f.name);
    w.u32(f.offset);
    w.u8(f.datatype);
    w.u32(f.count);
  }
  w.boolean(m.is_bigendian);
  w.u32(m.point_step);
  w.u32(m.row_step);
  w.bytes(m.data);
  w.boolean(m.is_dense);
  return w.take();
}
PointCloud2 decode_point_cloud2(std::string_view message) {
  CdrReader r(message);
  PointCloud2 m;
  m.header = read_header(r);
  m.height = r.u32("height");
  m.width = r.u32("width");
  const std::uint32_t n = r.sequence_length("fields", 13);
  for (std::uint32_t i = 0; i < n; ++i) {
    PointField f;
    f.name = r.string("fields.name");
    f.offset = r.u32("fields.offset");
    f.datatype = r.u8("fields.datatype");
    f.count = r.u32("fields.count");
    m.fields.push_back(std::move(f));
  }
  m.is_bigendian = r.boolean("is_bigendian");
  m.point_step = r.u32("point_step");
  m.row_step = r.u32("row_step");
  m.data = r.bytes("data");
  m.is_dense = r.boolean("is_dense");
  return m;
}

std::string encode(const Image& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.u32(m.height);
  w.u32(m.width);
  w.string(m.encoding);
  w.u8(m.is_bigendian);
  w.u32(m.step);
  w.bytes(m.data);
  return w.take();
}
Image decode_image(std::string_view message) {
  CdrReader r(message);
  Image m;
  m.header = read_header(r);
  m.height = r.u32("height");
  m.width = r.u32("width");
  m.encoding = r.string("encoding");
  m.is_bigendian = r.u8("is_bigendian");
  m.step = r.u32("step");
  m.data = r.bytes("data");
  return m;
}

std::string encode(const CompressedImage& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.string(m.format);
  w.bytes(m.data);
  return w.take();
}
CompressedImage decode_compressed_image(std::string_view message) {
  CdrReader r(message);
  CompressedImage m;
  m.header = read_header(r);
  m.format = r.string("format");
  m.data = r.bytes("data");
  return m;
}

std::string encode(const CameraInfo& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.u32(m.height);
  w.u32(m.width);
  w.string(m.distortion_model);
  w.f64_sequence(m.d);
  w.f64_array(m.k.data(), 9);
  w.f64_array(m.r.data(), 9);
  w.f64_array(m.p.data(), 12);
  w.u32(m.binning_x);
  w.u32(m.binning_y);
  w.u32(m.roi_x_offset);
  w.u32(m.roi_y_offset);
  w.u32(m.roi_height);
  w.u32(m.roi_width);
  w.boolean(m.roi_do_rectify);
  return w.take();
}
CameraInfo decode_camera_info(std::string_view message) {
  CdrReader r(message);
  CameraInfo m;
  m.header = read_header(r);
  m.height = r.u32("height");
  m.width = r.u32("width");
  m.distortion_model = r.string("distortion_model");
  m.d = r.f64_sequence("d");
  r.f64_array(m.k.data(), 9, "k");
  r.f64_array(m.r.data(), 9, "r");
  r.f64_array(m.p.data(), 12, "p");
  m.binning_x = r.u32("binning_x");
  m.binning_y = r.u32("binning_y");
  m.roi_x_offset = r.u32("roi.x_offset");
  m.roi_y_offset = r.u32("roi.y_offset");
  m.roi_height = r.u32("roi.height");
  m.roi_width = r.u32("roi.width");
  m.roi_do_rectify = r.boolean("roi.do_rectify");
  return m;
}

std::string encode(const Odometry& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.string(m.child_frame_id);
  write_pose(w, m.pose);
  w.f64_array(m.pose_covariance.data(), 36);
  write_vector3(w, m.linear);
  write_vector3(w, m.angular);
  w.f64_array(m.twist_covariance.data(), 36);
  return w.take();
}
Odometry decode_odometry(std::string_view message) {
  CdrReader r(message);
  Odometry m;
  m.header = read_header(r);
  m.child_frame_id = r.string("child_frame_id");
  m.pose = read_pose(r);
  r.f64_array(m.pose_covariance.data(), 36, "pose.covariance");
  m.linear = read_vector3(r, "twist.twist.linear");
  m.angular = read_vector3(r, "twist.twist.angular");
  r.f64_array(m.twist_covariance.data(), 36, "twist.covariance");
  return m;
}

std::string encode(const TFMessage& m) {
  CdrWriter w;
  w.sequence_length(m.transforms.size());
  for (const TransformStamped& t : m.transforms) {
    write_header(w, t.header);
    w.string(t.child_frame_id);
    write_vector3(w, t.translation);
    write_quaternion(w, t.rotation);
  }
  return w.take();
}
TFMessage decode_tf_message(std::string_view message) {
  CdrReader r(message);
  TFMessage m;
  const std::uint32_t n = r.sequence_length("transforms", 8 + 4 + 4 + 56);
  for (std::uint32_t i = 0; i < n; ++i) {
    TransformStamped t;
    t.header = read_header(r);
    t.child_frame_id = r.string("transforms.child_frame_id");
    t.translation = read_vector3(r, "transforms.transform.translation");
    t.rotation = read_quaternion(r, "transforms.transform.rotation");
    m.transforms.push_back(std::move(t));
  }
  return m;
}

std::string encode(const NavSatFix& m) {
  CdrWriter w;
  write_header(w, m.header);
  w.i8(m.status);
  w.u16(m.service);
  w.f64(m.latitude);
  w.f64(m.longitude);
  w.f64(m.altitude);
  w.f64_array(m.position_covariance.data(), 9);
  w.u8(m.position_covariance_type);
  return w.take();
}
NavSatFix decode_nav_sat_fix(std::string_view message) {
  CdrReader r(message);
  NavSatFix m;
  m.header = read_header(r);
  m.status = r.i8("status.status");
  m.service = r.u16("status.service");
  m.latitude = r.f64("latitude");
  m.longitude = r.f64("longitude");
  m.altitude = r.f64("altitude");
  r.f64_array(m.position_covariance.data(), 9, "position_covariance");
  m.position_covariance_type = r.u8("position_covariance_type");
  return m;
}

std::string encode(const PoseWithCovarianceStamped& m) {
  CdrWriter w;
  write_header(w, m.header);
  write_pose(w, m.pose);
  w.f64_array(m.covariance.data(), 36);
  return w.take();
}
PoseWithCovarianceStamped decode_pose_with_covariance_stamped(std::string_view message) {
  CdrReader r(message);
  PoseWithCovarianceStamped m;
  m.header = read_header(r);
  m.pose = read_pose(r);
  r.f64_array(m.covariance.data(), 36, "pose.covariance");
  return m;
}

std::string encode(const String& m) {
  CdrWriter w;
  w.string(m.data);
  return w.take();
}
String decode_string(std::string_view message) {
  CdrReader r(message);
  String m;
  m.data = r.string("data");
  return m;
}

Header decode_header(std::string_view message) {
  CdrReader r(message);
  return read_header(r);
}

}  // namespace ugvreg::ros
