#include "sim/georeference.hpp"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "ugvreg/check.hpp"
#include "ugvreg/constants.hpp"

namespace sim {
namespace fs = std::filesystem;

namespace {

constexpr double kDeg = ugvreg::kRadPerDegree;

// ---- Transverse Mercator, Krueger series to n^6 (Karney, J. Geodesy 85:475, 2011) ----------

struct Utm {
  double a = 6378137.0, f = 1.0 / 298.257223563, k0 = 0.9996;
  double n, e, A;
  double alpha[7], beta[7];  // 1-based
  Utm() {
    n = f / (2.0 - f);
    e = std::sqrt(f * (2.0 - f));
    const double n2 = n * n, n3 = n2 * n, n4 = n3 * n, n5 = n4 * n, n6 = n5 * n;
    A = a / (1.0 + n) * (1.0 + n2 / 4.0 + n4 / 64.0 + n6 / 256.0);  // Eq. (14)
    // Eq. (35): forward coefficients.
    alpha[1] =
        n / 2 - 2 * n2 / 3 + 5 * n3 / 16 + 41 * n4 / 180 - 127 * n5 / 288 + 7891 * n6 / 37800;
    alpha[2] =
        13 * n2 / 48 - 3 * n3 / 5 + 557 * n4 / 1440 + 281 * n5 / 630 - 1983433 * n6 / 1935360;
    alpha[3] = 61 * n3 / 240 - 103 * n4 / 140 + 15061 * n5 / 26880 + 167603 * n6 / 181440;
    alpha[4] = 49561 * n4 / 161280 - 179 * n5 / 168 + 6601661 * n6 / 7257600;
    alpha[5] = 34729 * n5 / 80640 - 3418889 * n6 / 1995840;
    alpha[6] = 212378941 * n6 / 319334400;
    // Eq. (36): inverse coefficients.
    beta[1] = n / 2 - 2 * n2 / 3 + 37 * n3 / 96 - n4 / 360 - 81 * n5 / 512 + 96199 * n6 / 604800;
    beta[2] = n2 / 48 + n3 / 15 - 437 * n4 / 1440 + 46 * n5 / 105 - 1118711 * n6 / 3870720;
    beta[3] = 17 * n3 / 480 - 37 * n4 / 840 - 209 * n5 / 4480 + 5569 * n6 / 90720;
    beta[4] = 4397 * n4 / 161280 - 11 * n5 / 504 - 830251 * n6 / 7257600;
    beta[5] = 4583 * n5 / 161280 - 108847 * n6 / 3991680;
    beta[6] = 20648693 * n6 / 638668800;
  }
  // tau' (conformal) from tau = tan(latitude), Eqs. (7)-(9).
  double tau_prime(double tau) const {
    const double sigma = std::sinh(e * std::atanh(e * tau / std::hypot(1.0, tau)));
    return tau * std::hypot(1.0, sigma) - sigma * std::hypot(1.0, tau);
  }
  // tau from tau' by Newton's method, Eqs. (19)-(21).
  double tau_from_prime(double tp) const {
    double tau = tp;
    for (int i = 0; i < 8; ++i) {
      const double tpi = tau_prime(tau);
      const double dtau = (tp - tpi) /
                          ((1.0 - e * e) * std::hypot(1.0, tpi) * std::hypot(1.0, tau)) *
                          (1.0 + (1.0 - e * e) * tau * tau);
      tau += dtau;
      if (std::abs(dtau) < 1e-14 * std::max(1.0, std::abs(tau))) break;
    }
    return tau;
  }
};

const Utm& utm() {
  static const Utm u;
  return u;
}

void check_zone(int zone) {
  if (zone < 1 || zone > 60)
    throw std::invalid_argument("UTM zone " + std::to_string(zone) + " is not in 1..60");
}
double central_meridian_deg(int zone) { return -183.0 + 6.0 * zone; }
constexpr double kFalseEasting_m = 500000.0, kFalseNorthingSouth_m = 10000000.0;

// Shortest decimal text that reads back as exactly `v`.
std::string exact(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void check_geo(const GeoReference& geo) { ugvreg::validate(geo, "GeoReference"); }

void write_text(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::trunc);
  if (!out) throw std::runtime_error(file.string() + ": cannot be written");
  out << text;
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

// ---- A minimal little-endian TIFF writer (TIFF 6.0 + GeoTIFF 1.0 tags) ---------------------

struct TiffEntry {
  std::uint16_t tag, type;
  std::uint32_t count, value;  // value, or offset of the data when it does not fit in 4 bytes
};
constexpr std::uint16_t kShort = 3, kLong = 4, kDouble = 12;

template <typename T>
void append(std::vector<char>& bytes, const T& v) {
  const char* p = reinterpret_cast<const char*>(&v);
  bytes.insert(bytes.end(), p, p + sizeof v);
}

std::vector<char> encode_geotiff(const cv::Mat& dem_m, const AerialGrid& grid,
                                 const GeoReference& geo) {
  const auto w = static_cast<std::uint32_t>(dem_m.cols), h = static_cast<std::uint32_t>(dem_m.rows);
  const std::uint32_t image_bytes = w * h * 4;
  std::vector<char> bytes{'I', 'I', 42, 0};
  append(bytes, std::uint32_t{0});  // IFD offset, patched below
  for (int r = 0; r < dem_m.rows; ++r) {
    const char* row = dem_m.ptr<char>(r);
    bytes.insert(bytes.end(), row, row + static_cast<std::size_t>(w) * 4);
  }
  // GeoTIFF: pixel scale, the upper-left corner tie point (PixelIsArea), and the keys
  // GTModelType = projected, GTRasterType = PixelIsArea, ProjectedCSType = EPSG, linear unit =
  // metre.
  const auto scale_at = static_cast<std::uint32_t>(bytes.size());
  for (double v : {grid.resolution_m, grid.resolution_m, 0.0}) append(bytes, v);
  const auto tie_at = static_cast<std::uint32_t>(bytes.size());
  for (double v : {0.0, 0.0, 0.0, geo.easting_origin_m + grid.origin_x_m,
                   geo.northing_origin_m + grid.origin_y_m, 0.0})
    append(bytes, v);
  const auto keys_at = static_cast<std::uint32_t>(bytes.size());
  const std::uint16_t keys[] = {1,    1, 0, 4,   1024, 0, 1, 1,
                                1025, 0, 1, 1,   3072, 0, 1, static_cast<std::uint16_t>(geo.epsg),
                                3076, 0, 1, 9001};
  for (std::uint16_t k : keys) append(bytes, k);
  if (bytes.size() % 2) bytes.push_back(0);  // IFDs start on a word boundary

  const TiffEntry entries[] = {
      {256, kLong, 1, w},
      {257, kLong, 1, h},
      {258, kShort, 1, 32},  // float32
      {259, kShort, 1, 1},
      {262, kShort, 1, 1},
      {273, kLong, 1, 8},  // no compression, grey, strip at 8
      {277, kShort, 1, 1},
      {278, kLong, 1, h},
      {279, kLong, 1, image_bytes},
      {284, kShort, 1, 1},
      {339, kShort, 1, 3},  // contiguous, IEEE float
      {33550, kDouble, 3, scale_at},
      {33922, kDouble, 6, tie_at},
      {34735, kShort, static_cast<std::uint32_t>(sizeof keys / sizeof keys[0]), keys_at}};
  const auto ifd_at = static_cast<std::uint32_t>(bytes.size());
  std::memcpy(bytes.data() + 4, &ifd_at, 4);
  append(bytes, static_cast<std::uint16_t>(sizeof entries / sizeof entries[0]));
  for (const TiffEntry& e : entries) {
    append(bytes, e.tag);
    append(bytes, e.type);
    append(bytes, e.count);
    if (e.type == kShort && e.count == 1) {  // left-justified in the 4-byte field
      append(bytes, static_cast<std::uint16_t>(e.value));
      append(bytes, std::uint16_t{0});
    } else {
      append(bytes, e.value);
    }
  }
  append(bytes, std::uint32_t{0});  // no next IFD
  return bytes;
}

void require_file(const fs::path& file) {
  if (!fs::is_regular_file(file))
    throw std::runtime_error(file.string() + ": raster not found (write it first)");
}

}  // namespace

bool GeoReference::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why) *why = m;
    return false;
  };
  const bool north = epsg >= 32601 && epsg <= 32660, south = epsg >= 32701 && epsg <= 32760;
  if (!north && !south)
    return fail("epsg must be a WGS 84 / UTM code (32601..32660, 32701..32760)");
  if (!std::isfinite(easting_origin_m) || !std::isfinite(northing_origin_m))
    return fail("origin must be finite");
  return true;
}

int GeoReference::utm_zone() const { return epsg % 100; }
bool GeoReference::north() const { return epsg < 32700; }

LatLon utm_to_wgs84(double easting_m, double northing_m, int zone, bool north) {
  check_zone(zone);
  const Utm& u = utm();
  const double y = northing_m - (north ? 0.0 : kFalseNorthingSouth_m);
  const double xi = y / (u.k0 * u.A), eta = (easting_m - kFalseEasting_m) / (u.k0 * u.A);
  double xi_p = xi, eta_p = eta;  // Eq. (11) inverted with the beta series
  for (int j = 1; j <= 6; ++j) {
    xi_p -= u.beta[j] * std::sin(2 * j * xi) * std::cosh(2 * j * eta);
    eta_p -= u.beta[j] * std::cos(2 * j * xi) * std::sinh(2 * j * eta);
  }
  const double tau_p = std::sin(xi_p) / std::hypot(std::sinh(eta_p), std::cos(xi_p));  // Eq. (18)
  const double lambda = std::atan2(std::sinh(eta_p), std::cos(xi_p));
  return {std::atan(u.tau_from_prime(tau_p)) / kDeg, central_meridian_deg(zone) + lambda / kDeg};
}

Eigen::Vector2d wgs84_to_utm(const LatLon& p, int zone, bool north) {
  check_zone(zone);
  const Utm& u = utm();
  const double lambda = (p.lon_deg - central_meridian_deg(zone)) * kDeg;
  const double tau_p = u.tau_prime(std::tan(p.lat_deg * kDeg));
  const double xi_p = std::atan2(tau_p, std::cos(lambda));  // Eq. (10)
  const double eta_p = std::asinh(std::sin(lambda) / std::hypot(tau_p, std::cos(lambda)));
  double xi = xi_p, eta = eta_p;  // Eq. (11)
  for (int j = 1; j <= 6; ++j) {
    xi += u.alpha[j] * std::sin(2 * j * xi_p) * std::cosh(2 * j * eta_p);
    eta += u.alpha[j] * std::cos(2 * j * xi_p) * std::sinh(2 * j * eta_p);
  }
  return {kFalseEasting_m + u.k0 * u.A * eta,
          (north ? 0.0 : kFalseNorthingSouth_m) + u.k0 * u.A * xi};
}

LatLon map_to_wgs84(const Eigen::Vector2d& p_map, const GeoReference& geo) {
  check_geo(geo);
  return utm_to_wgs84(geo.easting_origin_m + p_map.x(), geo.northing_origin_m + p_map.y(),
                      geo.utm_zone(), geo.north());
}

std::string crs_wkt(const GeoReference& geo) {
  check_geo(geo);
  const std::string name =
      "WGS 84 / UTM zone " + std::to_string(geo.utm_zone()) + (geo.north() ? "N" : "S");
  return "PROJCS[\"" + name +
         "\",GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,"
         "AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,"
         "AUTHORITY[\"EPSG\",\"8901\"]],"
         "UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\",\"9122\"]],AUTHORITY[\"EPSG\","
         "\"4326\"]],"
         "PROJECTION[\"Transverse_Mercator\"],PARAMETER[\"latitude_of_origin\",0],"
         "PARAMETER[\"central_meridian\"," +
         exact(central_meridian_deg(geo.utm_zone())) +
         "],"
         "PARAMETER[\"scale_factor\",0.9996],PARAMETER[\"false_easting\",500000],"
         "PARAMETER[\"false_northing\"," +
         (geo.north() ? "0" : "10000000") +
         "],"
         "UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],AXIS[\"Easting\",EAST],AXIS[\"Northing\","
         "NORTH],"
         "AUTHORITY[\"EPSG\",\"" +
         std::to_string(geo.epsg) + "\"]]";
}

std::array<double, 6> world_file_coefficients(const AerialGrid& grid, const GeoReference& geo) {
  const double res = grid.resolution_m;
  return {res,
          0.0,
          0.0,
          -res,
          geo.easting_origin_m + grid.origin_x_m + 0.5 * res,
          geo.northing_origin_m + grid.origin_y_m - 0.5 * res};
}

void write_geotiff_dem(const fs::path& tiff, const cv::Mat& dem_m, const AerialGrid& grid,
                       const GeoReference& geo) {
  check_geo(geo);
  if (dem_m.type() != CV_32F || dem_m.cols != grid.width_px || dem_m.rows != grid.height_px)
    throw std::invalid_argument("write_geotiff_dem: the DEM must be CV_32F of the grid's size");
  const std::vector<char> bytes = encode_geotiff(dem_m, grid, geo);
  const fs::path tmp = tiff.string() + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(tmp.string() + ": cannot be written");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(tmp.string() + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, tiff, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(tiff.string() + ": cannot be replaced: " + ec.message());
  }
}

void write_georeference(const fs::path& dataset_dir, const AerialGrid& grid,
                        const GeoReference& geo) {
  check_geo(geo);
  const fs::path dem = dataset_dir / "sensor" / "aerial" / "dem.tiff";
  const fs::path rasters[] = {dataset_dir / "sensor" / "aerial" / "orthophoto.png", dem,
                              dataset_dir / "truth" / "aerial" / "labels.png"};
  for (const fs::path& r : rasters) require_file(r);

  const cv::Mat dem_m = cv::imread(dem.string(), cv::IMREAD_UNCHANGED);
  if (dem_m.type() != CV_32F || dem_m.cols != grid.width_px || dem_m.rows != grid.height_px)
    throw std::runtime_error(dem.string() + ": not a CV_32F raster of the grid's size");
  write_geotiff_dem(dem, dem_m, grid, geo);

  std::string world;
  for (double v : world_file_coefficients(grid, geo)) world += exact(v) + "\n";
  const std::string wkt = crs_wkt(geo) + "\n";
  for (const fs::path& r : rasters) {
    fs::path wf = r;
    wf.replace_extension(r.extension() == ".png" ? ".pgw" : ".tfw");
    write_text(wf, world);
    fs::path prj = r;
    prj.replace_extension(".prj");
    write_text(prj, wkt);
    // GDAL (and so QGIS) takes a PNG's CRS from its PAM sidecar, not from the .prj.
    if (r.extension() == ".png") {
      write_text(r.string() + ".aux.xml", "<PAMDataset>\n  <SRS dataAxisToSRSAxisMapping=\"1,2\">" +
                                              crs_wkt(geo) + "</SRS>\n</PAMDataset>\n");
    }
  }
}

void write_gps_wgs84(const fs::path& csv, const std::vector<double>& times_s,
                     const std::vector<Eigen::Vector2d>& fixes_map, const GeoReference& geo) {
  check_geo(geo);
  if (times_s.size() != fixes_map.size())
    throw std::invalid_argument("write_gps_wgs84: times and fixes differ in size");
  std::string text = "t_s,lat_deg,lon_deg\n";
  char line[96];
  for (std::size_t i = 0; i < times_s.size(); ++i) {
    const LatLon p = map_to_wgs84(fixes_map[i], geo);
    std::snprintf(line, sizeof line, "%.6f,%.9f,%.9f\n", times_s[i], p.lat_deg, p.lon_deg);
    text += line;
  }
  write_text(csv, text);
}

}  // namespace sim
