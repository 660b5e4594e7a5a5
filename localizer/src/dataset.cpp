#include "localizer/dataset.hpp"

#include <lzf.h>
#include <sys/stat.h>
#include <tbb/parallel_invoke.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <new>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string_view>
#include <system_error>

namespace localizer {
namespace fs = std::filesystem;

DatasetError::DatasetError(const fs::path& file, const std::string& problem)
    : std::runtime_error(file.string() + ": " + problem) {}

namespace {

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

// --- Files -------------------------------------------------------------------------------
// The size of a regular file; DatasetError if it is missing or not a regular file. Never
// throws filesystem_error.
std::uintmax_t regular_file_size(const fs::path& file) {
  std::error_code ec;
  const fs::file_status status = fs::status(file, ec);
  if (!fs::exists(status)) throw DatasetError(file, "file not found");
  if (!fs::is_regular_file(status)) throw DatasetError(file, "is not a regular file");
  const std::uintmax_t size = fs::file_size(file, ec);
  if (ec) throw DatasetError(file, "cannot be read (" + ec.message() + ")");
  return size;
}

std::ifstream open_input(const fs::path& file, std::uintmax_t* size = nullptr) {
  const std::uintmax_t n = regular_file_size(file);
  if (size != nullptr) *size = n;
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DatasetError(file, "cannot be opened");
  return in;
}

bool file_exists(const fs::path& file) {
  std::error_code ec;
  return fs::exists(file, ec);
}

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

std::string line_at(std::size_t number) { return "line " + std::to_string(number) + ": "; }

// --- Numbers -----------------------------------------------------------------------------
std::vector<std::string_view> split_whitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    const std::size_t start = i;
    while (i < line.size() && !(line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r'))
    s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// The whole token as a number (nan and inf spelled out are numbers; "1.5x" is not).
bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

bool parse_u64(std::string_view s, std::uint64_t& v, std::uint64_t max) {
  if (s.empty()) return false;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size() && v <= max;
}

std::string quote_text(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 40))
    out += (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) ? '?' : c;
  return out + (s.size() > 40 ? "...'" : "'");
}

bool mul_overflows(std::uint64_t a, std::uint64_t b, std::uint64_t& product) {
  return __builtin_mul_overflow(a, b, &product);
}

// --- YAML --------------------------------------------------------------------------------
// yaml-cpp keeps both entries of a repeated key and its lookups return the first: a file that
// says a thing twice is an error instead (`where` is the path of keys to `node`). Aliases make
// the document a graph (`a: &x [*x]` contains itself; nested aliases multiply): the walk is
// bounded in depth and in nodes, far beyond what a dataset file holds.
constexpr int kMaxYamlDepth = 64;
constexpr int kMaxYamlNodes = 100000;

void reject_duplicate_keys(const YAML::Node& node, const std::string& where, const fs::path& file,
                           int depth, int& visited) {
  if (depth > kMaxYamlDepth || ++visited > kMaxYamlNodes)
    throw DatasetError(file, "nested too deeply or repeated through aliases (more than " +
                                 std::to_string(kMaxYamlDepth) + " levels or " +
                                 std::to_string(kMaxYamlNodes) + " nodes)");
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      reject_duplicate_keys(node[i], where + "[" + std::to_string(i) + "]", file, depth + 1,
                            visited);
    return;
  }
  if (!node.IsMap()) return;
  std::vector<std::string> seen;
  for (const auto& entry : node) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string("?");
    const std::string path = where.empty() ? key : where + "." + key;
    if (std::find(seen.begin(), seen.end(), key) != seen.end())
      throw DatasetError(file, "key '" + path + "' appears twice");
    seen.push_back(key);
    reject_duplicate_keys(entry.second, path, file, depth + 1, visited);
  }
}

YAML::Node load_yaml(const fs::path& file) {
  const std::uintmax_t size = regular_file_size(file);
  if (size > kMaxYamlBytes)
    throw DatasetError(file, "is " + std::to_string(size) +
                                 " bytes; a dataset YAML file may have at most " +
                                 std::to_string(kMaxYamlBytes));
  YAML::Node n;
  try {
    n = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw DatasetError(file, std::string("malformed YAML: ") + e.what());
  }
  if (!n.IsMap()) throw DatasetError(file, "is not a YAML mapping of keys to values");
  int visited = 0;
  reject_duplicate_keys(n, "", file, 0, visited);
  return n;
}

YAML::Node yaml_child(const YAML::Node& node, const std::string& key, const fs::path& file) {
  try {
    return node[key];
  } catch (const YAML::Exception&) {
    throw DatasetError(file, "'" + key + "' is looked up in something that is not a mapping");
  }
}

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

YAML::Node yaml_map(const YAML::Node& node, const std::string& key, const fs::path& file) {
  const YAML::Node v = yaml_child(node, key, file);
  if (!v) throw DatasetError(file, "missing key '" + key + "'");
  if (!v.IsMap()) throw DatasetError(file, "'" + key + "' must be a mapping ({key: value, ...})");
  return v;
}

void check_format(const YAML::Node& n, const std::string& expected, const fs::path& file) {
  const std::string format = yaml_get<std::string>(n, "format", file);
  if (format != expected)
    throw DatasetError(file, "format is " + quote_text(format) + ", expected '" + expected + "'");
}

double finite(double v, const std::string& what, const fs::path& file) {
  if (!std::isfinite(v)) throw DatasetError(file, what + " is not finite");
  return v;
}

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

double in_range(double v, double lo, double hi, const std::string& what, const fs::path& file) {
  if (!(v >= lo && v <= hi))
    throw DatasetError(file, what + " = " + num(v) + " is outside the plausible range [" + num(lo) +
                                 ", " + num(hi) + "]");
  return v;
}

Eigen::Isometry3d read_transform(const YAML::Node& node, const std::string& key,
                                 const fs::path& file) {
  const YAML::Node t = yaml_map(node, key, file);
  const auto xyz = yaml_get<std::vector<double>>(t, "translation_m", file);
  const auto q = yaml_get<std::vector<double>>(t, "rotation_xyzw", file);
  if (xyz.size() != 3 || q.size() != 4)
    throw DatasetError(file, key + " needs 3 translation and 4 quaternion values");
  for (double v : xyz) finite(v, key + ".translation_m", file);
  const Eigen::Vector3d translation(xyz[0], xyz[1], xyz[2]);
  if (!(translation.norm() < kMaxTranslation_m))
    throw DatasetError(file, key + ".translation_m is " + num(translation.norm()) +
                                 " m from the base; a mount is within " + num(kMaxTranslation_m) +
                                 " m");
  const Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  if (!(std::abs(quat.norm() - 1.0) < kQuaternionTolerance))
    throw DatasetError(file,
                       key + " quaternion is not unit length (|q| = " + num(quat.norm()) + ")");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = translation;
  return T;
}

// --- PCD ---------------------------------------------------------------------------------
struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  std::uint64_t count = 1;
  std::uint64_t offset = 0;  // bytes into a point of DATA binary
  std::uint64_t bytes() const { return static_cast<std::uint64_t>(size) * count; }
};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data;
  std::uint64_t point_bytes = 0;       // one point of DATA binary, all fields
  std::uint64_t values_per_point = 0;  // one line of DATA ascii: the sum of the COUNTs
  std::uint64_t header_bytes = 0;      // where the data starts
  std::size_t header_lines = 0;        // lines up to and including DATA
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
  std::size_t index(const std::string& name) const {
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (fields[i].name == name) return i;
    }
    return npos;
  }
};

PcdHeader parse_pcd_header(std::istream& in, std::uint64_t file_size, const fs::path& file) {
  // Read in small pieces up to the DATA line (at most kMaxPcdHeaderBytes): never the data.
  const std::size_t limit =
      static_cast<std::size_t>(std::min<std::uint64_t>(file_size, kMaxPcdHeaderBytes));
  std::string text;
  auto read_more = [&] {
    if (text.size() >= limit) return false;
    const std::size_t old = text.size(), n = std::min<std::size_t>(4096, limit - old);
    text.resize(old + n);
    in.read(text.data() + old, static_cast<std::streamsize>(n));
    if (static_cast<std::size_t>(in.gcount()) != n) throw DatasetError(file, "read failed");
    return true;
  };
  const std::string no_data =
      "not a PCD file (no DATA line" +
      (file_size > limit ? " in the first " + std::to_string(kMaxPcdHeaderBytes) + " bytes)"
                         : std::string(")"));

  PcdHeader h;
  std::vector<std::string> sizes, types, counts;
  bool have_points = false, have_width = false, have_fields = false;
  std::vector<std::string> seen;
  std::size_t pos = 0, line_number = 0;
  while (h.data.empty()) {
    std::size_t end = text.find('\n', pos);
    while (end == std::string::npos && read_more()) end = text.find('\n', pos);
    if (end == std::string::npos) {
      if (text.size() != file_size || pos >= text.size()) throw DatasetError(file, no_data);
      end = text.size();  // the last line of a file that ends without a newline
    }
    const std::size_t next = std::min(end + 1, text.size());
    const std::string_view line(text.data() + pos, end - pos);
    pos = next;
    ++line_number;
    const std::vector<std::string_view> t = split_whitespace(line);
    if (t.empty() || t[0].front() == '#') continue;
    const std::string key(t[0]);
    const std::string where = "PCD header line " + std::to_string(line_number) + " (" + key + "): ";
    for (const std::string& s : seen) {
      if (s == key) throw DatasetError(file, where + "appears twice");
    }
    seen.push_back(key);
    auto one_number = [&](std::uint64_t max) {
      std::uint64_t v = 0;
      if (t.size() != 2 || !parse_u64(t[1], v, max))
        throw DatasetError(file, where + "expected one whole number in 0.." + std::to_string(max));
      return v;
    };
    if (key == "VERSION") {
      if (t.size() != 2) throw DatasetError(file, where + "expected one value");
    } else if (key == "FIELDS") {
      if (t.size() < 2) throw DatasetError(file, where + "no fields");
      for (std::size_t i = 1; i < t.size(); ++i) h.fields.push_back({std::string(t[i])});
      have_fields = true;
    } else if (key == "SIZE") {
      sizes.assign(t.begin() + 1, t.end());
    } else if (key == "TYPE") {
      types.assign(t.begin() + 1, t.end());
    } else if (key == "COUNT") {
      counts.assign(t.begin() + 1, t.end());
    } else if (key == "WIDTH") {
      h.width = one_number(kMaxU32);
      have_width = true;
    } else if (key == "HEIGHT") {
      h.height = one_number(kMaxU32);
    } else if (key == "POINTS") {
      h.points = one_number(std::numeric_limits<std::uint64_t>::max());
      have_points = true;
    } else if (key == "VIEWPOINT") {
      // tx ty tz qw qx qy qz: the sensor's pose in the cloud's frame. The dataset's scans are in
      // the LiDAR frame, so it must be the identity (anything else means the points are not).
      static const double identity[7] = {0, 0, 0, 1, 0, 0, 0};
      double v = 0.0;
      if (t.size() != 8)
        throw DatasetError(file, where + "expected 7 numbers (tx ty tz qw qx qy qz)");
      for (std::size_t i = 0; i < 7; ++i) {
        if (!parse_double(t[i + 1], v) || !(std::abs(v - identity[i]) < 1e-6))
          throw DatasetError(file, where + "not the identity: scans must be in the LiDAR frame");
      }
    } else if (key == "DATA") {
      if (t.size() != 2)
        throw DatasetError(file, where + "expected one of ascii, binary, binary_compressed");
      h.data = std::string(t[1]);
    } else {
      throw DatasetError(file, "unknown PCD header line " + quote_text(key));
    }
  }
  h.header_bytes = pos;
  h.header_lines = line_number;
  if (!have_fields) throw DatasetError(file, "PCD header has no FIELDS line");
  if (sizes.size() != h.fields.size() || types.size() != h.fields.size())
    throw DatasetError(file, "PCD FIELDS, SIZE and TYPE disagree (" +
                                 std::to_string(h.fields.size()) + ", " +
                                 std::to_string(sizes.size()) + " and " +
                                 std::to_string(types.size()) + " entries)");
  if (!counts.empty() && counts.size() != h.fields.size())
    throw DatasetError(file, "PCD COUNT disagrees with FIELDS");
  if (!have_width) throw DatasetError(file, "PCD header has no WIDTH line");
  std::uint64_t wh = 0;
  if (mul_overflows(h.width, h.height, wh))
    throw DatasetError(file, "PCD WIDTH * HEIGHT overflows");
  if (!have_points) h.points = wh;
  if (h.points != wh)
    throw DatasetError(file, "PCD POINTS (" + std::to_string(h.points) + ") != WIDTH * HEIGHT (" +
                                 std::to_string(h.width) + " * " + std::to_string(h.height) + ")");
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    PcdField& f = h.fields[i];
    const std::string what = "PCD field '" + f.name + "': ";
    std::uint64_t size = 0;
    if (!parse_u64(sizes[i], size, 8) || !(size == 1 || size == 2 || size == 4 || size == 8))
      throw DatasetError(file, what + "SIZE " + quote_text(sizes[i]) + " is not 1, 2, 4 or 8");
    f.size = static_cast<int>(size);
    if (types[i].size() != 1 || !(types[i][0] == 'F' || types[i][0] == 'U' || types[i][0] == 'I'))
      throw DatasetError(file, what + "TYPE " + quote_text(types[i]) + " is not F, U or I");
    f.type = types[i][0];
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      throw DatasetError(file, what + "floating-point SIZE " + std::to_string(f.size) +
                                   " is not supported (4 or 8)");
    if (!counts.empty() && (!parse_u64(counts[i], f.count, kMaxU32) || f.count < 1))
      throw DatasetError(file,
                         what + "COUNT " + quote_text(counts[i]) + " is not a whole number >= 1");
    if (f.name != "_" && h.index(f.name) != i)
      throw DatasetError(file, what + "appears twice in FIELDS");
    // No overflow: at most 2^19 fields of at most 8 * (2^32 - 1) bytes each.
    f.offset = h.point_bytes;
    h.point_bytes += f.bytes();
    h.values_per_point += f.count;
  }
  for (const char* axis : {"x", "y", "z"}) {
    const std::size_t i = h.index(axis);
    if (i == PcdHeader::npos || h.fields[i].type != 'F' || h.fields[i].count != 1)
      throw DatasetError(file, std::string("PCD has no float field '") + axis + "' of COUNT 1");
  }
  if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
    throw DatasetError(file, "PCD DATA " + quote_text(h.data) +
                                 " is not supported (ascii, binary or binary_compressed)");
  return h;
}

double decode_value(const unsigned char* p, const PcdField& f) {
  auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (f.type) {
    case 'F':
      return f.size == 4 ? get(float{}) : get(double{});
    case 'U':
      return f.size == 1   ? get(std::uint8_t{})
             : f.size == 2 ? get(std::uint16_t{})
             : f.size == 4 ? get(std::uint32_t{})
                           : get(std::uint64_t{});
    default:
      return f.size == 1   ? get(std::int8_t{})
             : f.size == 2 ? get(std::int16_t{})
             : f.size == 4 ? get(std::int32_t{})
                           : get(std::int64_t{});
  }
}

// Collects the points of a PCD in file order, checking each value the cloud keeps.
class CloudBuilder {
 public:
  CloudBuilder(const PcdHeader& h, const fs::path& file)
      : file_(file),
        ix_(h.index("x")),
        iy_(h.index("y")),
        iz_(h.index("z")),
        ii_(h.index("intensity")),
        ir_(h.index("ring")) {
    cloud_.points.reserve(static_cast<std::size_t>(h.points));  // bounded by the file's size by now
  }
  std::size_t x() const { return ix_; }
  std::size_t y() const { return iy_; }
  std::size_t z() const { return iz_; }
  std::size_t intensity() const { return ii_; }
  std::size_t ring() const { return ir_; }

  // `value(f)` is field f's first element of the point.
  template <typename Value>
  void add(std::uint64_t point, Value value) {
    const double x = value(ix_), y = value(iy_), z = value(iz_);
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
      return;  // PCL's NaN: no return
    const std::string where = "PCD point " + std::to_string(point) + ": ";
    if (std::abs(x) > kMaxPointCoordinate_m || std::abs(y) > kMaxPointCoordinate_m ||
        std::abs(z) > kMaxPointCoordinate_m)
      throw DatasetError(file_, where + "coordinate beyond " + num(kMaxPointCoordinate_m) +
                                    " m (not a LiDAR-frame point)");
    cloud_.points.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    if (ii_ != PcdHeader::npos) {
      const double i = value(ii_);
      if (std::abs(i) > std::numeric_limits<float>::max())
        throw DatasetError(file_, where + "intensity out of the float range");
      cloud_.intensity.push_back(static_cast<float>(i));
    }
    if (ir_ != PcdHeader::npos) {
      const double r = value(ir_);
      if (!(r >= 0.0 && r <= 65535.0 && r == std::floor(r)))
        throw DatasetError(file_, where + "ring " + num(r) + " is not a whole number in 0..65535");
      cloud_.ring.push_back(static_cast<std::uint16_t>(r));
    }
  }
  PointCloud take() { return std::move(cloud_); }

 private:
  const fs::path& file_;
  std::size_t ix_, iy_, iz_, ii_, ir_;
  PointCloud cloud_;
};

std::vector<unsigned char> read_exactly(std::istream& in, std::uint64_t n, const fs::path& file) {
  std::vector<unsigned char> buffer(static_cast<std::size_t>(n));
  in.read(reinterpret_cast<char*>(buffer.data()), static_cast<std::streamsize>(n));
  if (static_cast<std::uint64_t>(in.gcount()) != n) throw DatasetError(file, "read failed");
  return buffer;
}

PointCloud read_pcd_binary(std::istream& in, const PcdHeader& h, std::uint64_t data_bytes,
                           const fs::path& file) {
  std::uint64_t expected = 0;
  if (mul_overflows(h.points, h.point_bytes, expected) || data_bytes < expected)
    throw DatasetError(
        file, "PCD binary data is truncated: the header's " + std::to_string(h.points) +
                  " points x " + std::to_string(h.point_bytes) + " bytes need " +
                  (mul_overflows(h.points, h.point_bytes, expected) ? std::string("more than 2^64")
                                                                    : std::to_string(expected)) +
                  " bytes, the file has " + std::to_string(data_bytes));
  if (data_bytes > expected)
    throw DatasetError(file, "PCD binary data has " + std::to_string(data_bytes - expected) +
                                 " bytes more than the header's " + std::to_string(h.points) +
                                 " points x " + std::to_string(h.point_bytes) + " bytes");
  const std::vector<unsigned char> buffer = read_exactly(in, expected, file);
  CloudBuilder cloud(h, file);
  for (std::uint64_t i = 0; i < h.points; ++i) {
    const unsigned char* point = buffer.data() + i * h.point_bytes;
    cloud.add(i,
              [&](std::size_t f) { return decode_value(point + h.fields[f].offset, h.fields[f]); });
  }
  return cloud.take();
}

// PCL's binary_compressed (pcl::PCDWriter::writeBinaryCompressed, PCDReader::readBodyBinary):
// after the DATA line a little-endian uint32 compressed size and uint32 uncompressed size, then
// that many bytes of LZF data. Uncompressed, the fields lie one after another, each for all
// points (all x, then all y, ...; a field's COUNT elements stay together per point); padding
// fields named "_" are not stored.
PointCloud read_pcd_binary_compressed(std::istream& in, const PcdHeader& h,
                                      std::uint64_t data_bytes, const fs::path& file) {
  if (data_bytes < 8)
    throw DatasetError(file, "PCD binary_compressed data is truncated (" +
                                 std::to_string(data_bytes) +
                                 " bytes; the two size words alone take 8)");
  unsigned char sizes[8];
  in.read(reinterpret_cast<char*>(sizes), 8);
  if (in.gcount() != 8) throw DatasetError(file, "read failed");
  const std::uint64_t compressed =
      static_cast<std::uint64_t>(sizes[0]) | static_cast<std::uint64_t>(sizes[1]) << 8 |
      static_cast<std::uint64_t>(sizes[2]) << 16 | static_cast<std::uint64_t>(sizes[3]) << 24;
  const std::uint64_t uncompressed =
      static_cast<std::uint64_t>(sizes[4]) | static_cast<std::uint64_t>(sizes[5]) << 8 |
      static_cast<std::uint64_t>(sizes[6]) << 16 | static_cast<std::uint64_t>(sizes[7]) << 24;
  std::uint64_t packed_point = 0;
  for (const PcdField& f : h.fields) packed_point += f.name == "_" ? 0 : f.bytes();
  std::uint64_t expected = 0;
  if (mul_overflows(h.points, packed_point, expected) || uncompressed != expected)
    throw DatasetError(file, "PCD binary_compressed uncompressed size " +
                                 std::to_string(uncompressed) + " disagrees with the header's " +
                                 std::to_string(h.points) + " points x " +
                                 std::to_string(packed_point) + " bytes");
  if (compressed > data_bytes - 8)
    throw DatasetError(file, "PCD binary_compressed data is truncated (" +
                                 std::to_string(data_bytes - 8) + " of " +
                                 std::to_string(compressed) + " compressed bytes)");
  if (compressed < data_bytes - 8)
    throw DatasetError(file, "PCD binary_compressed data has " +
                                 std::to_string(data_bytes - 8 - compressed) + " bytes after its " +
                                 std::to_string(compressed) + " compressed bytes");
  // An LZF back reference of 3 bytes expands to at most 264: no valid stream grows more than 88x.
  if (uncompressed > 88 * compressed + 8)
    throw DatasetError(file, "PCD binary_compressed: " + std::to_string(compressed) +
                                 " LZF bytes cannot expand to " + std::to_string(uncompressed));
  std::vector<unsigned char> raw;
  if (uncompressed > 0) {
    const std::vector<unsigned char> lzf = read_exactly(in, compressed, file);
    raw.resize(static_cast<std::size_t>(uncompressed));
    errno = 0;
    const unsigned int n = lzf_decompress(lzf.data(), static_cast<unsigned int>(compressed),
                                          raw.data(), static_cast<unsigned int>(uncompressed));
    if (n != uncompressed)
      throw DatasetError(
          file,
          "PCD binary_compressed LZF data is corrupt (" +
              std::string(n == 0 && errno == E2BIG ? "it decompresses to more than " +
                                                         std::to_string(uncompressed) + " bytes"
                          : n == 0 ? "invalid back reference or truncated stream"
                                   : "it decompresses to " + std::to_string(n) + " of " +
                                         std::to_string(uncompressed) + " bytes") +
              ")");
  }
  std::vector<std::uint64_t> plane(h.fields.size(), 0);
  for (std::size_t f = 0, at = 0; f < h.fields.size(); ++f) {
    plane[f] = at;
    if (h.fields[f].name != "_") at += h.points * h.fields[f].bytes();
  }
  CloudBuilder cloud(h, file);
  for (std::uint64_t i = 0; i < h.points; ++i) {
    cloud.add(i, [&](std::size_t f) {
      return decode_value(raw.data() + plane[f] + i * h.fields[f].bytes(), h.fields[f]);
    });
  }
  return cloud.take();
}

// PCL's ascii: one line per point, the fields' COUNT elements each, whitespace-separated;
// "nan" marks a point without a return.
PointCloud read_pcd_ascii(std::istream& in, const PcdHeader& h, std::uint64_t data_bytes,
                          const fs::path& file) {
  // Every value takes a character and a separator: the data must have 2 * values - 1 bytes.
  std::uint64_t minimum = 0;
  if (h.points > 0 &&
      (mul_overflows(h.points, 2 * h.values_per_point, minimum) || data_bytes < minimum - 1))
    throw DatasetError(
        file, "PCD ascii data is truncated: the header's " + std::to_string(h.points) +
                  " points of " + std::to_string(h.values_per_point) +
                  " values need more than the file's " + std::to_string(data_bytes) + " bytes");
  const std::vector<unsigned char> bytes = read_exactly(in, data_bytes, file);
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::vector<std::size_t> first(h.fields.size());  // token index of each field's first element
  for (std::size_t f = 0, at = 0; f < h.fields.size(); ++f) {
    first[f] = at;
    at += static_cast<std::size_t>(h.fields[f].count);
  }
  CloudBuilder cloud(h, file);
  std::vector<double> values(static_cast<std::size_t>(h.values_per_point));
  std::uint64_t point = 0;
  std::size_t line_number = h.header_lines;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_number;
    const std::vector<std::string_view> t = split_whitespace(line);
    if (t.empty()) continue;
    if (point == h.points)
      throw DatasetError(file, line_at(line_number) + "more PCD ascii data than the header's " +
                                   std::to_string(h.points) + " points");
    if (t.size() != values.size())
      throw DatasetError(file, line_at(line_number) + "point " + std::to_string(point) + " has " +
                                   std::to_string(t.size()) + " values, the header's fields " +
                                   std::to_string(values.size()));
    for (std::size_t k = 0; k < t.size(); ++k) {
      if (!parse_double(t[k], values[k]))
        throw DatasetError(file, line_at(line_number) + quote_text(t[k]) + " is not a number");
    }
    cloud.add(point, [&](std::size_t f) { return values[first[f]]; });
    ++point;
  }
  if (point != h.points)
    throw DatasetError(file, "PCD ascii data is truncated (" + std::to_string(point) + " of " +
                                 std::to_string(h.points) + " points)");
  return cloud.take();
}

// --- Images ------------------------------------------------------------------------------
std::uint32_t get_u32(const unsigned char* p, bool big_endian) {
  return big_endian ? (std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 |
                       std::uint32_t{p[2]} << 8 | p[3])
                    : (std::uint32_t{p[3]} << 24 | std::uint32_t{p[2]} << 16 |
                       std::uint32_t{p[1]} << 8 | p[0]);
}
std::uint16_t get_u16(const unsigned char* p, bool big_endian) {
  return static_cast<std::uint16_t>(big_endian ? (p[0] << 8 | p[1]) : (p[1] << 8 | p[0]));
}
std::uint64_t get_u64(const unsigned char* p, bool big_endian) {
  return big_endian ? (std::uint64_t{get_u32(p, true)} << 32 | get_u32(p + 4, true))
                    : (std::uint64_t{get_u32(p + 4, false)} << 32 | get_u32(p, false));
}

// What the first image directory of a TIFF says about the raster, read without decoding it:
// the size (to refuse a wrong or absurd size before allocating) and GDAL's NoData tag.
struct TiffInfo {
  std::optional<cv::Size> size;
  std::optional<std::string> gdal_nodata;  // TIFFTAG_GDAL_NODATA (42113), ASCII
};

std::optional<TiffInfo> read_tiff_info(const fs::path& file) {
  std::uintmax_t file_size = 0;
  std::ifstream in = open_input(file, &file_size);
  auto read_at = [&](std::uint64_t offset, std::uint64_t n, const char* what) {
    if (offset > file_size || n > file_size - offset)
      throw DatasetError(
          file, std::string("malformed TIFF: ") + what + " lies beyond the end of the file");
    in.seekg(static_cast<std::streamoff>(offset));
    std::vector<unsigned char> b(static_cast<std::size_t>(n));
    in.read(reinterpret_cast<char*>(b.data()), static_cast<std::streamsize>(n));
    if (static_cast<std::uint64_t>(in.gcount()) != n) throw DatasetError(file, "read failed");
    return b;
  };
  if (file_size < 16) return std::nullopt;
  const std::vector<unsigned char> header = read_at(0, 16, "the header");
  const bool big = header[0] == 'M' && header[1] == 'M';
  if (!big && !(header[0] == 'I' && header[1] == 'I'))
    return std::nullopt;  // not a TIFF: OpenCV decides
  const std::uint16_t version = get_u16(&header[2], big);
  const bool bigtiff = version == 43;
  if (version != 42 && !bigtiff) return std::nullopt;
  const std::uint64_t ifd = bigtiff ? get_u64(&header[8], big) : get_u32(&header[4], big);
  const std::size_t count_bytes = bigtiff ? 8 : 2, entry_bytes = bigtiff ? 20 : 12,
                    value_bytes = bigtiff ? 8 : 4;
  const std::vector<unsigned char> count_field = read_at(ifd, count_bytes, "the image directory");
  const std::uint64_t entries =
      bigtiff ? get_u64(count_field.data(), big) : get_u16(count_field.data(), big);
  if (entries > (file_size - ifd) / entry_bytes)
    throw DatasetError(file, "malformed TIFF: the image directory lies beyond the end of the file");
  const std::vector<unsigned char> dir =
      read_at(ifd + count_bytes, entries * entry_bytes, "the image directory");
  TiffInfo info;
  std::optional<std::uint64_t> width, height;
  for (std::uint64_t e = 0; e < entries; ++e) {
    const unsigned char* entry = &dir[static_cast<std::size_t>(e * entry_bytes)];
    const std::uint16_t tag = get_u16(entry, big), type = get_u16(entry + 2, big);
    const std::uint64_t n = bigtiff ? get_u64(entry + 4, big) : get_u32(entry + 4, big);
    const unsigned char* value = entry + (bigtiff ? 12 : 8);
    if ((tag == 256 || tag == 257) && n == 1) {  // ImageWidth, ImageLength: SHORT, LONG or LONG8
      const std::uint64_t v = type == 3    ? get_u16(value, big)
                              : type == 4  ? get_u32(value, big)
                              : type == 16 ? get_u64(value, big)
                                           : 0;
      (tag == 256 ? width : height) = v;
    } else if (tag == 42113 && type == 2) {
      if (n > 256)
        throw DatasetError(
            file, "malformed TIFF: GDAL_NODATA tag of " + std::to_string(n) + " characters");
      std::vector<unsigned char> text;
      if (n <= value_bytes) {
        text.assign(value, value + n);
      } else {
        text =
            read_at(bigtiff ? get_u64(value, big) : get_u32(value, big), n, "the GDAL_NODATA tag");
      }
      std::string s(text.begin(), text.end());
      s = s.substr(0, s.find('\0'));
      info.gdal_nodata = s;
    }
  }
  if (width && height) {
    if (*width > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
        *height > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
      throw DatasetError(file, "TIFF size " + std::to_string(*width) + " x " +
                                   std::to_string(*height) + " px is absurd");
    info.size = cv::Size(static_cast<int>(*width), static_cast<int>(*height));
  }
  return info;
}

// A PNG's size from its IHDR chunk, without decoding it.
std::optional<cv::Size> png_size(const fs::path& file) {
  std::ifstream in = open_input(file);
  unsigned char h[24];
  in.read(reinterpret_cast<char*>(h), sizeof h);
  if (in.gcount() != 24 || std::memcmp(h, "\x89PNG\r\n\x1a\n", 8) != 0 ||
      std::memcmp(h + 12, "IHDR", 4) != 0)
    return std::nullopt;
  const std::uint32_t w = get_u32(h + 16, true), hgt = get_u32(h + 20, true);
  if (w > static_cast<std::uint32_t>(std::numeric_limits<int>::max()) ||
      hgt > static_cast<std::uint32_t>(std::numeric_limits<int>::max()))
    throw DatasetError(
        file, "PNG size " + std::to_string(w) + " x " + std::to_string(hgt) + " px is absurd");
  return cv::Size(static_cast<int>(w), static_cast<int>(hgt));
}

std::string size_text(const cv::Size& s) {
  return std::to_string(s.width) + " x " + std::to_string(s.height) + " px";
}

// Reads an image that must have `size`, refusing one whose header says otherwise before it is
// decoded (a small file may claim a huge raster).
cv::Mat read_image_of_size(const fs::path& file, int imread_flags, const cv::Size& size,
                           const std::string& whose) {
  std::optional<cv::Size> header;
  if (const std::optional<cv::Size> png = png_size(file)) {
    header = png;
  } else if (const std::optional<TiffInfo> tiff = read_tiff_info(file)) {
    header = tiff->size;
  }
  if (header && *header != size)
    throw DatasetError(file,
                       "is " + size_text(*header) + ", " + whose + " says " + size_text(size));
  cv::Mat image = read_image(file, imread_flags);
  if (image.size() != size)
    throw DatasetError(file,
                       "is " + size_text(image.size()) + ", " + whose + " says " + size_text(size));
  return image;
}

// The DEM: single-channel float32 of the map's size. NoData (NaN, -9999, the GDAL_NODATA tag's
// value) becomes NaN; any other value must be a finite height within +-kMaxDemHeight_m.
cv::Mat read_dem(const fs::path& file, const MapGrid& grid) {
  const cv::Size size(grid.width_px, grid.height_px);
  const std::optional<TiffInfo> tiff = read_tiff_info(file);
  std::optional<float> tagged;
  if (tiff && tiff->gdal_nodata) {
    double v = 0.0;
    if (!parse_double(trim(*tiff->gdal_nodata), v))
      throw DatasetError(file,
                         "GDAL_NODATA tag " + quote_text(*tiff->gdal_nodata) + " is not a number");
    if (!std::isnan(v))
      tagged =
          static_cast<float>(std::clamp(v, -static_cast<double>(std::numeric_limits<float>::max()),
                                        static_cast<double>(std::numeric_limits<float>::max())));
  }
  cv::Mat dem = read_image_of_size(file, cv::IMREAD_UNCHANGED, size, "map.yaml");
  if (dem.type() != CV_32F)
    throw DatasetError(
        file, "must be single-channel float32 (gdal_translate -ot Float32), is OpenCV type " +
                  std::to_string(dem.type()));
  std::size_t with_data = 0;
  for (int r = 0; r < dem.rows; ++r) {
    float* row = dem.ptr<float>(r);
    for (int c = 0; c < dem.cols; ++c) {
      float& h = row[c];
      if (std::isnan(h) || h == kDemNoData || (tagged && h == *tagged)) {
        h = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      if (!(std::abs(h) <= kMaxDemHeight_m))
        throw DatasetError(file, "pixel (col " + std::to_string(c) + ", row " + std::to_string(r) +
                                     ") height " + num(h) + " m is not plausible (|h| > " +
                                     num(kMaxDemHeight_m) +
                                     " m); mark NoData as NaN, -9999 or with a GDAL_NODATA tag");
      ++with_data;
    }
  }
  if (with_data == 0) throw DatasetError(file, "has no pixel with data (all NoData)");
  return dem;
}

// --- CSV / TUM ---------------------------------------------------------------------------
// One non-empty data row of frames.csv, line `number`; `previous` is the row before it (nullptr
// for the first).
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

// One line of a TUM file, line `number`: a pose, or nothing for an empty or comment line.
// `previous` is the pose before it (nullptr for the first).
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

}  // namespace

PointCloud read_pcd(const fs::path& file) {
  return guarded(file, [&] {
    std::uintmax_t file_size = 0;
    std::ifstream in = open_input(file, &file_size);
    const PcdHeader h = parse_pcd_header(in, file_size, file);
    in.clear();
    in.seekg(static_cast<std::streamoff>(h.header_bytes));
    const std::uint64_t data_bytes = file_size - h.header_bytes;
    if (h.data == "binary") return read_pcd_binary(in, h, data_bytes, file);
    if (h.data == "binary_compressed") return read_pcd_binary_compressed(in, h, data_bytes, file);
    return read_pcd_ascii(in, h, data_bytes, file);
  });
}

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

MapGrid read_map_grid(const fs::path& map_yaml) {
  return guarded(map_yaml, [&] {
    const YAML::Node n = load_yaml(map_yaml);
    check_format(n, "ugvreg-map-1", map_yaml);
    MapGrid g;
    g.resolution_m =
        finite(yaml_get<double>(n, "resolution_m", map_yaml), "resolution_m", map_yaml);
    in_range(g.resolution_m, kMinResolution_m, kMaxResolution_m, "resolution_m", map_yaml);
    g.origin_x_m = finite(yaml_get<double>(n, "origin_x_m", map_yaml), "origin_x_m", map_yaml);
    g.origin_y_m = finite(yaml_get<double>(n, "origin_y_m", map_yaml), "origin_y_m", map_yaml);
    g.width_px = yaml_get<int>(n, "width_px", map_yaml);
    g.height_px = yaml_get<int>(n, "height_px", map_yaml);
    in_range(g.width_px, 1, kMaxMapSide_px, "width_px", map_yaml);
    in_range(g.height_px, 1, kMaxMapSide_px, "height_px", map_yaml);
    return g;
  });
}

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

cv::Mat read_image(const fs::path& file, int imread_flags) {
  return guarded(file, [&] {
    open_input(file);
    cv::Mat image = cv::imread(file.string(), imread_flags);
    if (image.empty()) throw DatasetError(file, "not a readable image");
    return image;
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
