#include "localizer/dataset.hpp"

#include <sys/stat.h>
#include <tbb/parallel_invoke.h>

#include <opencv2/imgcodecs.hpp>

#include "dataset_io.hpp"

namespace localizer {
namespace fs = std::filesystem;
using namespace dataset_io;

DatasetError::DatasetError(const fs::path& file, const std::string& problem)
    : std::runtime_error(file.string() + ": " + problem) {}

Calibration read_calibration(const fs::path& calibration_yaml) {
  return guarded(calibration_yaml, [&] {
    const fs::path& file = calibration_yaml;
    const YAML::Node n = load_yaml(file);
    check_format(n, "ugvreg-calibration-1", file);
    Calibration c;
    c.T_base_lidar = read_transform(n, "T_base_lidar", file);
    in_range(c.T_base_lidar.translation().z(), kMinLidarHeight_m, kMaxLidarHeight_m,
             "T_base_lidar height (z, m)", file);
    if (yaml_child(n, "camera", file)) {
      const YAML::Node cam = yaml_map(n, "camera", file);
      c.T_base_camera = read_transform(n, "T_base_camera", file);
      PinholeIntrinsics k;
      if (yaml_get<std::string>(cam, "model", file) != "pinhole")
        throw DatasetError(file, "camera.model must be 'pinhole'");
      k.width_px = yaml_get<int>(cam, "width_px", file);
      k.height_px = yaml_get<int>(cam, "height_px", file);
      in_range(k.width_px, 1, kMaxImageSide_px, "camera.width_px", file);
      in_range(k.height_px, 1, kMaxImageSide_px, "camera.height_px", file);
      k.fx_px = finite(yaml_get<double>(cam, "fx_px", file), "camera.fx_px", file);
      k.fy_px = finite(yaml_get<double>(cam, "fy_px", file), "camera.fy_px", file);
      k.cx_px = finite(yaml_get<double>(cam, "cx_px", file), "camera.cx_px", file);
      k.cy_px = finite(yaml_get<double>(cam, "cy_px", file), "camera.cy_px", file);
      for (const auto& [v, what] :
           {std::pair{k.fx_px, "camera.fx_px"}, std::pair{k.fy_px, "camera.fy_px"}}) {
        if (!(v > 0.0 && v < kMaxFocal_px))
          throw DatasetError(file, std::string(what) + " = " + num(v) +
                                       " is outside the plausible range (0, " + num(kMaxFocal_px) +
                                       ")");
      }
      const double mx = kPrincipalPointMargin * k.width_px,
                   my = kPrincipalPointMargin * k.height_px;
      in_range(k.cx_px, -mx, k.width_px + mx,
               "camera.cx_px (principal point within the image, 25 % margin)", file);
      in_range(k.cy_px, -my, k.height_px + my,
               "camera.cy_px (principal point within the image, 25 % margin)", file);
      c.camera = k;
    }
    if (yaml_child(n, "lidar", file)) {
      const YAML::Node lidar = yaml_map(n, "lidar", file);
      yaml_get<std::string>(lidar, "model", file);
      c.lidar_rotation_hz =
          in_range(finite(yaml_get<double>(lidar, "rotation_hz", file), "lidar.rotation_hz", file),
                   kMinRotationHz, kMaxRotationHz, "lidar.rotation_hz", file);
    }
    return c;
  });
}

void Dataset::read_map_side() {
  const fs::path sensor = dir_ / "sensor";
  std::error_code ec;
  if (!fs::is_directory(sensor, ec)) throw DatasetError(sensor, "not a dataset: no sensor/ folder");
  const fs::path aerial = sensor / "aerial";
  aerial_.grid = read_map_grid(aerial / "map.yaml");
  const cv::Size size(aerial_.grid.width_px, aerial_.grid.height_px);
  aerial_.orthophoto = guarded(aerial / "orthophoto.png", [&] {
    return read_image_of_size(aerial / "orthophoto.png", cv::IMREAD_COLOR, size, "map.yaml");
  });
  aerial_.dem_m =
      guarded(aerial / "dem.tiff", [&] { return read_dem(aerial / "dem.tiff", aerial_.grid); });
  aerial_.dem_file = aerial / "dem.tiff";
  calibration_ = read_calibration(sensor / "calibration.yaml");
}

Dataset Dataset::open_growing(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  d.growing_ = true;
  d.read_map_side();
  d.refresh();
  return d;
}

namespace {

// Live mode: the complete lines appended to `file` since `g` was read, each without its newline;
// `next` is `g` after reading them. Returns false if the file is as `g` saw it.
template <class GrowingFile>
bool read_appended(const fs::path& file, const GrowingFile& g, GrowingFile& next,
                   std::vector<std::string>& lines) {
  next = g;
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    if (g.exists) throw DatasetError(file, "disappeared while it was followed");
    return false;
  }
  if (!S_ISREG(st.st_mode)) throw DatasetError(file, "is not a regular file");
  next.exists = true;
  next.size = static_cast<std::uintmax_t>(st.st_size);
  next.inode = static_cast<std::uintmax_t>(st.st_ino);
  next.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  if (g.exists && next.size == g.size && next.inode == g.inode && next.mtime_ns == g.mtime_ns)
    return false;
  const std::string appended_only = ": a followed file may only be appended to";
  if (g.offset > 0 && next.inode != g.inode)
    throw DatasetError(file, "was replaced by another file" + appended_only);
  if (next.size < g.offset)
    throw DatasetError(file, "is " + std::to_string(next.size) + " bytes, shorter than the " +
                                 std::to_string(g.offset) + " read before" + appended_only);
  // From the start of the last line read: it must be unchanged.
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DatasetError(file, "cannot be opened");
  const std::uintmax_t from = g.offset - g.last_line.size();
  in.seekg(static_cast<std::streamoff>(from));
  std::string text;
  char chunk[1 << 16];
  while (in.read(chunk, sizeof chunk) || in.gcount() > 0)
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
  if (in.bad()) throw DatasetError(file, "read failed");
  if (text.compare(0, g.last_line.size(), g.last_line) != 0)
    throw DatasetError(
        file, "line " + std::to_string(g.lines) + " changed after it was read" + appended_only);
  const std::size_t end = text.rfind('\n');
  if (end == std::string::npos || end < g.last_line.size()) return true;  // no complete line yet
  std::size_t start = g.last_line.size();
  for (std::size_t nl; start <= end && (nl = text.find('\n', start)) != std::string::npos;
       start = nl + 1)
    lines.push_back(text.substr(start, nl - start));
  next.offset = from + end + 1;
  next.lines = g.lines + lines.size();
  next.last_line = lines.back() + "\n";
  return true;
}

}  // namespace

std::size_t Dataset::refresh() {
  if (!growing_)
    throw std::logic_error("Dataset::refresh() needs a dataset from Dataset::open_growing()");
  const fs::path sensor = dir_ / "sensor", csv = sensor / "frames.csv",
                 slam_file = sensor / "slam.txt";
  // frames.csv first: a writer appends a frame's pose before its row (docs/DATASET.md, "Live
  // mode").
  GrowingFile frames_next, slam_next;
  std::vector<std::string> row_lines, pose_lines;
  const bool rows_changed =
      guarded(csv, [&] { return read_appended(csv, frames_file_, frames_next, row_lines); });
  const bool poses_changed = guarded(
      slam_file, [&] { return read_appended(slam_file, slam_file_, slam_next, pose_lines); });
  if (!rows_changed && !poses_changed) return 0;
  std::vector<Frame> rows = rows_ahead_;
  std::vector<StampedPose> poses = poses_ahead_;
  guarded(csv, [&] {
    std::size_t number = frames_file_.lines;
    for (std::string& line : row_lines) {
      ++number;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (number == 1) {
        if (!is_frames_header(line))
          throw DatasetError(csv, "first line must be the header 'index,t_s,scan,image'");
        continue;
      }
      if (trim(line).empty()) continue;
      const Frame* previous = !rows.empty()      ? &rows.back()
                              : !frames_.empty() ? &frames_.back()
                                                 : nullptr;
      rows.push_back(parse_frame_row(line, number, csv, sensor, previous));
    }
    return 0;
  });
  guarded(slam_file, [&] {
    std::size_t number = slam_file_.lines;
    for (const std::string& line : pose_lines) {
      const StampedPose* previous = !poses.empty()   ? &poses.back()
                                    : !slam_.empty() ? &slam_.back()
                                                     : nullptr;
      if (std::optional<StampedPose> p = parse_tum_line(line, ++number, slam_file, previous))
        poses.push_back(*p);
    }
    return 0;
  });
  const std::size_t n = std::min(rows.size(), poses.size());
  for (std::size_t k = 0; k < n; ++k) {
    if (std::abs(poses[k].t_s - rows[k].t_s) > 1e-3)
      throw DatasetError(slam_file, "pose " + std::to_string(frames_.size() + k) +
                                        " is not at its frame's time (frames.csv line " +
                                        std::to_string(rows[k].csv_line) + ")");
  }
  const auto split = static_cast<std::ptrdiff_t>(n);
  frames_.insert(frames_.end(), rows.begin(), rows.begin() + split);
  slam_.insert(slam_.end(), poses.begin(), poses.begin() + split);
  rows_ahead_.assign(rows.begin() + split, rows.end());
  poses_ahead_.assign(poses.begin() + split, poses.end());
  frames_file_ = frames_next;
  slam_file_ = slam_next;
  return n;
}

Dataset Dataset::open(const fs::path& dir) {
  Dataset d;
  d.dir_ = dir;
  d.read_map_side();
  const fs::path sensor = dir / "sensor";
  d.frames_ =
      guarded(sensor / "frames.csv", [&] { return read_frames(sensor / "frames.csv", sensor); });
  d.slam_ = read_tum(sensor / "slam.txt");
  if (d.slam_.size() != d.frames_.size())
    throw DatasetError(sensor / "slam.txt", "has " + std::to_string(d.slam_.size()) +
                                                " poses for " + std::to_string(d.frames_.size()) +
                                                " frames");
  for (std::size_t k = 0; k < d.frames_.size(); ++k) {
    if (std::abs(d.slam_[k].t_s - d.frames_[k].t_s) > 1e-3)
      throw DatasetError(sensor / "slam.txt", "pose " + std::to_string(k) +
                                                  " is not at its frame's time (frames.csv line " +
                                                  std::to_string(d.frames_[k].csv_line) + ")");
  }
  return d;
}

PointCloud Dataset::load_scan(std::size_t frame) const {
  const Frame& f = frames_.at(frame);
  if (f.scan.empty())
    throw DatasetError(dir_ / "sensor/frames.csv",
                       "line " + std::to_string(f.csv_line) + " names no scan");
  if (!file_exists(f.scan))
    throw DatasetError(
        f.scan, "file not found (named on frames.csv line " + std::to_string(f.csv_line) + ")");
  return read_pcd(f.scan);
}

cv::Mat Dataset::load_image(std::size_t frame) const {
  const Frame& f = frames_.at(frame);
  if (f.image.empty()) return cv::Mat();
  if (!file_exists(f.image))
    throw DatasetError(
        f.image, "file not found (named on frames.csv line " + std::to_string(f.csv_line) + ")");
  if (!calibration_.camera) return read_image(f.image, cv::IMREAD_COLOR);
  const cv::Size size(calibration_.camera->width_px, calibration_.camera->height_px);
  return guarded(f.image, [&] {
    return read_image_of_size(f.image, cv::IMREAD_COLOR, size, "calibration.yaml's camera");
  });
}

SensorFrame Dataset::load_frame(std::size_t frame, bool with_image) const {
  const Frame& f = frames_.at(frame);
  SensorFrame s;
  s.index = f.index;
  s.t_s = f.t_s;
  // The scan and the image side by side where there are threads (TBB; an exception in either
  // reaches the caller).
  tbb::parallel_invoke(
      [&] {
        if (!f.scan.empty()) s.scan = load_scan(frame);
      },
      [&] {
        if (with_image) s.image = load_image(frame);
      });
  s.slam = slam_.at(frame);
  s.name = (f.scan.empty() ? f.image : f.scan).stem().string();
  return s;
}

}  // namespace localizer
