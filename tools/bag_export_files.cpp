#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "bag_export.hpp"
#include "localizer/dataset.hpp"

namespace ugvreg::bags {
using localizer::DatasetError;

namespace {

std::uint8_t pcd_datatype(char type, int size) {
  if (type == 'F')
    return size == 4 ? ros::PointField::kFloat32 : size == 8 ? ros::PointField::kFloat64 : 0;
  if (type == 'U')
    return size == 1   ? ros::PointField::kUint8
           : size == 2 ? ros::PointField::kUint16
           : size == 4 ? ros::PointField::kUint32
                       : 0;
  if (type == 'I')
    return size == 1   ? ros::PointField::kInt8
           : size == 2 ? ros::PointField::kInt16
           : size == 4 ? ros::PointField::kInt32
                       : 0;
  return 0;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t p = line.find(sep, start);
    out.push_back(line.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) return out;
    start = p + 1;
  }
}

std::optional<double> number(const std::string& text) {
  if (text.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) return std::nullopt;
  return v;
}

// CSV lines of a small text file (at most 64 MiB), with their line numbers; '\r' stripped.
std::vector<std::pair<std::size_t, std::string>> csv_lines(const fs::path& file,
                                                           const std::string& expected_header) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw DatasetError(file, "no such file");
  if (fs::file_size(file, ec) > (64u << 20)) throw DatasetError(file, "larger than 64 MiB");
  std::istringstream in(read_bytes(file));
  std::vector<std::pair<std::size_t, std::string>> lines;
  std::string line;
  std::size_t number_of_line = 0;
  while (std::getline(in, line)) {
    ++number_of_line;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (number_of_line == 1) {
      if (line != expected_header)
        throw DatasetError(file, "line 1: the header must be '" + expected_header + "'");
      continue;
    }
    if (!line.empty()) lines.emplace_back(number_of_line, line);
  }
  if (number_of_line == 0)
    throw DatasetError(file, "is empty (the header '" + expected_header + "' is missing)");
  return lines;
}

constexpr const char* kEstimatesHeader =
    "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad";

}  // namespace

ros::PointCloud2 scan_cloud(const fs::path& file, std::int64_t ns) {
  const localizer::PointCloud cloud = localizer::read_pcd(file);
  ros::PointCloud2 m;
  m.header = header(ns, kLidarFrame);
  const std::string bytes = read_bytes(file);
  std::size_t pos = 0;
  std::vector<std::string> names;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data_kind;
  while (pos < bytes.size() && data_kind.empty()) {
    const std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) break;
    std::istringstream line(bytes.substr(pos, eol - pos));
    pos = eol + 1;
    std::string key;
    line >> key;
    if (key == "FIELDS")
      for (std::string v; line >> v;) names.push_back(v);
    else if (key == "SIZE")
      for (int v; line >> v;) sizes.push_back(v);
    else if (key == "TYPE")
      for (char v; line >> v;) types.push_back(v);
    else if (key == "COUNT")
      for (int v; line >> v;) counts.push_back(v);
    else if (key == "WIDTH")
      line >> width;
    else if (key == "HEIGHT")
      line >> height;
    else if (key == "POINTS")
      line >> points;
    else if (key == "DATA")
      line >> data_kind;
  }
  if (counts.empty()) counts.assign(names.size(), 1);
  bool pass_through = data_kind == "binary" && sizes.size() == names.size() &&
                      types.size() == names.size() && counts.size() == names.size() &&
                      points == width * height;
  std::uint64_t step = 0;
  std::vector<ros::PointField> fields;
  for (std::size_t i = 0; pass_through && i < names.size(); ++i) {
    const std::uint8_t type = pcd_datatype(types[i], sizes[i]);
    if (type == 0 || counts[i] < 1) pass_through = false;
    if (names[i] != "_")
      fields.push_back({names[i], static_cast<std::uint32_t>(step), type,
                        static_cast<std::uint32_t>(counts[i])});
    step += static_cast<std::uint64_t>(sizes[i]) * static_cast<std::uint64_t>(counts[i]);
  }
  if (pass_through && step > 0 && points * step == bytes.size() - pos && width <= 0xFFFFFFFFu &&
      height <= 0xFFFFFFFFu) {
    m.width = static_cast<std::uint32_t>(width);
    m.height = static_cast<std::uint32_t>(height);
    m.fields = std::move(fields);
    m.point_step = static_cast<std::uint32_t>(step);
    m.row_step = static_cast<std::uint32_t>(step * width);
    m.data = bytes.substr(pos);
    m.is_dense = cloud.points.size() == points;
    return m;
  }
  const std::size_t n = cloud.points.size();
  const bool has_i = cloud.intensity.size() == n && n > 0, has_r = cloud.ring.size() == n && n > 0;
  std::uint32_t offset = 0;
  for (const char* name : {"x", "y", "z"}) {
    m.fields.push_back({name, offset, ros::PointField::kFloat32, 1});
    offset += 4;
  }
  if (has_i) {
    m.fields.push_back({"intensity", offset, ros::PointField::kFloat32, 1});
    offset += 4;
  }
  if (has_r) {
    m.fields.push_back({"ring", offset, ros::PointField::kUint16, 1});
    offset += 2;
  }
  m.point_step = offset;
  m.width = static_cast<std::uint32_t>(n);
  m.row_step = offset * m.width;
  m.data.resize(static_cast<std::size_t>(offset) * n);
  for (std::size_t i = 0; i < n; ++i) {
    char* p = m.data.data() + i * offset;
    std::memcpy(p, cloud.points[i].data(), 12);
    if (has_i) std::memcpy(p + 12, &cloud.intensity[i], 4);
    if (has_r) std::memcpy(p + (has_i ? 16 : 12), &cloud.ring[i], 2);
  }
  return m;
}

std::string image_format(const fs::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return "png";
  if (ext == ".jpg" || ext == ".jpeg") return "jpeg";
  return "";
}

std::vector<GpsFix> read_gps_wgs84(const fs::path& file) {
  std::vector<GpsFix> fixes;
  for (const auto& [n, line] : csv_lines(file, "t_s,lat_deg,lon_deg")) {
    const std::vector<std::string> f = split(line, ',');
    const std::string at = "line " + std::to_string(n) + ": ";
    if (f.size() != 3) throw DatasetError(file, at + "expected 3 comma-separated values");
    const auto t = number(f[0]), lat = number(f[1]), lon = number(f[2]);
    if (!t || !lat || !lon || !std::isfinite(*t))
      throw DatasetError(file, at + "a value is not a number");
    if (!(std::abs(*lat) <= 90.0) || !(std::abs(*lon) <= 180.0))
      throw DatasetError(file, at + "latitude or longitude out of range");
    if (!fixes.empty() && !(*t > fixes.back().t_s))
      throw DatasetError(file, at + "time does not increase");
    fixes.push_back({*t, *lat, *lon});
  }
  return fixes;
}

std::vector<Estimate> read_estimates(const fs::path& file) {
  std::vector<Estimate> rows;
  long long last_index = -1;
  for (const auto& [n, line] : csv_lines(file, kEstimatesHeader)) {
    const std::vector<std::string> f = split(line, ',');
    const std::string at = "line " + std::to_string(n) + ": ";
    if (f.size() != 10)
      throw DatasetError(
          file, at + "expected 10 comma-separated values, found " + std::to_string(f.size()));
    Estimate e;
    e.line = n;
    char* end = nullptr;
    const long long index = std::strtoll(f[0].c_str(), &end, 10);
    if (f[0].empty() || *end != '\0' || index <= last_index)
      throw DatasetError(file, at + "index must be a whole number that increases");
    last_index = index;
    const auto t = number(f[1]);
    if (!t || !std::isfinite(*t)) throw DatasetError(file, at + "t_s is not a finite number");
    if (!rows.empty() && !(*t > rows.back().t_s))
      throw DatasetError(file, at + "t_s does not increase");
    e.t_s = *t;
    e.status = f[2];
    if (e.status != "localizing" && e.status != "tracking" && e.status != "lost")
      throw DatasetError(file,
                         at + "status '" + e.status + "' is not localizing, tracking or lost");
    int empty = 0;
    double v[7];
    for (int k = 0; k < 7; ++k) {
      const std::string& s = f[static_cast<std::size_t>(3 + k)];
      if (s.empty() || s == "nan" || s == "NaN") {
        ++empty;
        continue;
      }
      const auto x = number(s);
      if (!x || !std::isfinite(*x))
        throw DatasetError(file,
                           at + "column " + std::to_string(4 + k) + " is not a finite number");
      v[k] = *x;
    }
    if (empty != 0 && empty != 7)
      throw DatasetError(
          file, at + "the pose columns are partly empty (leave all seven empty for no estimate)");
    e.has_pose = empty == 0;
    if (e.has_pose) {
      e.x = v[0], e.y = v[1], e.yaw = v[2], e.cxx = v[3], e.cxy = v[4], e.cyy = v[5],
      e.yaw_sigma = v[6];
      if (e.cxx < 0 || e.cyy < 0 || e.cxy * e.cxy > e.cxx * e.cyy * (1 + 1e-9) + 1e-12 ||
          e.yaw_sigma < 0)
        throw DatasetError(
            file, at + "the covariance is not positive semi-definite (or yaw_sigma_rad < 0)");
      if (std::abs(e.x) > 1e7 || std::abs(e.y) > 1e7)
        throw DatasetError(file, at + "a position beyond 10^7 m");
    }
    rows.push_back(e);
  }
  if (rows.empty()) throw DatasetError(file, "holds no estimates");
  return rows;
}

std::vector<std::array<double, 8>> raw_tum(const fs::path& file) {
  std::istringstream in(read_bytes(file));
  std::vector<std::array<double, 8>> rows;
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::string first;
    if (!(fields >> first) || first[0] == '#') continue;
    std::array<double, 8> v{};
    v[0] = std::strtod(first.c_str(), nullptr);
    for (std::size_t k = 1; k < 8; ++k) {
      std::string t;
      fields >> t;
      v[k] = std::strtod(t.c_str(), nullptr);
    }
    rows.push_back(v);
  }
  return rows;
}

// calibration.yaml's T_base_X as written (checked by localizer::read_calibration).
RawTransform raw_calibration(const YAML::Node& calibration, const char* key) {
  const YAML::Node n = calibration[key];
  const auto t = n["translation_m"].as<std::vector<double>>();
  const auto q = n["rotation_xyzw"].as<std::vector<double>>();
  return {{t.at(0), t.at(1), t.at(2)}, {q.at(0), q.at(1), q.at(2), q.at(3)}};
}

}  // namespace ugvreg::bags
