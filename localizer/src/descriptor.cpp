// Scan-line descriptors (paper §III-A). Each line is traced once with an exact cell traversal
// (Amanatides & Woo) from a start position inside its cell; the resulting list of cell offsets
// only depends on that sub-cell position and the angle, so all map pixels (described from their
// centres) share one list per line. Marching is then a walk over precomputed offsets in a grid
// padded with an "outside" sentinel, so the inner loop has no bounds checks.
#include "localizer/descriptor.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "localizer/rng.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/field_count.hpp"

namespace localizer {

bool DescriptorConfig::IsValid(std::string* why) const {
  auto fail = [why](const char* msg) {
    if (why != nullptr) *why = msg;
    return false;
  };
  if (num_lines < 1 || num_lines > kDescriptorStride) return fail("num_lines must be in 1..64");
  if (!(max_range_m > 0.0) || !std::isfinite(max_range_m)) return fail("max_range_m must be > 0");
  if (!(range_quantum_m > 0.0) || !std::isfinite(range_quantum_m))
    return fail("range_quantum_m must be > 0");
  return true;
}

namespace {

// Padded grid cells: kFree, kOutside, or 1 + the quantised range from which the obstacle
// blocks a line (1 = from anywhere).
constexpr std::uint8_t kFree = 0, kOutside = 255;
constexpr int kMaxVisibleFromQ = 253;

// One cell visited by a line, relative to the start cell.
struct LineStep {
  std::ptrdiff_t offset = 0;  // dr * padded_stride + dc
  int dc = 0, dr = 0;
  std::uint8_t range_q = 0;  // quantised distance at which the line enters this cell
};

std::uint8_t quantise(double distance_m, double quantum_m) {
  const double q = std::round(distance_m / quantum_m);
  return static_cast<std::uint8_t>(std::min(q, static_cast<double>(kMaxValidRange)));
}

// Amanatides-Woo traversal from (fx, fy) in [0,1)^2 of cell (0,0) along angle `angle_rad`
// (counter-clockwise from +x, row axis pointing south), every cell entered at t <= max_t (px).
std::vector<LineStep> trace_line(double fx, double fy, double angle_rad, double max_t,
                                 double resolution_m, const DescriptorConfig& config) {
  const double dx = std::cos(angle_rad), dy = -std::sin(angle_rad);
  const double inf = std::numeric_limits<double>::infinity();
  const int step_c = dx > 0.0 ? 1 : -1, step_r = dy > 0.0 ? 1 : -1;
  const double delta_x = dx != 0.0 ? 1.0 / std::abs(dx) : inf;
  const double delta_y = dy != 0.0 ? 1.0 / std::abs(dy) : inf;
  double next_x = dx > 0.0 ? (1.0 - fx) / dx : (dx < 0.0 ? fx / -dx : inf);
  double next_y = dy > 0.0 ? (1.0 - fy) / dy : (dy < 0.0 ? fy / -dy : inf);
  std::vector<LineStep> steps{LineStep{}};
  int c = 0, r = 0;
  for (;;) {
    double t = 0.0;
    if (next_x < next_y) {
      t = next_x;
      c += step_c;
      next_x += delta_x;
    } else {
      t = next_y;
      r += step_r;
      next_y += delta_y;
    }
    if (t > max_t) break;
    LineStep s;
    s.dc = c;
    s.dr = r;
    s.range_q = quantise(t * resolution_m, config.range_quantum_m);
    steps.push_back(s);
  }
  return steps;
}

// The obstacle grid in the padded encoding above, surrounded by `border` cells of kOutside.
cv::Mat pad_grid(const cv::Mat& obstacles, const cv::Mat& visible_from_m, int border,
                 double quantum_m) {
  cv::Mat padded(obstacles.rows + 2 * border, obstacles.cols + 2 * border, CV_8U,
                 cv::Scalar(kOutside));
  for (int r = 0; r < obstacles.rows; ++r) {
    const std::uint8_t* src = obstacles.ptr<std::uint8_t>(r);
    const float* from = visible_from_m.empty() ? nullptr : visible_from_m.ptr<float>(r);
    std::uint8_t* dst = padded.ptr<std::uint8_t>(r + border) + border;
    for (int c = 0; c < obstacles.cols; ++c) {
      const double q = from == nullptr ? 0.0 : std::ceil(from[c] / quantum_m);
      dst[c] = src[c] == 0 ? kFree
                           : static_cast<std::uint8_t>(1 + std::min<double>(q, kMaxVisibleFromQ));
    }
  }
  return padded;
}

// Everything needed to describe many positions that share the same sub-cell start.
struct Tracer {
  const cv::Mat& labels;
  cv::Mat padded;
  int border = 0;
  std::vector<std::vector<LineStep>> lines;

  Tracer(const cv::Mat& obstacles, const cv::Mat& labels_in, const cv::Mat& visible_from_m,
         double fx, double fy, double resolution_m, const DescriptorConfig& config)
      : labels(labels_in) {
    const double max_t = config.max_range_m / resolution_m;
    border = static_cast<int>(std::ceil(max_t)) + 2;
    padded = pad_grid(obstacles, visible_from_m, border, config.range_quantum_m);
    const auto stride = static_cast<std::ptrdiff_t>(padded.step[0]);
    for (int i = 0; i < config.num_lines; ++i) {
      const double angle = kTwoPi * i / config.num_lines;
      lines.push_back(trace_line(fx, fy, angle, max_t, resolution_m, config));
      for (LineStep& s : lines.back()) s.offset = s.dr * stride + s.dc;
    }
  }

  // March every line from cell (c0, r0) (inside the grid); writes num_lines entries (passed:
  // where the line first passed through an obstacle, or nullptr).
  void describe(int c0, int r0, std::uint8_t* range, std::uint8_t* label,
                std::uint8_t* passed) const {
    const std::uint8_t* base = padded.ptr<std::uint8_t>(r0 + border) + border + c0;
    for (std::size_t i = 0; i < lines.size(); ++i) {
      range[i] = kInvalidRange;
      label[i] = kInvalidLabel;
      if (passed != nullptr) passed[i] = kInvalidRange;
      for (const LineStep& s : lines[i]) {
        const std::uint8_t v = base[s.offset];
        if (v == kFree) continue;
        if (v == kOutside)
          break;  // the line left the grid (it cannot come back: the grid is convex)
        if (s.range_q + 1 < v) {  // an obstacle not seen from this close
          if (passed != nullptr && passed[i] == kInvalidRange) passed[i] = s.range_q;
          continue;
        }
        range[i] = s.range_q;
        if (!labels.empty()) label[i] = labels.at<std::uint8_t>(r0 + s.dr, c0 + s.dc);
        break;
      }
    }
  }
};

void check_inputs(const cv::Mat& obstacles, const cv::Mat& labels, const cv::Mat& visible_from_m,
                  double resolution_m, const DescriptorConfig& config, const char* where) {
  ugvreg::validate(config, std::string(where) + ": DescriptorConfig");
  if (!(resolution_m > 0.0) || !std::isfinite(resolution_m) ||
      config.max_range_m / resolution_m > 1.0e4)
    throw ugvreg::ConfigError(std::string(where) +
                              ": resolution_m must be > 0 and max_range_m / resolution_m at most "
                              "10000 cells");
  if (obstacles.empty() || obstacles.type() != CV_8UC1)
    throw std::runtime_error(std::string(where) +
                             ": obstacle grid must be a non-empty CV_8UC1 image");
  if (!labels.empty() && (labels.type() != CV_8UC1 || labels.size() != obstacles.size()))
    throw std::runtime_error(std::string(where) +
                             ": label grid must be CV_8UC1 of the obstacle grid's size");
  if (visible_from_m.empty()) return;
  if (visible_from_m.type() != CV_32FC1 || visible_from_m.size() != obstacles.size())
    throw std::runtime_error(std::string(where) +
                             ": visibility grid must be CV_32FC1 of the obstacle grid's size");
  if (cv::checkRange(visible_from_m, true, nullptr, 0.0, std::numeric_limits<double>::max()) ==
      false)
    throw std::runtime_error(std::string(where) +
                             ": visibility grid holds a negative, infinite or NaN distance");
}

}  // namespace

Descriptor compute_descriptor(const cv::Mat& obstacles, const cv::Mat& labels,
                              cv::Point2d center_px, double resolution_m,
                              const DescriptorConfig& config, const cv::Mat& visible_from_m) {
  check_inputs(obstacles, labels, visible_from_m, resolution_m, config, "compute_descriptor");
  if (!(center_px.x >= 0.0 && center_px.x < obstacles.cols && center_px.y >= 0.0 &&
        center_px.y < obstacles.rows))
    throw std::runtime_error("compute_descriptor: centre lies outside the grid (or is NaN)");
  const double c0 = std::floor(center_px.x), r0 = std::floor(center_px.y);
  const Tracer tracer(obstacles, labels, visible_from_m, center_px.x - c0, center_px.y - r0,
                      resolution_m, config);
  Descriptor d;
  d.num_lines = config.num_lines;
  d.range_quantum_m = config.range_quantum_m;
  d.range.fill(0);  // padding: 0 never matches a map's padding kInvalidRange
  d.label.fill(kInvalidLabel);
  d.passed.fill(kInvalidRange);
  tracer.describe(static_cast<int>(c0), static_cast<int>(r0), d.range.data(), d.label.data(),
                  d.passed.data());
  return d;
}

MapDescriptors compute_map_descriptors(const cv::Mat& obstacles, const cv::Mat& labels,
                                       const cv::Mat& traversable, double resolution_m,
                                       const DescriptorConfig& config,
                                       const cv::Mat& visible_from_m) {
  check_inputs(obstacles, labels, visible_from_m, resolution_m, config, "compute_map_descriptors");
  if (traversable.type() != CV_8UC1 || traversable.size() != obstacles.size())
    throw std::runtime_error(
        "compute_map_descriptors: traversable mask must be CV_8UC1 of the obstacle grid's size");
  MapDescriptors out;
  out.num_lines = config.num_lines;
  out.range_quantum_m = config.range_quantum_m;
  for (int r = 0; r < traversable.rows; ++r) {
    const std::uint8_t* row = traversable.ptr<std::uint8_t>(r);
    for (int c = 0; c < traversable.cols; ++c)
      if (row[c] != 0) out.pixels.emplace_back(c, r);
  }
  out.range.assign(out.pixels.size() * kDescriptorStride, kInvalidRange);
  out.label.assign(out.pixels.size() * kDescriptorStride, kInvalidLabel);
  if (!visible_from_m.empty())
    out.passed.assign(out.pixels.size() * kDescriptorStride, kInvalidRange);
  const Tracer tracer(obstacles, labels, visible_from_m, 0.5, 0.5, resolution_m,
                      config);  // every pixel from its centre
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.pixels.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& block) {
                      for (std::size_t p = block.begin(); p != block.end(); ++p) {
                        const std::size_t at = p * kDescriptorStride;
                        tracer.describe(out.pixels[p].x, out.pixels[p].y, out.range.data() + at,
                                        out.label.data() + at,
                                        out.passed.empty() ? nullptr : out.passed.data() + at);
                      }
                    });
  return out;
}

// --- The descriptor cache's key -----------------------------------------------------------
namespace {

struct KeyHash {
  std::uint64_t h = 0xCBF29CE484222325ull;
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
  }
  template <typename T>
  void value(const T& v) {
    static_assert(std::is_arithmetic_v<T>, "hash plain numbers only (no padding bytes)");
    add(&v, sizeof v);
  }
  void mat(const cv::Mat& m) {
    if (m.empty()) return add("empty", 5);
    const cv::Mat c = m.isContinuous() ? m : m.clone();
    const int dims[3] = {c.rows, c.cols, c.type()};
    add(dims, sizeof dims);
    add(c.data, c.total() * c.elemSize());
  }
};

}  // namespace

std::uint64_t map_descriptors_key(const cv::Mat& obstacles, const cv::Mat& labels,
                                  const cv::Mat& traversable, double resolution_m,
                                  const DescriptorConfig& config, const cv::Mat& visible_from_m) {
  static_assert(ugvreg::field_count<DescriptorConfig>() == 3,
                "DescriptorConfig changed: hash every field below, then update this count");
  KeyHash h;
  h.add("UGVDESC4", 8);  // the key's own version: change it when what is hashed changes
  h.mat(obstacles);
  h.mat(labels);
  h.mat(traversable);
  h.mat(visible_from_m);
  h.value(resolution_m);
  h.value(config.num_lines);
  h.value(config.max_range_m);
  h.value(config.range_quantum_m);
  return h.h;
}

// --- The map descriptors' file (the localizer's cache) -----------------------------------
// Layout: magic "UGVDESC3", uint64 n, int32 num_lines, int32 has_passed, the pixels (n cv::Point),
// range, label (and passed) (n * 64 bytes each), then a uint64 FNV-1a checksum of all that.
namespace {
constexpr char kCacheMagic[8] = {'U', 'G', 'V', 'D', 'E', 'S', 'C', '3'};
constexpr std::uint64_t kHeaderBytes = 8 + 8 + 4 + 4;

struct Fnv1a {
  std::uint64_t h = 0xCBF29CE484222325ull;
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001B3ull;
  }
};
}  // namespace

std::optional<MapDescriptors> read_map_descriptors(const std::filesystem::path& file) {
  std::error_code ec;
  const std::uint64_t file_bytes = std::filesystem::file_size(file, ec);
  std::ifstream in(file, std::ios::binary);
  if (ec || !in || file_bytes < kHeaderBytes + 8) return std::nullopt;
  char magic[8];
  std::uint64_t n = 0;
  std::int32_t lines = 0, has_passed = 0;
  in.read(magic, 8).read(reinterpret_cast<char*>(&n), 8).read(reinterpret_cast<char*>(&lines), 4);
  in.read(reinterpret_cast<char*>(&has_passed), 4);
  if (!in || std::memcmp(magic, kCacheMagic, 8) != 0 || lines < 1 || lines > kDescriptorStride ||
      (has_passed != 0 && has_passed != 1))
    return std::nullopt;
  // The sizes must add up to the file's size exactly, before anything is allocated.
  const std::uint64_t per_pixel =
      sizeof(cv::Point) + kDescriptorStride * (2u + static_cast<std::uint64_t>(has_passed));
  if (n > (file_bytes - kHeaderBytes - 8) / per_pixel ||
      kHeaderBytes + n * per_pixel + 8 != file_bytes)
    return std::nullopt;
  MapDescriptors d;
  d.num_lines = lines;
  d.pixels.resize(n);
  d.range.resize(n * kDescriptorStride);
  d.label.resize(n * kDescriptorStride);
  if (has_passed != 0) d.passed.resize(n * kDescriptorStride);
  std::uint64_t checksum = 0;
  in.read(reinterpret_cast<char*>(d.pixels.data()),
          static_cast<std::streamsize>(n * sizeof(cv::Point)));
  in.read(reinterpret_cast<char*>(d.range.data()), static_cast<std::streamsize>(d.range.size()));
  in.read(reinterpret_cast<char*>(d.label.data()), static_cast<std::streamsize>(d.label.size()));
  in.read(reinterpret_cast<char*>(d.passed.data()), static_cast<std::streamsize>(d.passed.size()));
  in.read(reinterpret_cast<char*>(&checksum), 8);
  if (!in) return std::nullopt;
  Fnv1a h;
  h.add(magic, 8);
  h.add(&n, 8);
  h.add(&lines, 4);
  h.add(&has_passed, 4);
  h.add(d.pixels.data(), n * sizeof(cv::Point));
  h.add(d.range.data(), d.range.size());
  h.add(d.label.data(), d.label.size());
  h.add(d.passed.data(), d.passed.size());
  if (h.h != checksum) return std::nullopt;  // a flipped bit: recompute
  return d;
}

bool write_map_descriptors(const std::filesystem::path& file, const MapDescriptors& d) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  const fs::path tmp = file.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) return false;
    const std::uint64_t n = d.pixels.size();
    const std::int32_t lines = d.num_lines, has_passed = d.passed.empty() ? 0 : 1;
    Fnv1a h;
    auto put = [&out, &h](const void* data, std::size_t bytes) {
      out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
      h.add(data, bytes);
    };
    put(kCacheMagic, 8);
    put(&n, 8);
    put(&lines, 4);
    put(&has_passed, 4);
    put(d.pixels.data(), n * sizeof(cv::Point));
    put(d.range.data(), d.range.size());
    put(d.label.data(), d.label.size());
    put(d.passed.data(), d.passed.size());
    out.write(reinterpret_cast<const char*>(&h.h), 8);
    if (!out) {
      out.close();
      fs::remove(tmp, ec);
      return false;
    }
  }
  fs::rename(tmp, file, ec);
  if (ec) fs::remove(tmp, ec);
  return !ec;
}

}  // namespace localizer
