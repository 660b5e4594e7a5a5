#include <algorithm>
#include <cmath>
#include <cstring>

#include "bag_import.hpp"

namespace ugvreg::bags {

namespace {

double field_value(const char* p, std::uint8_t type, bool big) {
  char b[8];
  const std::size_t n = ros::point_field_size(type);
  std::memcpy(b, p, n);
  if (big) std::reverse(b, b + n);
  switch (type) {
    case ros::PointField::kInt8: {
      std::int8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case ros::PointField::kUint8: {
      std::uint8_t v;
      std::memcpy(&v, b, 1);
      return v;
    }
    case ros::PointField::kInt16: {
      std::int16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ros::PointField::kUint16: {
      std::uint16_t v;
      std::memcpy(&v, b, 2);
      return v;
    }
    case ros::PointField::kInt32: {
      std::int32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ros::PointField::kUint32: {
      std::uint32_t v;
      std::memcpy(&v, b, 4);
      return v;
    }
    case ros::PointField::kFloat32: {
      float v;
      std::memcpy(&v, b, 4);
      return v;
    }
    default: {
      double v;
      std::memcpy(&v, b, 8);
      return v;
    }
  }
}

}  // namespace

std::size_t write_scan_pcd(const ros::PointCloud2& c, const fs::path& pcd, const std::string& at) {
  auto fail = [&](const std::string& problem) {
    throw std::runtime_error(at + ": sensor_msgs/msg/PointCloud2: " + problem);
  };
  std::uint64_t w = c.width, h = c.height;
  const std::uint64_t step = c.point_step, row = c.row_step, size = c.data.size();
  if (w == 0 || h == 0) w = h = 0;
  if (step == 0) fail("point_step is 0");
  if (w > size / step || (w > 0 && (row < w * step || h - 1 > (size - w * step) / row)))
    fail("data holds " + std::to_string(size) + " bytes; " + std::to_string(h) + " rows of " +
         std::to_string(w) + " points (point_step " + std::to_string(step) + ", row_step " +
         std::to_string(row) + ") do not fit");
  const ros::PointField *fx = nullptr, *fy = nullptr, *fz = nullptr, *fi = nullptr, *fr = nullptr,
                        *ft = nullptr;
  enum { kRelative, kNanoseconds, kAbsolute } time_kind = kRelative;
  for (const ros::PointField& f : c.fields) {
    const std::size_t field_size = ros::point_field_size(f.datatype);
    if (field_size == 0)
      fail("field '" + f.name + "' has unknown datatype " + std::to_string(f.datatype));
    if (f.count == 0 || static_cast<std::uint64_t>(f.offset) + field_size * f.count > step)
      fail("field '" + f.name + "' lies outside point_step " + std::to_string(step));
    if (f.name == "x")
      fx = &f;
    else if (f.name == "y")
      fy = &f;
    else if (f.name == "z")
      fz = &f;
    else if (f.name == "intensity")
      fi = &f;
    else if (f.name == "ring")
      fr = &f;
    else if (f.name == "time" && !ft)
      ft = &f;
    else if (f.name == "t" && !ft)
      ft = &f, time_kind = kNanoseconds;
    else if (f.name == "timestamp" && !ft)
      ft = &f, time_kind = kAbsolute;
  }
  if (!fx || !fy || !fz) fail("no x, y and z fields");
  for (const ros::PointField* f : {fx, fy, fz})
    if (f->datatype != ros::PointField::kFloat32 && f->datatype != ros::PointField::kFloat64)
      fail("field '" + f->name + "' is not FLOAT32 or FLOAT64");
  if (fr &&
      (fr->datatype == ros::PointField::kFloat32 || fr->datatype == ros::PointField::kFloat64))
    fail("field 'ring' is not an integer");
  const double stamp_s = static_cast<double>(ros::to_ns(c.header.stamp)) * 1e-9;
  std::string body;
  body.reserve(static_cast<std::size_t>(w * h) * 22);
  std::size_t n = 0;
  const std::size_t point_size = 12 + (fi ? 4 : 0) + (fr ? 2 : 0) + (ft ? 4 : 0);
  char buffer[22];
  for (std::uint64_t r = 0; r < h; ++r) {
    for (std::uint64_t k = 0; k < w; ++k) {
      const char* p = c.data.data() + r * row + k * step;
      float xyz[3];
      const ros::PointField* f3[3] = {fx, fy, fz};
      bool finite = true;
      for (int i = 0; i < 3; ++i) {
        const double v = field_value(p + f3[i]->offset, f3[i]->datatype, c.is_bigendian);
        xyz[i] = static_cast<float>(v);
        finite = finite && std::isfinite(xyz[i]);
      }
      if (!finite) continue;
      for (float v : xyz)
        if (std::abs(v) > 1e6f) fail("point " + std::to_string(r * w + k) + " lies beyond 10^6 m");
      std::memcpy(buffer, xyz, 12);
      std::size_t o = 12;
      if (fi) {
        const float v =
            static_cast<float>(field_value(p + fi->offset, fi->datatype, c.is_bigendian));
        std::memcpy(buffer + o, &v, 4);
        o += 4;
      }
      if (fr) {
        const double v = field_value(p + fr->offset, fr->datatype, c.is_bigendian);
        if (!(v >= 0 && v <= 65535))
          fail("point " + std::to_string(r * w + k) + ": ring " + num(v) + " is not in 0..65535");
        const auto ring = static_cast<std::uint16_t>(v);
        std::memcpy(buffer + o, &ring, 2);
        o += 2;
      }
      if (ft) {
        double v = field_value(p + ft->offset, ft->datatype, c.is_bigendian);
        if (time_kind == kNanoseconds) v *= 1e-9;
        if (time_kind == kAbsolute) v -= stamp_s;
        const float t = static_cast<float>(v);
        std::memcpy(buffer + o, &t, 4);
      }
      body.append(buffer, point_size);
      ++n;
    }
  }
  std::string fields = "x y z", sizes = "4 4 4", types = "F F F", counts = "1 1 1";
  if (fi) fields += " intensity", sizes += " 4", types += " F", counts += " 1";
  if (fr) fields += " ring", sizes += " 2", types += " U", counts += " 1";
  if (ft) fields += " time", sizes += " 4", types += " F", counts += " 1";
  std::string head =
      "# .PCD v0.7 - ugvreg import-mcap, lidar frame at each point's firing time\nVERSION "
      "0.7\nFIELDS " +
      fields + "\nSIZE " + sizes + "\nTYPE " + types + "\nCOUNT " + counts + "\nWIDTH " +
      std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) +
      "\nDATA binary\n";
  write_bytes(pcd, head + body);
  return n;
}

}  // namespace ugvreg::bags
