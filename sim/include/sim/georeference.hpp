#pragma once
// Ties the map frame to a real coordinate reference system so GIS tools (QGIS, GDAL) place the
// aerial rasters on the Earth and GPS fixes can be written as latitude/longitude
// (docs/INTEROP.md). The map frame is a translated UTM frame: map (x, y) = UTM (E - E0, N - N0).
// Only WGS 84 / UTM zones are supported (EPSG 32601..32660 north, 32701..32760 south); no GDAL
// or PROJ at runtime: the projection is Karney's (2011) Krueger series, ~5 nm accurate.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "sim/aerial.hpp"

namespace sim {

struct GeoReference {
  int epsg = 32617;  // WGS 84 / UTM zone 17N (Blacksburg, VA, like the paper's site)
  double easting_origin_m =
      552000.0;  // map (0, 0) in the CRS (near Virginia Tech: 37.2251 N, 80.4138 W)
  double northing_origin_m = 4120000.0;

  bool IsValid(std::string* why = nullptr) const;  // a WGS 84 / UTM EPSG code, finite origin
  int utm_zone() const;                            // 1..60
  bool north() const;
};

struct LatLon {
  double lat_deg = 0.0;  // WGS 84, north positive
  double lon_deg = 0.0;  // WGS 84, east positive
};

// UTM (WGS 84) <-> geodetic. Precondition: zone 1..60 (std::invalid_argument otherwise).
LatLon utm_to_wgs84(double easting_m, double northing_m, int zone, bool north);
Eigen::Vector2d wgs84_to_utm(const LatLon& p, int zone, bool north);  // (easting, northing)

// Map frame (x east, y north, metres) -> WGS 84. Throws std::invalid_argument if !geo.IsValid().
LatLon map_to_wgs84(const Eigen::Vector2d& p_map, const GeoReference& geo);

// OGC WKT 1 of the CRS with its EPSG authority (what GDAL writes to a .prj; GDAL/QGIS read it).
std::string crs_wkt(const GeoReference& geo);

// The six world-file coefficients A D B E C F (ESRI): pixel size x, rotation terms 0, minus the
// pixel size y, and the CRS coordinates of the CENTRE of the upper-left pixel.
std::array<double, 6> world_file_coefficients(const AerialGrid& grid, const GeoReference& geo);

// Writes `dem_m` (CV_32F, grid-sized) as an uncompressed float32 GeoTIFF with ModelPixelScale,
// ModelTiepoint (upper-left corner, PixelIsArea) and a GeoKeyDirectory naming the EPSG code;
// OpenCV still reads it. Atomic (temp file + rename). Throws std::invalid_argument for a bad
// matrix, std::runtime_error naming the file on I/O errors.
void write_geotiff_dem(const std::filesystem::path& tiff, const cv::Mat& dem_m,
                       const AerialGrid& grid, const GeoReference& geo);

// For sensor/aerial/orthophoto.png, sensor/aerial/dem.tiff and truth/aerial/labels.png under
// `dataset_dir` (all three must exist): a world file (.pgw / .tfw) and a .prj beside each, a
// GDAL PAM sidecar (.png.aux.xml, the CRS) beside each PNG, and dem.tiff re-encoded in place as a
// GeoTIFF (same pixels). Throws std::runtime_error naming the
// file for a missing raster, a DEM that is not CV_32F of the grid's size, or an I/O error.
void write_georeference(const std::filesystem::path& dataset_dir, const AerialGrid& grid,
                        const GeoReference& geo);

// CSV "t_s,lat_deg,lon_deg" (9 decimals, ~0.1 mm), one row per fix given in the map frame.
// Throws std::invalid_argument if the sizes differ, std::runtime_error on I/O errors.
void write_gps_wgs84(const std::filesystem::path& csv, const std::vector<double>& times_s,
                     const std::vector<Eigen::Vector2d>& fixes_map, const GeoReference& geo);

}  // namespace sim
