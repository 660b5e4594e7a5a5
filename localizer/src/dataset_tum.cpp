// frames.csv (index,t_s,scan,image) and TUM trajectories (t x y z qx qy qz qw), read line by line
// with each line's problem named (docs/DATASET.md).
#include <cmath>
#include <iomanip>

#include "dataset_io.hpp"

namespace localizer {

namespace dataset_io {

Frame parse_frame_row(const std::string& line, std::size_t number, const fs::path& csv,
                      const fs::path& sensor_dir, const Frame* previous) {
  const std::string at = line_at(number);
  std::vector<std::string_view> cols;
  for (std::size_t pos = 0;;) {
    const std::size_t comma = line.find(',', pos);
    cols.push_back(std::string_view(line).substr(
        pos, comma == std::string::npos ? std::string::npos : comma - pos));
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  if (cols.size() != 4)
    throw DatasetError(csv, at + "expected 4 columns 'index,t_s,scan,image', found " +
                                std::to_string(cols.size()));
  Frame f;
  std::uint64_t index = 0;
  if (!parse_u64(trim(cols[0]), index, static_cast<std::uint64_t>(std::numeric_limits<int>::max())))
    throw DatasetError(csv,
                       at + "index " + quote_text(cols[0]) + " is not a whole number in 0..2^31-1");
  f.index = static_cast<int>(index);
  if (!parse_double(trim(cols[1]), f.t_s))
    throw DatasetError(csv, at + "t_s " + quote_text(cols[1]) + " is not a number");
  if (!std::isfinite(f.t_s)) throw DatasetError(csv, at + "t_s is not finite");
  if (previous != nullptr && !(f.index > previous->index))
    throw DatasetError(csv, at + "index " + std::to_string(f.index) +
                                " does not increase (previous " + std::to_string(previous->index) +
                                ")");
  if (previous != nullptr && !(f.t_s > previous->t_s))
    throw DatasetError(
        csv, at + "t_s " + num(f.t_s) + " does not increase (previous " + num(previous->t_s) + ")");
  // An empty scan or image cell: no scan (a LiDAR blackout) or no image this frame.
  const std::string_view scan = trim(cols[2]), image = trim(cols[3]);
  for (const std::string_view p : {scan, image}) {
    if (!p.empty() && fs::path(p).is_absolute())
      throw DatasetError(csv, at + "path " + quote_text(p) + " must be relative to sensor/");
  }
  if (!scan.empty()) f.scan = sensor_dir / fs::path(std::string(scan));
  if (!image.empty()) f.image = sensor_dir / fs::path(std::string(image));
  f.csv_line = number;
  return f;
}

bool is_frames_header(const std::string& line) {
  return line.rfind("index,t_s,scan,image", 0) == 0;
}

std::vector<Frame> read_frames(const fs::path& csv, const fs::path& sensor_dir) {
  std::ifstream in = open_input(csv);
  std::string line;
  if (!std::getline(in, line) || !is_frames_header(line))
    throw DatasetError(csv, "first line must be the header 'index,t_s,scan,image'");
  std::vector<Frame> frames;
  for (std::size_t number = 2; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    frames.push_back(
        parse_frame_row(line, number, csv, sensor_dir, frames.empty() ? nullptr : &frames.back()));
  }
  if (frames.empty()) throw DatasetError(csv, "no frames");
  return frames;
}

std::optional<StampedPose> parse_tum_line(const std::string& line, std::size_t number,
                                          const fs::path& file, const StampedPose* previous) {
  const std::vector<std::string_view> t = split_whitespace(line);
  if (t.empty() || t[0].front() == '#') return std::nullopt;
  const std::string at = line_at(number);
  if (t.size() != 8)
    throw DatasetError(
        file, at + "expected 8 values 't x y z qx qy qz qw', found " + std::to_string(t.size()));
  double v[8];
  for (std::size_t k = 0; k < 8; ++k) {
    if (!parse_double(t[k], v[k]) || !std::isfinite(v[k]))
      throw DatasetError(
          file, at + quote_text(t[k]) + " is not a finite number (expected 't x y z qx qy qz qw')");
  }
  const Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
  if (!(std::abs(q.norm() - 1.0) < kQuaternionTolerance))
    throw DatasetError(file, at + "quaternion is not unit length");
  if (previous != nullptr && !(v[0] > previous->t_s))
    throw DatasetError(
        file, at + "timestamps must increase (" + num(v[0]) + " after " + num(previous->t_s) + ")");
  StampedPose p;
  p.t_s = v[0];
  p.T.linear() = q.normalized().toRotationMatrix();
  p.T.translation() << v[1], v[2], v[3];
  return p;
}

}  // namespace dataset_io

using namespace dataset_io;

std::vector<StampedPose> read_tum(const fs::path& file) {
  return guarded(file, [&] {
    std::ifstream in = open_input(file);
    std::vector<StampedPose> poses;
    std::string line;
    for (std::size_t number = 1; std::getline(in, line); ++number) {
      if (std::optional<StampedPose> p =
              parse_tum_line(line, number, file, poses.empty() ? nullptr : &poses.back()))
        poses.push_back(*p);
    }
    return poses;
  });
}

void write_tum(const fs::path& file, const std::vector<StampedPose>& poses) {
  std::ofstream out(file);
  if (!out) throw DatasetError(file, "cannot be written");
  out << "# t x y z qx qy qz qw\n" << std::fixed;
  for (const StampedPose& p : poses) {
    const Eigen::Quaterniond q(p.T.linear());
    const Eigen::Vector3d& t = p.T.translation();
    out << std::setprecision(6) << p.t_s << ' ' << std::setprecision(4) << t.x() << ' ' << t.y()
        << ' ' << t.z() << ' ' << std::setprecision(7) << q.x() << ' ' << q.y() << ' ' << q.z()
        << ' ' << q.w() << '\n';
  }
  if (!out) throw DatasetError(file, "write failed");
}

}  // namespace localizer
