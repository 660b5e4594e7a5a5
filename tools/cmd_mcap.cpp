#include "cmd_mcap.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <new>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "localizer/dataset.hpp"
#include "mcap.hpp"
#include "output.hpp"
#include "ros_msgs.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using localizer::DatasetError;

namespace {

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
const char* const kAerialFiles[] = {"map.yaml",       "orthophoto.png",        "dem.tiff",
                                    "orthophoto.pgw", "orthophoto.prj",        "dem.tfw",
                                    "dem.prj",        "orthophoto.png.aux.xml"};
constexpr const char* kAerialPrefix = "ugvreg/sensor/aerial/";

std::string read_bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot be read");
  std::ostringstream s;
  s << in.rdbuf();
  if (!in && !in.eof()) throw std::runtime_error(file.string() + ": read failed");
  return s.str();
}

void write_bytes(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": write failed (disk full?)");
}

// The shortest text that reads back as the same double.
std::string num(double v) {
  char buf[64];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::int64_t stamp_ns(double t_s, const fs::path& file) {
  if (!(std::abs(t_s) < 1e9)) throw DatasetError(file, "time " + num(t_s) + " s is beyond 10^9 s");
  return kEpochNs + std::llround(t_s * 1e9);
}

ros::Header header(std::int64_t ns, const std::string& frame) { return {ros::from_ns(ns), frame}; }

ros::Vector3 to_ros(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
ros::Quaternion to_ros(const Eigen::Quaterniond& q) { return {q.x(), q.y(), q.z(), q.w()}; }

// A transform from a bag: finite, a rotation of near unit length (normalised).
std::optional<Eigen::Isometry3d> isometry(const ros::Vector3& t, const ros::Quaternion& q) {
  const double values[] = {t.x, t.y, t.z, q.x, q.y, q.z, q.w};
  for (double v : values)
    if (!std::isfinite(v)) return std::nullopt;
  Eigen::Quaterniond r(q.w, q.x, q.y, q.z);
  if (std::abs(r.norm() - 1.0) > 1e-3) return std::nullopt;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = r.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t.x, t.y, t.z);
  return T;
}

ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const Eigen::Isometry3d& T) {
  ros::TransformStamped t;
  t.header = header(ns, parent);
  t.child_frame_id = child;
  t.translation = to_ros(Eigen::Vector3d(T.translation()));
  t.rotation = to_ros(Eigen::Quaterniond(T.linear()).normalized());
  return t;
}

// rosbag2's offered_qos_profiles (Humble's numeric form): reliable, volatile or transient_local.
std::map<std::string, std::string> qos(bool latched) {
  const std::string forever = "\n    sec: 9223372036\n    nsec: 854775807";
  return {{"offered_qos_profiles", "- history: 3\n  depth: 0\n  reliability: 1\n  durability: " +
                                       std::string(latched ? "1" : "2") +
                                       "\n  deadline:" + forever + "\n  lifespan:" + forever +
                                       "\n  liveliness: 1\n  liveliness_lease_duration:" + forever +
                                       "\n  avoid_ros_namespace_conventions: false"}};
}

// Runs a throwing command inside a CLI11 callback (as cmd_segment.cpp does).
template <class F>
void run_command(F&& f) {
  int rc = 1;
  try {
    rc = f();
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "ugvreg: error: out of memory (an input asks for more than this machine has)\n");
    throw CLI::RuntimeError(1);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ugvreg: error: %s\n", e.what());
    throw CLI::RuntimeError(1);
  }
  if (rc != 0) throw CLI::RuntimeError(rc);
  throw CLI::Success();
}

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

// ============================================================================================
// export-mcap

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

// A scan as PointCloud2. The localizer's reader checks the file first; a binary PCD then goes
// over as it is (its fields, layout and bytes are PointCloud2's), anything else as the x y z
// (intensity, ring) that reader returns.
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

struct GpsFix {
  double t_s, lat_deg, lon_deg;
};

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

struct Estimate {
  std::size_t line = 0;
  double t_s = 0;
  std::string status;
  bool has_pose = false;
  double x = 0, y = 0, yaw = 0, cxx = 0, cxy = 0, cyy = 0, yaw_sigma = 0;
};

constexpr const char* kEstimatesHeader =
    "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad";

// The localizer's estimates.csv. A row without an estimate leaves all seven pose columns empty
// (or nan); otherwise they are finite, the covariance a covariance.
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

// A TUM file's values as written (the localizer's reader normalises the quaternion; the bag
// carries the numbers themselves, so an import gives back the same doubles). The file has been
// checked by localizer::read_tum.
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

struct RawTransform {
  ros::Vector3 t;
  ros::Quaternion q;
};

// calibration.yaml's T_base_X as written (checked by localizer::read_calibration).
RawTransform raw_calibration(const YAML::Node& calibration, const char* key) {
  const YAML::Node n = calibration[key];
  const auto t = n["translation_m"].as<std::vector<double>>();
  const auto q = n["rotation_xyzw"].as<std::vector<double>>();
  return {{t.at(0), t.at(1), t.at(2)}, {q.at(0), q.at(1), q.at(2), q.at(3)}};
}

ros::TransformStamped transform(std::int64_t ns, const std::string& parent,
                                const std::string& child, const RawTransform& T) {
  ros::TransformStamped t;
  t.header = header(ns, parent);
  t.child_frame_id = child;
  t.translation = T.t;
  t.rotation = T.q;
  return t;
}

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

  // Every message as (time, order, kind, index), written in time order.
  enum Kind { kStatic, kAerial, kTf, kOdom, kScan, kImage, kTruth, kGps, kEstimate };
  struct Event {
    std::int64_t ns;
    int kind;
    std::size_t index;
  };
  std::vector<Event> events;
  const std::int64_t t0 = stamp_ns(frames.front().t_s, sensor / "frames.csv");
  events.push_back({t0, kStatic, 0});
  events.push_back({t0, kAerial, 0});
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::int64_t ns = stamp_ns(frames[k].t_s, sensor / "frames.csv");
    events.push_back({ns, kTf, k});
    events.push_back({ns, kOdom, k});
    events.push_back({ns, kScan, k});
    if (!frames[k].image.empty()) {
      if (!calib.camera)
        throw DatasetError(sensor / "calibration.yaml",
                           "frames.csv names images, but there is no camera section");
      events.push_back({ns, kImage, k});
    }
  }
  for (std::size_t k = 0; k < truth.size(); ++k)
    events.push_back({stamp_ns(truth[k].t_s, a.dataset / "truth/poses.txt"), kTruth, k});
  for (std::size_t k = 0; k < gps.size(); ++k)
    events.push_back({stamp_ns(gps[k].t_s, a.dataset / "truth/gps_wgs84.csv"), kGps, k});
  for (std::size_t k = 0; k < estimates.size(); ++k)
    events.push_back({stamp_ns(estimates[k].t_s, a.estimates), kEstimate, k});
  std::stable_sort(events.begin(), events.end(), [](const Event& x, const Event& y) {
    return x.ns != y.ns ? x.ns < y.ns : x.kind < y.kind;
  });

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

  mcap::Metadata meta;
  meta.name = "ugvreg";
  meta.metadata = {{"format", "ugvreg-mcap-1"},
                   {"mission_epoch_ns", std::to_string(kEpochNs)},
                   {"base_frame", kBaseFrame},
                   {"ugvreg_version", UGVREG_VERSION}};
  if (!lidar_model.empty()) meta.metadata["lidar_model"] = lidar_model;
  if (calib.lidar_rotation_hz) meta.metadata["lidar_rotation_hz"] = num(*calib.lidar_rotation_hz);
  bag.raw().write_metadata(meta);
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
    bag.raw().write_attachment(att);
  }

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
        const cv::Mat& dem = ds.aerial().dem_m;
        ros::Image d;
        d.header = header(e.ns, kMapFrame);
        d.height = static_cast<std::uint32_t>(dem.rows);
        d.width = static_cast<std::uint32_t>(dem.cols);
        d.encoding = "32FC1";
        d.step = d.width * 4;
        d.data.resize(static_cast<std::size_t>(d.step) * d.height);
        for (int r = 0; r < dem.rows; ++r)
          std::memcpy(d.data.data() + static_cast<std::size_t>(r) * d.step, dem.ptr(r), d.step);
        bag.write(ch_dem, e.ns, ros::encode(d));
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
        ros::CompressedImage m;
        m.header = header(e.ns, kCameraFrame);
        m.format = image_format(frames[e.index].image);
        if (m.format.empty()) {
          std::vector<unsigned char> png;
          cv::imencode(".png", image, png);
          m.format = "png";
          m.data.assign(png.begin(), png.end());
        } else {
          m.data = read_bytes(frames[e.index].image);
        }
        bag.write(ch_image, e.ns, ros::encode(m));
        const localizer::PinholeIntrinsics& k = *calib.camera;
        ros::CameraInfo info;
        info.header = header(e.ns, kCameraFrame);
        info.width = static_cast<std::uint32_t>(k.width_px);
        info.height = static_cast<std::uint32_t>(k.height_px);
        info.distortion_model = "plumb_bob";
        info.d.assign(5, 0.0);
        info.k = {k.fx_px, 0, k.cx_px, 0, k.fy_px, k.cy_px, 0, 0, 1};
        info.r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
        info.p = {k.fx_px, 0, k.cx_px, 0, 0, k.fy_px, k.cy_px, 0, 0, 0, 1, 0};
        bag.write(ch_info, e.ns, ros::encode(info));
        ++n_images;
        break;
      }
      case kGps: {
        ros::NavSatFix m;
        m.header = header(e.ns, kBaseFrame);
        m.status = 0;
        m.service = 1;
        m.latitude = gps[e.index].lat_deg;
        m.longitude = gps[e.index].lon_deg;
        m.altitude = std::numeric_limits<double>::quiet_NaN();
        bag.write(ch_gps, e.ns, ros::encode(m));
        break;
      }
      case kEstimate: {
        const Estimate& est = estimates[e.index];
        if (est.has_pose) {
          ros::PoseWithCovarianceStamped m;
          m.header = header(e.ns, kMapFrame);
          m.pose.position = {est.x, est.y, 0.0};
          m.pose.orientation = {0.0, 0.0, std::sin(est.yaw / 2), std::cos(est.yaw / 2)};
          m.covariance[0] = est.cxx;
          m.covariance[1] = m.covariance[6] = est.cxy;
          m.covariance[7] = est.cyy;
          m.covariance[35] = est.yaw_sigma * est.yaw_sigma;
          bag.write(ch_estimate, e.ns, ros::encode(m));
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

// ============================================================================================
// import-mcap

namespace {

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

std::string where(const fs::path& bag, const mcap::MessageView& m) {
  return bag.string() + ": offset " + std::to_string(m.offset) + ": " + m.channel->topic +
         " message at log time " + std::to_string(m.log_time) + " ns";
}

// The channel must be CDR of the named type.
void require_type(const fs::path& bag, const mcap::Channel& ch, const mcap::Schema* schema,
                  const std::set<std::string>& types) {
  if (ch.message_encoding != "cdr")
    throw std::runtime_error(bag.string() + ": topic " + ch.topic + ": message encoding '" +
                             ch.message_encoding +
                             "' is not cdr (ROS 2); this importer reads CDR only");
  const std::string type = schema ? schema->name : "";
  if (!types.count(type)) {
    std::string names;
    for (const auto& t : types) names += (names.empty() ? "" : " or ") + t;
    throw std::runtime_error(bag.string() + ": topic " + ch.topic + " is of type '" + type +
                             "', not " + names);
  }
}

template <class F>
auto decoded(const fs::path& bag, const mcap::MessageView& m, F&& decode) {
  try {
    return decode(m.data);
  } catch (const ros::CdrError& e) {
    throw std::runtime_error(where(bag, m) + ": " + (m.schema ? m.schema->name : std::string("?")) +
                             ": " + e.what());
  }
}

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

// PointCloud2 -> the dataset's binary PCD (x y z, and intensity ring time where the cloud has
// them). Non-finite points (an organised cloud's "no return") are dropped. Returns the points.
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

// Width and height from a PNG or JPEG header, read before anything is decoded.
std::optional<std::pair<int, int>> compressed_size(const std::string& d) {
  auto be16 = [&](std::size_t i) {
    return static_cast<int>(static_cast<unsigned char>(d[i])) << 8 |
           static_cast<unsigned char>(d[i + 1]);
  };
  if (d.size() >= 24 && d.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) {
    const auto be32 = [&](std::size_t i) {
      return static_cast<std::uint32_t>(be16(i)) << 16 | static_cast<std::uint32_t>(be16(i + 2));
    };
    if (be32(16) > 100000 || be32(20) > 100000) return std::pair<int, int>{100001, 100001};
    return std::pair<int, int>{static_cast<int>(be32(16)), static_cast<int>(be32(20))};
  }
  if (d.size() >= 4 && static_cast<unsigned char>(d[0]) == 0xFF &&
      static_cast<unsigned char>(d[1]) == 0xD8) {
    std::size_t i = 2;
    while (i + 9 < d.size()) {
      if (static_cast<unsigned char>(d[i]) != 0xFF) return std::nullopt;
      const unsigned marker = static_cast<unsigned char>(d[i + 1]);
      if (marker == 0xFF) {
        ++i;
        continue;
      }
      const std::size_t length = static_cast<std::size_t>(be16(i + 2));
      if (marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC)
        return std::pair<int, int>{be16(i + 7), be16(i + 5)};
      i += 2 + length;
    }
  }
  return std::nullopt;
}

cv::Mat to_bgr8(const cv::Mat& m, const std::string& at) {
  if (m.depth() != CV_8U) throw std::runtime_error(at + ": the image is not 8-bit");
  cv::Mat out;
  if (m.channels() == 3) return m;
  if (m.channels() == 1)
    cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
  else if (m.channels() == 4)
    cv::cvtColor(m, out, cv::COLOR_BGRA2BGR);
  else
    throw std::runtime_error(at + ": an image of " + std::to_string(m.channels()) + " channels");
  return out;
}

// sensor_msgs/Image -> BGR, 8 bits.
cv::Mat raw_image(const ros::Image& im, const std::string& at) {
  struct Enc {
    int type, code, bytes_per_pixel;
  };
  static const std::map<std::string, Enc> encodings = {
      {"bgr8", {CV_8UC3, -1, 3}},
      {"rgb8", {CV_8UC3, cv::COLOR_RGB2BGR, 3}},
      {"mono8", {CV_8UC1, cv::COLOR_GRAY2BGR, 1}},
      {"8UC1", {CV_8UC1, cv::COLOR_GRAY2BGR, 1}},
      {"8UC3", {CV_8UC3, -1, 3}},
      {"bgra8", {CV_8UC4, cv::COLOR_BGRA2BGR, 4}},
      {"rgba8", {CV_8UC4, cv::COLOR_RGBA2BGR, 4}},
      {"bayer_rggb8", {CV_8UC1, cv::COLOR_BayerBG2BGR, 1}},
      {"bayer_bggr8", {CV_8UC1, cv::COLOR_BayerRG2BGR, 1}},
      {"bayer_gbrg8", {CV_8UC1, cv::COLOR_BayerGR2BGR, 1}},
      {"bayer_grbg8", {CV_8UC1, cv::COLOR_BayerGB2BGR, 1}}};
  const auto it = encodings.find(im.encoding);
  if (it == encodings.end())
    throw std::runtime_error(at + ": sensor_msgs/msg/Image encoding '" + im.encoding +
                             "' is not supported (bgr8, rgb8, mono8, bgra8, rgba8, bayer_*8)");
  const std::uint64_t bytes_per_row =
      static_cast<std::uint64_t>(im.width) * static_cast<std::uint64_t>(it->second.bytes_per_pixel);
  if (im.width == 0 || im.height == 0 || im.width > 10000 || im.height > 10000)
    throw std::runtime_error(at + ": image size " + std::to_string(im.width) + " x " +
                             std::to_string(im.height) + " px");
  if (im.step < bytes_per_row || static_cast<std::uint64_t>(im.step) * im.height > im.data.size())
    throw std::runtime_error(at + ": step " + std::to_string(im.step) + " and data of " +
                             std::to_string(im.data.size()) + " bytes do not hold " +
                             std::to_string(im.height) + " rows of " +
                             std::to_string(bytes_per_row) + " bytes");
  const cv::Mat view(static_cast<int>(im.height), static_cast<int>(im.width), it->second.type,
                     const_cast<char*>(im.data.data()), im.step);
  cv::Mat out;
  if (it->second.code < 0)
    out = view.clone();
  else
    cv::cvtColor(view, out, it->second.code);
  return out;
}

std::string camera_info_topic(const std::string& image_topic) {
  std::string t = image_topic;
  for (const char* suffix : {"/compressed"})
    if (t.size() > std::strlen(suffix) &&
        t.compare(t.size() - std::strlen(suffix), std::string::npos, suffix) == 0)
      t.resize(t.size() - std::strlen(suffix));
  const std::size_t slash = t.rfind('/');
  return (slash == std::string::npos ? std::string() : t.substr(0, slash)) + "/camera_info";
}

int list_bag(mcap::Reader& reader) {
  std::map<std::uint16_t, mcap::Channel> channels;
  std::map<std::uint16_t, mcap::Schema> schemas;
  std::map<std::uint16_t, std::uint64_t> counts;
  std::uint64_t messages = 0, start = 0, end = 0, chunks = 0;
  std::string compression;
  std::optional<mcap::Reader::Summary> s = reader.read_summary();
  if (s && s->statistics &&
      (!s->statistics->channel_message_counts.empty() || s->statistics->message_count == 0)) {
    channels = s->channels;
    schemas = s->schemas;
    counts = s->statistics->channel_message_counts;
    messages = s->statistics->message_count;
    start = s->statistics->message_start_time;
    end = s->statistics->message_end_time;
    chunks = s->statistics->chunk_count;
    std::set<std::string> kinds;
    for (const auto& i : s->chunk_indexes)
      kinds.insert(i.compression.empty() ? "uncompressed" : i.compression);
    for (const auto& k : kinds) compression += (compression.empty() ? "" : "+") + k;
  } else {
    const mcap::ScanSummary scan = reader.scan();
    channels = scan.channels;
    schemas = scan.schemas;
    counts = scan.message_counts;
    messages = scan.message_count;
    start = scan.message_start_time;
    end = scan.message_end_time;
    chunks = scan.chunk_count;
    for (const auto& [k, n] : scan.chunk_compressions)
      compression += (compression.empty() ? "" : "+") + (k.empty() ? "uncompressed" : k);
  }
  std::printf("%s: profile '%s', library '%s'; %llu messages in %llu chunks%s%s%s, %.3f s\n",
              reader.file().c_str(), reader.header().profile.c_str(),
              reader.header().library.c_str(), static_cast<unsigned long long>(messages),
              static_cast<unsigned long long>(chunks), compression.empty() ? "" : " (",
              compression.c_str(), compression.empty() ? "" : ")",
              messages ? static_cast<double>(end - start) * 1e-9 : 0.0);
  std::printf("%-36s %-44s %s\n", "topic", "type", "messages");
  for (const auto& [id, ch] : channels) {
    const auto sc = schemas.find(ch.schema_id);
    const auto n = counts.find(id);
    std::printf(
        "%-36s %-44s %llu\n", ch.topic.c_str(),
        sc == schemas.end() ? ("(" + ch.message_encoding + ")").c_str() : sc->second.name.c_str(),
        static_cast<unsigned long long>(n == counts.end() ? 0 : n->second));
  }
  return 0;
}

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

}  // namespace

int cmd_import_mcap(const ImportMcapArgs& a) {
  if (a.every < 1) throw std::invalid_argument("--every must be >= 1");
  mcap::Reader reader(a.mcap);
  if (a.list) return list_bag(reader);
  OutputFolder out(a.out, "import-mcap", {a.mcap, a.aerial}, a.overwrite);
  const fs::path& bag = a.mcap;

  // Pass 1: everything but the scans' and images' contents.
  const std::vector<std::string> camera_candidates =
      a.camera_given ? std::vector<std::string>{a.camera_topic}
                     : std::vector<std::string>{"/camera/image_raw", kImageTopic};
  std::set<std::string> info_topics;
  for (const auto& t : camera_candidates)
    if (!t.empty()) info_topics.insert(camera_info_topic(t));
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

  // The scans.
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
  const std::string lidar_frame = sorted.front().frame;
  for (const Stamped& s : sorted)
    if (s.frame != lidar_frame)
      throw std::runtime_error(bag.string() + ": the scans on " + a.lidar_topic +
                               " are in frames '" + lidar_frame + "' and '" + s.frame + "'");

  // The odometry (SLAM) trajectory of the base frame.
  std::vector<OdomSample> odom;
  std::string odom_frame;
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
  auto pose_at = [&](std::int64_t ns) -> std::optional<OdomSample> {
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
  };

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
  struct Row {
    std::int64_t ns;
    std::uint64_t scan;
    std::optional<std::uint64_t> image;
    OdomSample pose;
  };
  std::vector<Row> rows;
  std::size_t no_pose = 0;
  const std::vector<Stamped> camera_stamps = camera_topic.empty() ? std::vector<Stamped>{} : [&] {
    std::vector<Stamped> s = images[camera_topic];
    std::stable_sort(s.begin(), s.end(),
                     [](const Stamped& x, const Stamped& y) { return x.ns < y.ns; });
    return s;
  }();
  for (std::size_t k = 0; k < sorted.size(); k += static_cast<std::size_t>(a.every)) {
    const auto T = pose_at(sorted[k].ns);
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

void add_mcap_commands(CLI::App& app) {
  auto ea = std::make_shared<ExportMcapArgs>();
  auto* ex = app.add_subcommand(
      "export-mcap",
      "Write a dataset as a ROS 2 bag (MCAP) for Foxglove and rosbag2 (docs/INTEROP.md)");
  ex->add_option("--dataset", ea->dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  ex->add_option("--out", ea->out, "The bag to write (.mcap)")->required();
  ex->add_option("--estimates", ea->estimates, "A localizer's estimates.csv, as /ugvreg/estimate")
      ->check(CLI::ExistingFile);
  ex->add_option("--compression", ea->compression, "Chunk compression: zstd (default), lz4 or none")
      ->check(CLI::IsMember({"zstd", "lz4", "none"}));
  ex->add_flag("--overwrite", ea->overwrite, "Replace an existing --out file");
  ex->callback([ea] { run_command([&] { return cmd_export_mcap(*ea); }); });

  auto ia = std::make_shared<ImportMcapArgs>();
  auto* im = app.add_subcommand(
      "import-mcap", "Turn a ROS 2 bag (MCAP, CDR) into a dataset's sensor/ (docs/INTEROP.md)");
  im->add_option("--mcap", ia->mcap, "The bag (.mcap)")->required()->check(CLI::ExistingFile);
  im->add_option("--out", ia->out, "Dataset folder to write (its sensor/)");
  auto* camera = im->add_option("--camera-topic", ia->camera_topic,
                                "Image or CompressedImage topic (default /camera/image_raw, else "
                                "/camera/image_raw/compressed; '' for none)");
  im->add_option("--lidar-topic", ia->lidar_topic, "PointCloud2 topic (default /velodyne_points)");
  auto* odom = im->add_option("--odom-topic", ia->odom_topic,
                              "nav_msgs/Odometry (or TFMessage) topic of the robot's GPS-free "
                              "odometry/SLAM (default /odom, else odom -> base on /tf)");
  im->add_option("--base-frame", ia->base_frame,
                 "The robot's base frame, on the ground (default base_link)");
  im->add_option("--every", ia->every, "Keep every n-th scan (10 Hz -> 1 Hz: 10)");
  im->add_option(
        "--aerial", ia->aerial,
        "Folder with the UAV map (map.yaml, orthophoto.png, dem.tiff) to put in sensor/aerial")
      ->check(CLI::ExistingDirectory);
  im->add_flag("--list", ia->list,
               "Print the bag's topics, types and message counts; write nothing");
  im->add_flag("--overwrite", ia->overwrite,
               "Replace a non-empty --out that ugvreg import-mcap did not write");
  im->callback([ia, camera, odom] {
    ia->camera_given = camera->count() > 0;
    ia->odom_given = odom->count() > 0;
    if (!ia->list && ia->out.empty()) throw CLI::RequiredError("--out (or --list)");
    run_command([&] { return cmd_import_mcap(*ia); });
  });
}

}  // namespace ugvreg
