#include "sim/dataset_writer.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "sim/semantic_class.hpp"

namespace sim {
namespace fs = std::filesystem;

namespace {

[[noreturn]] void fail(const fs::path& file, const std::string& problem) {
  throw std::runtime_error(file.string() + ": " + problem);
}

std::ofstream open_output(const fs::path& file, std::ios::openmode mode = std::ios::out) {
  std::ofstream out(file, mode);
  if (!out) fail(file, "cannot be written");
  return out;
}

void close_checked(std::ofstream& out, const fs::path& file) {
  out.close();
  if (!out) fail(file, "write failed (disk full?)");
}

template <typename T>
void put(std::vector<char>& buffer, T value) {
  const auto* bytes = reinterpret_cast<const char*>(&value);
  buffer.insert(buffer.end(), bytes, bytes + sizeof(T));
}

}  // namespace

bool in_pcd(const LidarScan& scan, const LidarPoint& p) {
  return scan.return_mode != Hdl32eReturnMode::kDual ||
         (p.returns & LidarPoint::kReturnStrongest) != 0;
}

void write_pcd(const fs::path& file, const LidarScan& scan) {
  std::ofstream out = open_output(file, std::ios::binary);
  std::size_t n = scan.points.size();
  if (scan.return_mode == Hdl32eReturnMode::kDual) {
    n = static_cast<std::size_t>(
        std::count_if(scan.points.begin(), scan.points.end(),
                      [&](const LidarPoint& p) { return in_pcd(scan, p); }));
  }
  out << "# .PCD v0.7 - ugvreg HDL-32E revolution, lidar frame at each point's firing time\n"
      << "VERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\n"
      << "COUNT 1 1 1 1 1 1\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n
      << "\nDATA binary\n";
  std::vector<char> buffer;
  buffer.reserve(n * 22);
  for (const LidarPoint& p : scan.points) {
    if (!in_pcd(scan, p)) continue;
    put(buffer, p.x);
    put(buffer, p.y);
    put(buffer, p.z);
    put(buffer, p.intensity);
    put(buffer, p.ring);
    put(buffer, p.time_s);
  }
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  close_checked(out, file);
}

void write_semantickitti_labels(const fs::path& file, const LidarScan& scan,
                                const MovingInstances* moving) {
  std::ofstream out = open_output(file, std::ios::binary);
  std::vector<char> buffer;
  buffer.reserve(scan.points.size() * 4);
  for (const LidarPoint& p : scan.points) {
    if (!in_pcd(scan, p)) continue;
    const std::uint32_t c = p.label & 0xFFFFu;
    if (c >= static_cast<std::uint32_t>(kNumSemanticClasses))
      fail(file, "a point of unknown class " + std::to_string(c));
    std::uint32_t id = class_info(static_cast<SemanticClass>(c)).kitti_id;
    const std::uint32_t instance = p.label >> 16;
    if (moving != nullptr && instance >= moving->first_instance &&
        instance - moving->first_instance < moving->kitti_id.size()) {
      id = moving->kitti_id[instance - moving->first_instance];
    }
    put(buffer, id | (p.label & 0xFFFF0000u));
  }
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  close_checked(out, file);
}

void write_semantickitti_yaml(const fs::path& file, bool moving_actors) {
  YAML::Emitter y;
  y << YAML::Comment(
      "SemanticKITTI ids of truth/labels/*.label (semantic-kitti.yaml's shape); learning_map: id "
      "-> ugvreg class");
  y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << "ugvreg";
  std::map<std::uint16_t, std::string_view> names;
  for (int c = 0; c < kNumSemanticClasses; ++c)
    names.emplace(class_info(static_cast<SemanticClass>(c)).kitti_id,
                  class_info(static_cast<SemanticClass>(c)).kitti_name);
  // The actors' moving classes (semantic-kitti.yaml's ids, names and colours) and the ugvreg
  // class their geometry has.
  struct MovingClass {
    std::uint16_t id;
    std::string_view name;
    int b, g, r;
    SemanticClass learning;
  };
  static constexpr MovingClass kMoving[] = {
      {252, "moving-car", 245, 150, 100, SemanticClass::kVehicle},
      {253, "moving-bicyclist", 200, 40, 255, SemanticClass::kObstacle},
      {254, "moving-person", 30, 30, 255, SemanticClass::kObstacle}};
  const std::size_t num_moving = moving_actors ? std::size(kMoving) : 0;
  for (std::size_t k = 0; k < num_moving; ++k) names.emplace(kMoving[k].id, kMoving[k].name);
  auto moving_class = [&](std::uint16_t id) -> const MovingClass* {
    for (std::size_t k = 0; k < num_moving; ++k)
      if (kMoving[k].id == id) return &kMoving[k];
    return nullptr;
  };
  y << YAML::Key << "labels" << YAML::Value << YAML::BeginMap;
  for (const auto& [id, name] : names) y << YAML::Key << id << YAML::Value << std::string(name);
  y << YAML::EndMap << YAML::Key << "color_map" << YAML::Value << YAML::BeginMap;
  for (const auto& [id, name] : names) {
    if (const MovingClass* m = moving_class(id)) {
      y << YAML::Key << id << YAML::Value << YAML::Flow << YAML::BeginSeq << m->b << m->g << m->r
        << YAML::EndSeq;
      continue;
    }
    const KittiColour* k = kitti_colour(id);
    if (k == nullptr) fail(file, "no colour for SemanticKITTI id " + std::to_string(id));
    y << YAML::Key << id << YAML::Value << YAML::Flow << YAML::BeginSeq << int{k->b} << int{k->g}
      << int{k->r} << YAML::EndSeq;
  }
  y << YAML::EndMap << YAML::Key << "learning_map" << YAML::Value << YAML::BeginMap;
  for (const auto& [id, name] :
       names) {  // the first ugvreg class of each id (vegetation: the canopy)
    if (const MovingClass* m = moving_class(id)) {
      y << YAML::Key << id << YAML::Value << static_cast<int>(m->learning);
      continue;
    }
    for (int c = 0; c < kNumSemanticClasses; ++c)
      if (class_info(static_cast<SemanticClass>(c)).kitti_id == id) {
        y << YAML::Key << id << YAML::Value << c;
        break;
      }
  }
  y << YAML::EndMap << YAML::Key << "learning_map_inv" << YAML::Value << YAML::BeginMap;
  for (int c = 0; c < kNumSemanticClasses; ++c)
    y << YAML::Key << c << YAML::Value << class_info(static_cast<SemanticClass>(c)).kitti_id;
  y << YAML::EndMap << YAML::Key << "learning_ignore" << YAML::Value << YAML::BeginMap;
  for (int c = 0; c < kNumSemanticClasses; ++c) y << YAML::Key << c << YAML::Value << (c == 0);
  y << YAML::EndMap << YAML::EndMap;
  if (!y.good()) fail(file, "YAML emitter error: " + y.GetLastError());
  write_text(file, std::string(y.c_str()) + "\n");
}

void write_tum(const fs::path& file, const std::vector<StampedPose>& poses) {
  std::ofstream out = open_output(file);
  out << "# t x y z qx qy qz qw\n";
  char line[256];
  for (const StampedPose& p : poses) {
    const Eigen::Quaterniond q(p.T.linear());
    const Eigen::Vector3d& t = p.T.translation();
    std::snprintf(line, sizeof line, "%.6f %.4f %.4f %.4f %.7f %.7f %.7f %.7f\n", p.t_s, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    out << line;
  }
  close_checked(out, file);
}

void write_map_yaml(const fs::path& file, const AerialGrid& grid) {
  // yaml-cpp's emitter; the numbers as fixed-decimal text, so the file is byte-identical per grid.
  auto fixed = [](double value, int decimals) {
    char text[64];
    std::snprintf(text, sizeof text, "%.*f", decimals, value);
    return std::string(text);
  };
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "format" << YAML::Value << "ugvreg-map-1";
  y << YAML::Key << "resolution_m" << YAML::Value << fixed(grid.resolution_m, 6);
  y << YAML::Key << "origin_x_m" << YAML::Value << fixed(grid.origin_x_m, 4);
  y << YAML::Key << "origin_y_m" << YAML::Value << fixed(grid.origin_y_m, 4);
  y << YAML::Key << "width_px" << YAML::Value << grid.width_px;
  y << YAML::Key << "height_px" << YAML::Value << grid.height_px;
  y << YAML::EndMap;
  if (!y.good()) fail(file, "YAML emitter error: " + y.GetLastError());
  write_text(file, std::string(y.c_str()) + "\n");
}

void write_image(const fs::path& file, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(file.string(), image);
  } catch (const cv::Exception& e) {
    fail(file, e.what());
  }
  if (!ok) fail(file, "image could not be encoded or written");
}

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out = open_output(file);
  out << text;
  close_checked(out, file);
}

DatasetWriter::DatasetWriter(fs::path out_dir) : out_dir_(std::move(out_dir)) {
  if (out_dir_.filename().empty()) out_dir_ = out_dir_.parent_path();
  const fs::path parent = out_dir_.parent_path().empty() ? fs::path(".") : out_dir_.parent_path();
  fs::create_directories(parent);
  partial_dir_ =
      parent / ("." + out_dir_.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial_dir_);
  fs::create_directories(partial_dir_);
}

DatasetWriter::~DatasetWriter() {
  if (!committed_) {
    std::error_code ignored;
    fs::remove_all(partial_dir_, ignored);
  }
}

fs::path DatasetWriter::path(const fs::path& relative) const {
  const fs::path p = partial_dir_ / relative;
  fs::create_directories(p.parent_path());
  return p;
}

void DatasetWriter::commit() {
  // Replace an existing dataset in two renames, so the destination is never half-written.
  const fs::path old = out_dir_.parent_path() /
                       ("." + out_dir_.filename().string() + ".old-" + std::to_string(::getpid()));
  const bool had_old = fs::exists(out_dir_);
  if (had_old) fs::rename(out_dir_, old);
  fs::rename(partial_dir_, out_dir_);
  committed_ = true;
  if (had_old) fs::remove_all(old);
}

}  // namespace sim
