#pragma once
// Range + semantic scan-line descriptors (paper §III-A): N lines at alpha = 360/N degrees,
// each marched through a 2D obstacle grid until the first obstacle or the maximum range.
// The same function describes aerial-map pixels and the UGV's local obstacle grid.
//
// Grid conventions: CV_8U, row 0 is the north edge, columns grow east. Continuous pixel
// coordinates (x = column, y = row) have pixel centres at +0.5. Line i points at
// i * 360/N degrees counter-clockwise from +x (east), i.e. its row coordinate decreases
// for positive sin. Cells outside the grid are free: a line leaving the grid is invalid.

#include <array>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace localizer {

// The descriptor settings. The grid's metres per cell are not a setting: they belong to the
// grid being described (the map's MapGrid::resolution_m, the scan grid rasterised at the same),
// and are passed with it. A new field must also be hashed by map_descriptors_key (descriptor.cpp
// counts the fields and fails to compile until it is).
struct DescriptorConfig {
  int num_lines = 60;            // N, 1..kDescriptorStride
  double max_range_m = 40.0;     // march stops here: no obstacle -> kInvalidRange
  double range_quantum_m = 0.2;  // one uint8 range unit (the scorer reads it from the descriptors)
  bool IsValid(std::string* why) const;
};

inline constexpr int kDescriptorStride = 64;        // lines padded to 64 bytes
inline constexpr std::uint8_t kInvalidRange = 255;  // no obstacle within max range
inline constexpr std::uint8_t kInvalidLabel =
    255;  // no obstacle, or no label (outside the camera view)
inline constexpr std::uint8_t kMaxValidRange = 254;  // quantised ranges are capped here

// One descriptor. range[i] = round(distance_m / range_quantum_m) (capped at kMaxValidRange)
// to the point where line i enters the first obstacle cell, or kInvalidRange; label[i] is that
// cell's class or kInvalidLabel. Entries num_lines..63 are padding that no scorer reads;
// compute_descriptor sets them to range 0 / kInvalidLabel (never matches a map's padding).
// passed[i]: where line i entered the first obstacle it passed through because that obstacle is
// not visible from so close (see visible_from_m below), or kInvalidRange; scorers read it on
// the map side only.
struct Descriptor {
  std::array<std::uint8_t, kDescriptorStride> range{};
  std::array<std::uint8_t, kDescriptorStride> label{};
  std::array<std::uint8_t, kDescriptorStride> passed{};
  int num_lines = 0;
  double range_quantum_m = DescriptorConfig{}.range_quantum_m;  // metres per range unit
};

// obstacles: CV_8U, non-zero = obstacle. labels: CV_8U class per cell (kInvalidLabel where
// unknown), same size, or empty (all labels invalid). center_px must lie inside the grid.
// visible_from_m: CV_32F, same size, or empty (every obstacle blocks from any distance): an
// obstacle cell only stops a line that enters it at least this far (metres, rounded up to the
// range quantum) from the centre; closer, the line passes through it. It models what a sensor
// cannot see from near, such as a tree crown above a LiDAR's field of view.
// resolution_m: the grid's metres per cell, > 0 and at least max_range_m / 10000.
// Throws ugvreg::ConfigError on an invalid config or resolution (callers that took the config
// from a user validate it first: LocalizerConfig::IsValid), std::runtime_error on wrong
// types/sizes, a negative or non-finite visibility distance, or a bad centre.
Descriptor compute_descriptor(const cv::Mat& obstacles, const cv::Mat& labels,
                              cv::Point2d center_px, double resolution_m,
                              const DescriptorConfig& config,
                              const cv::Mat& visible_from_m = cv::Mat());

// Descriptors of all pixels where `traversable` is non-zero, in row-major order; each pixel is
// described from its centre (identical to compute_descriptor at pixel + (0.5, 0.5)).
// range/label (and passed, with a visibility grid) hold pixels.size() * kDescriptorStride bytes;
// padding is kInvalidRange/kInvalidLabel.
// passed holds, per line, the quantised distance at which the line entered the first obstacle
// it passed through (one not visible from that close), or kInvalidRange; it is filled only when
// a visibility grid is given and is empty otherwise. The scorer lets a UGV range match either
// the range or the passed range: under a crown there may be nothing (the LiDAR sees what lies
// behind) or something standing under it (a trunk, a parked car) near the crown's edge.
struct MapDescriptors {
  std::vector<cv::Point> pixels;  // (x = column, y = row)
  std::vector<std::uint8_t> range, label, passed;
  int num_lines = 0;
  double range_quantum_m = DescriptorConfig{}.range_quantum_m;  // metres per range unit
  std::size_t size() const { return pixels.size(); }
  const std::uint8_t* range_of(std::size_t p) const { return range.data() + p * kDescriptorStride; }
  const std::uint8_t* label_of(std::size_t p) const { return label.data() + p * kDescriptorStride; }
  const std::uint8_t* passed_of(std::size_t p) const {
    return passed.data() + p * kDescriptorStride;
  }
};

// Parallel over pixels (TBB); the output does not depend on the thread count.
MapDescriptors compute_map_descriptors(const cv::Mat& obstacles, const cv::Mat& labels,
                                       const cv::Mat& traversable, double resolution_m,
                                       const DescriptorConfig& config,
                                       const cv::Mat& visible_from_m = cv::Mat());

// The descriptor cache's key: a hash (FNV-1a, 64 bits) of every input of
// compute_map_descriptors, with the same arguments: the grids' sizes, types and pixels, the
// resolution and every DescriptorConfig field. Equal keys: the same descriptors.
std::uint64_t map_descriptors_key(const cv::Mat& obstacles, const cv::Mat& labels,
                                  const cv::Mat& traversable, double resolution_m,
                                  const DescriptorConfig& config,
                                  const cv::Mat& visible_from_m = cv::Mat());

// The map descriptors as a file (the localizer's descriptor cache): a magic, the sizes, the
// arrays as they are in memory (this machine's byte order) and a checksum. read returns nullopt
// for a missing, truncated, padded, foreign or corrupt file (sizes that do not add up to the
// file's size are rejected before anything is allocated; a flipped bit fails the checksum);
// write is atomic (rename) and returns false when it cannot write, leaving no file behind.
// The reader does not know the map: the caller checks the pixels against it (pipeline.cpp).
// The file does not hold range_quantum_m: read sets the default, the caller (who found the file
// by map_descriptors_key, which covers the quantum) sets the one it was computed with.
std::optional<MapDescriptors> read_map_descriptors(const std::filesystem::path& file);
bool write_map_descriptors(const std::filesystem::path& file, const MapDescriptors& descriptors);

}  // namespace localizer
