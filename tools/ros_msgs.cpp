#include "ros_msgs.hpp"

#include <type_traits>
#include <utility>

namespace ugvreg::ros {

namespace {

// Each message's fields are described once, in wire order, by a `fields(io, m)` below; the
// encoder runs it with Encode (which writes a const message) and the decoder with Decode (which
// reads into a message, naming each field in its errors).
struct Encode {
  template <class T>
  using Ref = const T&;
  CdrWriter w;
  void u8(std::uint8_t v, const char*) { w.u8(v); }
  void i8(std::int8_t v, const char*) { w.i8(v); }
  void boolean(bool v, const char*) { w.boolean(v); }
  void u16(std::uint16_t v, const char*) { w.u16(v); }
  void u32(std::uint32_t v, const char*) { w.u32(v); }
  void i32(std::int32_t v, const char*) { w.i32(v); }
  void f64(double v, const char*) { w.f64(v); }
  void string(const std::string& v, const char*) { w.string(v); }
  void bytes(const std::string& v, const char*) { w.bytes(v); }
  template <std::size_t N>
  void f64_array(const std::array<double, N>& v, const char*) {
    w.f64_array(v.data(), N);
  }
  void f64_sequence(const std::vector<double>& v, const char*) { w.f64_sequence(v); }
  // A sequence: its count, then each element's fields.
  template <class T, class Fields>
  void sequence(const std::vector<T>& v, const char*, std::size_t, Fields&& element) {
    w.sequence_length(v.size());
    for (const T& e : v) element(e);
  }
};

struct Decode {
  template <class T>
  using Ref = T&;
  explicit Decode(std::string_view message) : r(message) {}
  CdrReader r;
  void u8(std::uint8_t& v, const char* field) { v = r.u8(field); }
  void i8(std::int8_t& v, const char* field) { v = r.i8(field); }
  void boolean(bool& v, const char* field) { v = r.boolean(field); }
  void u16(std::uint16_t& v, const char* field) { v = r.u16(field); }
  void u32(std::uint32_t& v, const char* field) { v = r.u32(field); }
  void i32(std::int32_t& v, const char* field) { v = r.i32(field); }
  void f64(double& v, const char* field) { v = r.f64(field); }
  void string(std::string& v, const char* field) { v = r.string(field); }
  void bytes(std::string& v, const char* field) { v = r.bytes(field); }
  template <std::size_t N>
  void f64_array(std::array<double, N>& v, const char* field) {
    r.f64_array(v.data(), N, field);
  }
  void f64_sequence(std::vector<double>& v, const char* field) { v = r.f64_sequence(field); }
  // The count is checked against the bytes left (each element at least `min_bytes`).
  template <class T, class Fields>
  void sequence(std::vector<T>& v, const char* field, std::size_t min_bytes, Fields&& element) {
    const std::uint32_t n = r.sequence_length(field, min_bytes);
    for (std::uint32_t i = 0; i < n; ++i) {
      T e;
      element(e);
      v.push_back(std::move(e));
    }
  }
};

// `M&` when decoding, `const M&` when encoding.
template <class Io, class M>
using Ref = typename Io::template Ref<M>;

template <class Io>
void fields(Io& io, Ref<Io, Header> h) {
  io.i32(h.stamp.sec, "header.stamp.sec");
  io.u32(h.stamp.nanosec, "header.stamp.nanosec");
  io.string(h.frame_id, "header.frame_id");
}
template <class Io>
void fields(Io& io, Ref<Io, Vector3> v, const char* field) {
  io.f64(v.x, field);
  io.f64(v.y, field);
  io.f64(v.z, field);
}
template <class Io>
void fields(Io& io, Ref<Io, Quaternion> q, const char* field) {
  io.f64(q.x, field);
  io.f64(q.y, field);
  io.f64(q.z, field);
  io.f64(q.w, field);
}
template <class Io>
void fields(Io& io, Ref<Io, Pose> p) {
  fields(io, p.position, "pose.position");
  fields(io, p.orientation, "pose.orientation");
}

template <class Io>
void fields(Io& io, Ref<Io, PointCloud2> m) {
  fields(io, m.header);
  io.u32(m.height, "height");
  io.u32(m.width, "width");
  io.sequence(m.fields, "fields", 13, [&](auto& f) {
    io.string(f.name, "fields.name");
    io.u32(f.offset, "fields.offset");
    io.u8(f.datatype, "fields.datatype");
    io.u32(f.count, "fields.count");
  });
  io.boolean(m.is_bigendian, "is_bigendian");
  io.u32(m.point_step, "point_step");
  io.u32(m.row_step, "row_step");
  io.bytes(m.data, "data");
  io.boolean(m.is_dense, "is_dense");
}

template <class Io>
void fields(Io& io, Ref<Io, Image> m) {
  fields(io, m.header);
  io.u32(m.height, "height");
  io.u32(m.width, "width");
  io.string(m.encoding, "encoding");
  io.u8(m.is_bigendian, "is_bigendian");
  io.u32(m.step, "step");
  io.bytes(m.data, "data");
}

template <class Io>
void fields(Io& io, Ref<Io, CompressedImage> m) {
  fields(io, m.header);
  io.string(m.format, "format");
  io.bytes(m.data, "data");
}

template <class Io>
void fields(Io& io, Ref<Io, CameraInfo> m) {
  fields(io, m.header);
  io.u32(m.height, "height");
  io.u32(m.width, "width");
  io.string(m.distortion_model, "distortion_model");
  io.f64_sequence(m.d, "d");
  io.f64_array(m.k, "k");
  io.f64_array(m.r, "r");
  io.f64_array(m.p, "p");
  io.u32(m.binning_x, "binning_x");
  io.u32(m.binning_y, "binning_y");
  io.u32(m.roi_x_offset, "roi.x_offset");
  io.u32(m.roi_y_offset, "roi.y_offset");
  io.u32(m.roi_height, "roi.height");
  io.u32(m.roi_width, "roi.width");
  io.boolean(m.roi_do_rectify, "roi.do_rectify");
}

template <class Io>
void fields(Io& io, Ref<Io, Odometry> m) {
  fields(io, m.header);
  io.string(m.child_frame_id, "child_frame_id");
  fields(io, m.pose);
  io.f64_array(m.pose_covariance, "pose.covariance");
  fields(io, m.linear, "twist.twist.linear");
  fields(io, m.angular, "twist.twist.angular");
  io.f64_array(m.twist_covariance, "twist.covariance");
}

template <class Io>
void fields(Io& io, Ref<Io, TFMessage> m) {
  io.sequence(m.transforms, "transforms", 8 + 4 + 4 + 56, [&](auto& t) {
    fields(io, t.header);
    io.string(t.child_frame_id, "transforms.child_frame_id");
    fields(io, t.translation, "transforms.transform.translation");
    fields(io, t.rotation, "transforms.transform.rotation");
  });
}

template <class Io>
void fields(Io& io, Ref<Io, NavSatFix> m) {
  fields(io, m.header);
  io.i8(m.status, "status.status");
  io.u16(m.service, "status.service");
  io.f64(m.latitude, "latitude");
  io.f64(m.longitude, "longitude");
  io.f64(m.altitude, "altitude");
  io.f64_array(m.position_covariance, "position_covariance");
  io.u8(m.position_covariance_type, "position_covariance_type");
}

template <class Io>
void fields(Io& io, Ref<Io, PoseWithCovarianceStamped> m) {
  fields(io, m.header);
  fields(io, m.pose);
  io.f64_array(m.covariance, "pose.covariance");
}

template <class Io>
void fields(Io& io, Ref<Io, String> m) {
  io.string(m.data, "data");
}

template <class M>
std::string encoded(const M& m) {
  Encode io;
  fields(io, m);
  return io.w.take();
}
template <class M>
M decoded(std::string_view message) {
  Decode io(message);
  M m;
  fields(io, m);
  return m;
}

}  // namespace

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

std::string encode(const PointCloud2& m) { return encoded(m); }
std::string encode(const Image& m) { return encoded(m); }
std::string encode(const CompressedImage& m) { return encoded(m); }
std::string encode(const CameraInfo& m) { return encoded(m); }
std::string encode(const Odometry& m) { return encoded(m); }
std::string encode(const TFMessage& m) { return encoded(m); }
std::string encode(const NavSatFix& m) { return encoded(m); }
std::string encode(const PoseWithCovarianceStamped& m) { return encoded(m); }
std::string encode(const String& m) { return encoded(m); }

PointCloud2 decode_point_cloud2(std::string_view message) { return decoded<PointCloud2>(message); }
Image decode_image(std::string_view message) { return decoded<Image>(message); }
CompressedImage decode_compressed_image(std::string_view message) {
  return decoded<CompressedImage>(message);
}
CameraInfo decode_camera_info(std::string_view message) { return decoded<CameraInfo>(message); }
Odometry decode_odometry(std::string_view message) { return decoded<Odometry>(message); }
TFMessage decode_tf_message(std::string_view message) { return decoded<TFMessage>(message); }
NavSatFix decode_nav_sat_fix(std::string_view message) { return decoded<NavSatFix>(message); }
PoseWithCovarianceStamped decode_pose_with_covariance_stamped(std::string_view message) {
  return decoded<PoseWithCovarianceStamped>(message);
}
String decode_string(std::string_view message) { return decoded<String>(message); }
Header decode_header(std::string_view message) { return decoded<Header>(message); }

}  // namespace ugvreg::ros
