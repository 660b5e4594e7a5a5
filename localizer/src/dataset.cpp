#include "localizer/dataset.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace localizer {
namespace fs = std::filesystem;

DatasetError::DatasetError(const fs::path& file, const std::string& problem)
    : std::runtime_error(file.string() + ": " + problem) {}

namespace {

std::ifstream open_input(const fs::path& file, std::ios::openmode mode = std::ios::in) {
  if (!fs::exists(file)) throw DatasetError(file, "file not found");
  std::ifstream in(file, mode);
  if (!in) throw DatasetError(file, "cannot be opened");
  return in;
}

YAML::Node load_yaml(const fs::path& file) {
  open_input(file);
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw DatasetError(file, std::string("malformed YAML: ") + e.what());
  }
}

template <typename T>
T yaml_get(const YAML::Node& node, const std::string& key, const fs::path& file) {
  if (!node[key]) throw DatasetError(file, "missing key '" + key + "'");
  try {
    return node[key].as<T>();
  } catch (const YAML::Exception&) {
    throw DatasetError(file, "key '" + key + "' has the wrong type");
  }
}

double finite(double v, const std::string& what, const fs::path& file) {
  if (!std::isfinite(v)) throw DatasetError(file, what + " is not finite");
  return v;
}

Eigen::Isometry3d read_transform(const YAML::Node& node, const std::string& key, const fs::path& file) {
  const YAML::Node t = node[key];
  if (!t) throw DatasetError(file, "missing key '" + key + "'");
  const auto xyz = yaml_get<std::vector<double>>(t, "translation_m", file);
  const auto q = yaml_get<std::vector<double>>(t, "rotation_xyzw", file);
  if (xyz.size() != 3 || q.size() != 4) throw DatasetError(file, key + " needs 3 translation and 4 quaternion values");
  for (double v : xyz) finite(v, key, file);
  Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (!(std::abs(quat.norm() - 1.0) < 1e-3)) throw DatasetError(file, key + " quaternion is not unit length");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() << xyz[0], xyz[1], xyz[2];
  return T;
}

// --- PCD ---------------------------------------------------------------------------------
struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  int offset = 0;
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::size_t points = 0;
  std::string data;
  int point_size = 0;
  const PcdField* find(const std::string& name) const {
    for (const PcdField& f : fields) {
      if (f.name == name) return &f;
    }
    return nullptr;
  }
};

PcdHeader parse_pcd_header(std::istream& in, const fs::path& file) {
  PcdHeader h;
  std::string line;
  std::vector<int> sizes, counts;
  std::vector<char> types;
  std::size_t width = 0, height = 1;
  bool have_points = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") {
      for (std::string n; ls >> n;) h.fields.push_back({n});
    } else if (key == "SIZE") {
      for (int v; ls >> v;) sizes.push_back(v);
    } else if (key == "TYPE") {
      for (char c; ls >> c;) types.push_back(c);
    } else if (key == "COUNT") {
      for (int v; ls >> v;) counts.push_back(v);
    } else if (key == "WIDTH") {
      ls >> width;
    } else if (key == "HEIGHT") {
      ls >> height;
    } else if (key == "POINTS") {
      ls >> h.points;
      have_points = true;
    } else if (key == "DATA") {
      ls >> h.data;
      break;
    } else {
      throw DatasetError(file, "unknown PCD header line '" + key + "'");
    }
  }
  if (h.data.empty()) throw DatasetError(file, "not a PCD file (no DATA line)");
  if (h.fields.empty() || sizes.size() != h.fields.size() || types.size() != h.fields.size())
    throw DatasetError(file, "PCD FIELDS, SIZE and TYPE disagree");
  if (counts.empty()) counts.assign(h.fields.size(), 1);
  if (counts.size() != h.fields.size()) throw DatasetError(file, "PCD COUNT disagrees with FIELDS");
  if (!have_points) h.points = width * height;
  if (h.points != width * height) throw DatasetError(file, "PCD POINTS != WIDTH * HEIGHT");
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    PcdField& f = h.fields[i];
    f.size = sizes[i];
    f.type = types[i];
    f.count = counts[i];
    f.offset = h.point_size;
    if (!(f.type == 'F' || f.type == 'U' || f.type == 'I') || !(f.size == 1 || f.size == 2 || f.size == 4 || f.size == 8) ||
        f.count < 1)
      throw DatasetError(file, "PCD field '" + f.name + "' has an unsupported type/size/count");
    h.point_size += f.size * f.count;
  }
  for (const char* axis : {"x", "y", "z"}) {
    const PcdField* f = h.find(axis);
    if (!f || f->type != 'F') throw DatasetError(file, std::string("PCD has no float field '") + axis + "'");
  }
  return h;
}

double decode_value(const unsigned char* p, const PcdField& f) {
  auto get = [p](auto v) { std::memcpy(&v, p, sizeof v); return static_cast<double>(v); };
  switch (f.type) {
    case 'F': return f.size == 4 ? get(float{}) : get(double{});
    case 'U':
      return f.size == 1 ? get(std::uint8_t{}) : f.size == 2 ? get(std::uint16_t{}) : f.size == 4 ? get(std::uint32_t{}) : get(std::uint64_t{});
    default:
      return f.size == 1 ? get(std::int8_t{}) : f.size == 2 ? get(std::int16_t{}) : f.size == 4 ? get(std::int32_t{}) : get(std::int64_t{});
  }
}

std::vector<double> read_pcd_values(std::istream& in, const PcdHeader& h, const fs::path& file) {
  // All fields of all points as doubles, in field order (first element of each field).
  const std::size_t nf = h.fields.size();
  std::vector<double> values(h.points * nf);
  if (h.data == "binary") {
    std::vector<unsigned char> buffer(h.points * static_cast<std::size_t>(h.point_size));
    in.read(reinterpret_cast<char*>(buffer.data()), static_cast<std::streamsize>(buffer.size()));
    if (static_cast<std::size_t>(in.gcount()) != buffer.size())
      throw DatasetError(file, "PCD binary data is truncated (" + std::to_string(in.gcount()) + " of " +
                                   std::to_string(buffer.size()) + " bytes)");
    for (std::size_t i = 0; i < h.points; ++i) {
      const unsigned char* point = buffer.data() + i * static_cast<std::size_t>(h.point_size);
      for (std::size_t f = 0; f < nf; ++f) values[i * nf + f] = decode_value(point + h.fields[f].offset, h.fields[f]);
    }
  } else if (h.data == "ascii") {
    for (std::size_t i = 0; i < h.points; ++i) {
      for (std::size_t f = 0; f < nf; ++f) {
        for (int c = 0; c < h.fields[f].count; ++c) {
          double v;
          if (!(in >> v)) throw DatasetError(file, "PCD ascii data is truncated or not numeric at point " + std::to_string(i));
          if (c == 0) values[i * nf + f] = v;
        }
      }
    }
  } else {
    throw DatasetError(file, "PCD DATA '" + h.data + "' is not supported (use ascii or binary)");
  }
  return values;
}

std::size_t field_index(const PcdHeader& h, const std::string& name) {
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    if (h.fields[i].name == name) return i;
  }
  return h.fields.size();
}

}  // namespace

PointCloud read_pcd(const fs::path& file) {
  std::ifstream in = open_input(file, std::ios::binary);
  const PcdHeader h = parse_pcd_header(in, file);
  const std::vector<double> values = read_pcd_values(in, h, file);
  const std::size_t nf = h.fields.size();
  const std::size_t ix = field_index(h, "x"), iy = field_index(h, "y"), iz = field_index(h, "z");
  const std::size_t ii = field_index(h, "intensity"), ir = field_index(h, "ring");
  PointCloud cloud;
  cloud.points.reserve(h.points);
  for (std::size_t i = 0; i < h.points; ++i) {
    const double* v = &values[i * nf];
    if (!std::isfinite(v[ix]) || !std::isfinite(v[iy]) || !std::isfinite(v[iz])) continue;  // PCL's NaN = no return
    cloud.points.emplace_back(static_cast<float>(v[ix]), static_cast<float>(v[iy]), static_cast<float>(v[iz]));
    if (ii < nf) cloud.intensity.push_back(static_cast<float>(v[ii]));
    if (ir < nf) cloud.ring.push_back(static_cast<std::uint16_t>(v[ir]));
  }
  return cloud;
}

std::vector<StampedPose> read_tum(const fs::path& file) {
  std::ifstream in = open_input(file);
  std::vector<StampedPose> poses;
  std::string line;
  for (int number = 1; std::getline(in, line); ++number) {
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    std::istringstream ls(line);
    double v[8];
    for (double& x : v) {
      if (!(ls >> x) || !std::isfinite(x))
        throw DatasetError(file, "line " + std::to_string(number) + ": expected 't x y z qx qy qz qw' (finite numbers)");
    }
    const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(std::abs(q.norm() - 1.0) < 1e-3)) throw DatasetError(file, "line " + std::to_string(number) + ": quaternion is not unit length");
    if (!poses.empty() && !(v[0] > poses.back().t_s))
      throw DatasetError(file, "line " + std::to_string(number) + ": timestamps must increase");
    StampedPose p;
    p.t_s = v[0];
    p.T.linear() = q.normalized().toRotationMatrix();
    p.T.translation() << v[1], v[2], v[3];
    poses.push_back(p);
  }
  return poses;
}

void write_tum(const fs::path& file, const std::vector<StampedPose>& poses) {
  std::ofstream out(file);
  if (!out) throw DatasetError(file, "cannot be written");
  out << "# t x y z qx qy qz qw\n" << std::fixed;
  for (const StampedPose& p : poses) {
    const Eigen::Quaterniond q(p.T.linear());
    const Eigen::Vector3d& t = p.T.translation();
    out << std::setprecision(6) << p.t_s << ' ' << std::setprecision(4) << t.x() << ' ' << t.y() << ' ' << t.z() << ' '
        << std::setprecision(7) << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
  }
  if (!out) throw DatasetError(file, "write failed");
}

MapGrid read_map_grid(const fs::path& map_yaml) {
  const YAML::Node n = load_yaml(map_yaml);
  MapGrid g;
  g.resolution_m = finite(yaml_get<double>(n, "resolution_m", map_yaml), "resolution_m", map_yaml);
  g.origin_x_m = finite(yaml_get<double>(n, "origin_x_m", map_yaml), "origin_x_m", map_yaml);
  g.origin_y_m = finite(yaml_get<double>(n, "origin_y_m", map_yaml), "origin_y_m", map_yaml);
  g.width_px = yaml_get<int>(n, "width_px", map_yaml);
  g.height_px = yaml_get<int>(n, "height_px", map_yaml);
  if (!(g.resolution_m > 0.0)) throw DatasetError(map_yaml, "resolution_m must be > 0");
  if (g.width_px <= 0 || g.height_px <= 0 || g.width_px > 100000 || g.height_px > 100000)
    throw DatasetError(map_yaml, "width_px/height_px out of range");
  return g;
}

Calibration read_calibration(const fs::path& calibration_yaml) {
  const YAML::Node n = load_yaml(calibration_yaml);
  Calibration c;
  c.T_base_lidar = read_transform(n, "T_base_lidar", calibration_yaml);
  if (const YAML::Node cam = n["camera"]) {
    c.T_base_camera = read_transform(n, "T_base_camera", calibration_yaml);
    PinholeIntrinsics k;
    if (yaml_get<std::string>(cam, "model", calibration_yaml) != "pinhole")
      throw DatasetError(calibration_yaml, "camera.model must be 'pinhole'");
    k.width_px = yaml_get<int>(cam, "width_px", calibration_yaml);
    k.height_px = yaml_get<int>(cam, "height_px", calibration_yaml);
    k.fx_px = finite(yaml_get<double>(cam, "fx_px", calibration_yaml), "fx_px", calibration_yaml);
    k.fy_px = finite(yaml_get<double>(cam, "fy_px", calibration_yaml), "fy_px", calibration_yaml);
    k.cx_px = finite(yaml_get<double>(cam, "cx_px", calibration_yaml), "cx_px", calibration_yaml);
    k.cy_px = finite(yaml_get<double>(cam, "cy_px", calibration_yaml), "cy_px", calibration_yaml);
    if (k.width_px <= 0 || k.height_px <= 0 || !(k.fx_px > 0) || !(k.fy_px > 0))
      throw DatasetError(calibration_yaml, "camera intrinsics out of range");
    c.camera = k;
  }
  return c;
}

cv::Mat read_image(const fs::path& file, int imread_flags) {
  open_input(file);
  cv::Mat image = cv::imread(file.string(), imread_flags);
  if (image.empty()) throw DatasetError(file, "not a readable image");
  return image;
}

namespace {

std::vector<Frame> read_frames(const fs::path& csv, const fs::path& sensor_dir) {
  std::ifstream in = open_input(csv);
  std::string line;
  if (!std::getline(in, line) || line.rfind("index,t_s,scan,image", 0) != 0)
    throw DatasetError(csv, "first line must be the header 'index,t_s,scan,image'");
  std::vector<Frame> frames;
  for (int number = 2; std::getline(in, line); ++number) {
    if (line.empty() || line == "\r") continue;
    std::vector<std::string> cols;
    std::stringstream ls(line);
    for (std::string col; std::getline(ls, col, ',');) cols.push_back(col);
    if (line.back() == ',') cols.emplace_back();
    if (cols.size() != 4) throw DatasetError(csv, "line " + std::to_string(number) + ": expected 4 columns");
    Frame f;
    try {
      f.index = std::stoi(cols[0]);
      f.t_s = std::stod(cols[1]);
    } catch (const std::exception&) {
      throw DatasetError(csv, "line " + std::to_string(number) + ": index/t_s are not numbers");
    }
    if (!std::isfinite(f.t_s) || (!frames.empty() && !(f.t_s > frames.back().t_s)))
      throw DatasetError(csv, "line " + std::to_string(number) + ": t_s must be finite and increasing");
    if (cols[2].empty()) throw DatasetError(csv, "line " + std::to_string(number) + ": every frame needs a scan");
    f.scan = sensor_dir / cols[2];
    if (!cols[3].empty() && cols[3] != "\r") f.image = sensor_dir / cols[3];
    frames.push_back(f);
  }
  if (frames.empty()) throw DatasetError(csv, "no frames");
  return frames;
}

}  // namespace

Dataset Dataset::open(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  const fs::path sensor = dir / "sensor";
  if (!fs::is_directory(sensor)) throw DatasetError(sensor, "not a dataset: no sensor/ folder");
  d.aerial_.grid = read_map_grid(sensor / "aerial" / "map.yaml");
  d.aerial_.orthophoto = read_image(sensor / "aerial" / "orthophoto.png", cv::IMREAD_COLOR);
  d.aerial_.dem_m = read_image(sensor / "aerial" / "dem.tiff", cv::IMREAD_UNCHANGED);
  const cv::Size size(d.aerial_.grid.width_px, d.aerial_.grid.height_px);
  if (d.aerial_.orthophoto.size() != size)
    throw DatasetError(sensor / "aerial" / "orthophoto.png", "size differs from map.yaml");
  if (d.aerial_.dem_m.size() != size || d.aerial_.dem_m.type() != CV_32F)
    throw DatasetError(sensor / "aerial" / "dem.tiff", "must be single-channel float32 of the map.yaml size");
  if (!cv::checkRange(d.aerial_.dem_m)) throw DatasetError(sensor / "aerial" / "dem.tiff", "contains NaN or infinity");
  d.calibration_ = read_calibration(sensor / "calibration.yaml");
  d.frames_ = read_frames(sensor / "frames.csv", sensor);
  d.slam_ = read_tum(sensor / "slam.txt");
  if (d.slam_.size() != d.frames_.size())
    throw DatasetError(sensor / "slam.txt", "has " + std::to_string(d.slam_.size()) + " poses for " +
                                                std::to_string(d.frames_.size()) + " frames");
  for (std::size_t k = 0; k < d.frames_.size(); ++k) {
    if (std::abs(d.slam_[k].t_s - d.frames_[k].t_s) > 1e-3)
      throw DatasetError(sensor / "slam.txt", "pose " + std::to_string(k) + " is not at its frame's time");
  }
  return d;
}

PointCloud Dataset::load_scan(std::size_t frame) const { return read_pcd(frames_.at(frame).scan); }

cv::Mat Dataset::load_image(std::size_t frame) const {
  const Frame& f = frames_.at(frame);
  return f.image.empty() ? cv::Mat() : read_image(f.image, cv::IMREAD_COLOR);
}

}  // namespace localizer
