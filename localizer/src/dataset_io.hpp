#pragma once
// What the dataset's readers share (dataset_io.cpp): the limits of docs/DATASET.md, files opened
// with DatasetError instead of filesystem_error, whole-token number parsing, and YAML read
// strictly (repeated keys refused, every value checked). Internal to the localizer.
//   dataset.cpp          Dataset (the folder, live growth), calibration.yaml
//   dataset_pcd.cpp      PCD scans (ascii, binary, binary_compressed)
//   dataset_aerial.cpp   the aerial map: map.yaml, the orthophoto, the DEM GeoTIFF; images
//   dataset_tum.cpp      frames.csv and TUM trajectories

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "localizer/dataset.hpp"

namespace localizer::dataset_io {
namespace fs = std::filesystem;

// --- Limits (docs/DATASET.md, "Limits") ----------------------------------------------------
constexpr std::uintmax_t kMaxYamlBytes = 1u << 20;    // map.yaml, calibration.yaml
constexpr std::size_t kMaxPcdHeaderBytes = 1u << 20;  // a PCD's header, up to its DATA line
constexpr double kMaxPointCoordinate_m = 1e6;         // |x|, |y|, |z| of a LiDAR-frame point
constexpr double kMaxTranslation_m = 10.0;            // |translation| of a sensor mount
constexpr double kMinLidarHeight_m = -1.0, kMaxLidarHeight_m = 5.0;  // T_base_lidar z
constexpr double kQuaternionTolerance = 1e-3;                        // | |q| - 1 |
constexpr int kMaxImageSide_px = 10000;                              // camera width/height
constexpr double kMaxFocal_px = 1e5;
constexpr double kPrincipalPointMargin =
    0.25;  // cx/cy may lie this fraction of the size outside the image
constexpr double kMinRotationHz = 1.0, kMaxRotationHz = 50.0;
constexpr double kMinResolution_m = 0.01, kMaxResolution_m = 10.0;
constexpr int kMaxMapSide_px = 20000;
constexpr float kDemNoData = -9999.0f;       // NoData without a GDAL_NODATA tag (besides NaN)
constexpr double kMaxDemHeight_m = 10000.0;  // |height| of a DEM pixel with data
constexpr std::uint64_t kMaxU32 = std::numeric_limits<std::uint32_t>::max();

// --- Files ---------------------------------------------------------------------------------
// The size of a regular file; DatasetError if it is missing or not a regular file. Never
// throws filesystem_error.
std::uintmax_t regular_file_size(const fs::path& file);
std::ifstream open_input(const fs::path& file, std::uintmax_t* size = nullptr);
bool file_exists(const fs::path& file);

// Runs a reader, turning what the standard library throws on an exhausted or oversized
// allocation into DatasetError: sizes are checked against the file's size before allocating,
// so this is a last line of defence, never the expected path.
template <typename Read>
auto guarded(const fs::path& file, Read read) {
  try {
    return read();
  } catch (const DatasetError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw DatasetError(file, "too large to load (out of memory)");
  } catch (const std::length_error&) {
    throw DatasetError(file, "too large to load (size out of range)");
  } catch (const cv::Exception& e) {
    throw DatasetError(file, std::string("cannot be decoded (") + e.err + ")");
  } catch (const YAML::Exception& e) {
    throw DatasetError(file, std::string("malformed YAML: ") + e.what());
  }
}

std::string line_at(std::size_t number);  // "line N: "

// --- Numbers -------------------------------------------------------------------------------
std::vector<std::string_view> split_whitespace(std::string_view line);
std::string_view trim(std::string_view s);  // spaces, tabs and '\r' at either end
// The whole token as a number (nan and inf spelled out are numbers; "1.5x" is not).
bool parse_double(std::string_view s, double& v);
bool parse_u64(std::string_view s, std::uint64_t& v, std::uint64_t max);
std::string quote_text(std::string_view s);  // for errors: quoted, at most 40 printable chars
bool mul_overflows(std::uint64_t a, std::uint64_t b, std::uint64_t& product);
std::string num(double v);

// --- YAML ----------------------------------------------------------------------------------
// A YAML mapping of at most kMaxYamlBytes in which no key appears twice.
YAML::Node load_yaml(const fs::path& file);
YAML::Node yaml_child(const YAML::Node& node, const std::string& key, const fs::path& file);
template <typename T>
T yaml_get(const YAML::Node& node, const std::string& key, const fs::path& file) {
  const YAML::Node v = yaml_child(node, key, file);
  if (!v) throw DatasetError(file, "missing key '" + key + "'");
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    throw DatasetError(file, "key '" + key + "' has the wrong type");
  }
}
YAML::Node yaml_map(const YAML::Node& node, const std::string& key, const fs::path& file);
void check_format(const YAML::Node& n, const std::string& expected, const fs::path& file);
double finite(double v, const std::string& what, const fs::path& file);
double in_range(double v, double lo, double hi, const std::string& what, const fs::path& file);
// {translation_m: [x, y, z], rotation_xyzw: [...]}: a sensor mount near the base.
Eigen::Isometry3d read_transform(const YAML::Node& node, const std::string& key,
                                 const fs::path& file);

// --- the aerial map's rasters (dataset_aerial.cpp) -------------------------------------------
// Reads an image that must have `size`, refusing one whose header says otherwise before it is
// decoded (a small file may claim a huge raster).
cv::Mat read_image_of_size(const fs::path& file, int imread_flags, const cv::Size& size,
                           const std::string& whose);
// The DEM: single-channel float32 of the map's size. NoData (NaN, -9999, the GDAL_NODATA tag's
// value) becomes NaN; any other value must be a finite height within +-kMaxDemHeight_m.
cv::Mat read_dem(const fs::path& file, const MapGrid& grid);

// --- frames.csv and TUM (dataset_tum.cpp) -----------------------------------------------------
// One non-empty data row of frames.csv, line `number`; `previous` is the row before it (nullptr
// for the first).
Frame parse_frame_row(const std::string& line, std::size_t number, const fs::path& csv,
                      const fs::path& sensor_dir, const Frame* previous);
bool is_frames_header(const std::string& line);
std::vector<Frame> read_frames(const fs::path& csv, const fs::path& sensor_dir);
// One line of a TUM file, line `number`: a pose, or nothing for an empty or comment line.
// `previous` is the pose before it (nullptr for the first).
std::optional<StampedPose> parse_tum_line(const std::string& line, std::size_t number,
                                          const fs::path& file, const StampedPose* previous);

}  // namespace localizer::dataset_io
