// PCD scans as PCL writes them (docs/DATASET.md, "Scans"): the header checked against the file's
// size before anything is allocated, then the points of an ascii, binary or binary_compressed
// body, each value the cloud keeps checked.
#include <lzf.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "dataset_io.hpp"

namespace localizer {
using namespace dataset_io;

namespace {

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

}  // namespace localizer
