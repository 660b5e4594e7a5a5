// The aerial map's files (docs/DATASET.md, "Aerial map"): map.yaml's grid, rasters whose size is
// read from their headers (PNG, TIFF with GDAL's NoData tag) before they are decoded, the DEM;
// and read_image.
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>

#include "dataset_io.hpp"

namespace localizer {

namespace dataset_io {

namespace {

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

}  // namespace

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

}  // namespace dataset_io

using namespace dataset_io;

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

cv::Mat read_image(const fs::path& file, int imread_flags) {
  return guarded(file, [&] {
    open_input(file);
    cv::Mat image = cv::imread(file.string(), imread_flags);
    if (image.empty()) throw DatasetError(file, "not a readable image");
    return image;
  });
}

}  // namespace localizer
