// Georeferenced rasters: world files, .prj, the GeoTIFF DEM (read back by OpenCV and by
// gdalinfo when installed), the UTM inverse against GDAL-computed fixtures, and GPS as lat/lon.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "command.hpp"
#include "sim/georeference.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

// stdout of a shell command line.
std::string run(const std::string& command) { return cli::run_command(command).out; }

// A 40 x 30 grid at 0.5 m, north-west corner at map (10, 20), with distinct pixel values.
struct Fixture {
  fs::path dir;
  sim::AerialGrid grid;
  sim::GeoReference geo;
  cv::Mat dem;
};

Fixture make_dataset() {
  Fixture f;
  f.dir = temp_path("test_geo");
  fs::create_directories(f.dir / "sensor" / "aerial");
  fs::create_directories(f.dir / "truth" / "aerial");
  f.grid.resolution_m = 0.5;
  f.grid.origin_x_m = 10.0;
  f.grid.origin_y_m = 20.0;
  f.grid.width_px = 40;
  f.grid.height_px = 30;
  f.dem = cv::Mat(30, 40, CV_32F);
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 40; ++c)
      f.dem.at<float>(r, c) = 0.25f * static_cast<float>(r) + 0.001f * static_cast<float>(c);
  cv::imwrite((f.dir / "sensor/aerial/dem.tiff").string(), f.dem);
  cv::imwrite((f.dir / "sensor/aerial/orthophoto.png").string(),
              cv::Mat(30, 40, CV_8UC3, cv::Scalar(40, 80, 120)));
  cv::imwrite((f.dir / "truth/aerial/labels.png").string(), cv::Mat(30, 40, CV_8U, cv::Scalar(3)));
  sim::write_georeference(f.dir, f.grid, f.geo);
  return f;
}

const Fixture& dataset() {
  static const Fixture f = make_dataset();
  return f;
}

}  // namespace

TEST_CASE("world files hold the exact pixel size and upper-left pixel centre") {
  const Fixture& f = dataset();
  const auto w = sim::world_file_coefficients(f.grid, f.geo);
  CHECK(w[0] == 0.5);
  CHECK(w[1] == 0.0);
  CHECK(w[2] == 0.0);
  CHECK(w[3] == -0.5);
  CHECK(w[4] == 552000.0 + 10.0 + 0.25);
  CHECK(w[5] == 4120000.0 + 20.0 - 0.25);
  for (const char* name :
       {"sensor/aerial/orthophoto.pgw", "sensor/aerial/dem.tfw", "truth/aerial/labels.pgw"}) {
    std::ifstream in(f.dir / name);
    REQUIRE(in);
    for (double expected : w) {
      double v = 0.0;
      REQUIRE(in >> v);
      CHECK(v == expected);  // shortest round-trip text: exact
    }
  }
  for (const char* name :
       {"sensor/aerial/orthophoto.prj", "sensor/aerial/dem.prj", "truth/aerial/labels.prj"}) {
    const std::string wkt = cli::read_text(f.dir / name);
    CHECK(wkt.find("PROJCS[\"WGS 84 / UTM zone 17N\"") == 0);
    CHECK(wkt.find("PARAMETER[\"central_meridian\",-81]") != std::string::npos);
    CHECK(wkt.find("AUTHORITY[\"EPSG\",\"32617\"]]") != std::string::npos);
  }
}

TEST_CASE("the GeoTIFF DEM keeps its pixels for OpenCV") {
  const Fixture& f = dataset();
  const cv::Mat back =
      cv::imread((f.dir / "sensor/aerial/dem.tiff").string(), cv::IMREAD_UNCHANGED);
  REQUIRE(back.type() == CV_32F);
  REQUIRE(back.size() == f.dem.size());
  CHECK(cv::norm(back, f.dem, cv::NORM_INF) == 0.0);
}

TEST_CASE("gdalinfo reads the CRS, size and origin of every raster") {
  if (run("command -v gdalinfo").empty()) {
    WARN("gdalinfo not installed: skipped (Debian package gdal-bin)");
    return;
  }
  const Fixture& f = dataset();
  for (const char* name :
       {"sensor/aerial/dem.tiff", "sensor/aerial/orthophoto.png", "truth/aerial/labels.png"}) {
    const std::string out = run("gdalinfo '" + (f.dir / name).string() + "' 2>&1");
    INFO(name << ":\n" << out);
    CHECK(out.find("Size is 40, 30") != std::string::npos);
    CHECK(out.find("Origin = (552010.000000000000000,4120020.000000000000000)") !=
          std::string::npos);
    CHECK(out.find("Pixel Size = (0.500000000000000,-0.500000000000000)") != std::string::npos);
    CHECK(out.find("ID[\"EPSG\",32617]") != std::string::npos);
  }
  // The GeoTIFF keys themselves (not the sidecars): hide the .tfw/.prj and ask again.
  const fs::path lone = f.dir / "lone.tiff";
  fs::copy_file(f.dir / "sensor/aerial/dem.tiff", lone, fs::copy_options::overwrite_existing);
  const std::string out = run("gdalinfo '" + lone.string() + "' 2>&1");
  INFO(out);
  CHECK(out.find("Origin = (552010.000000000000000,4120020.000000000000000)") != std::string::npos);
  CHECK(out.find("ID[\"EPSG\",32617]") != std::string::npos);
  CHECK(out.find("Type=Float32") != std::string::npos);
  CHECK(out.find("AREA_OR_POINT=Area") != std::string::npos);
}

TEST_CASE("UTM to WGS 84 agrees with GDAL to well under a millimetre") {
  // Fixtures from GDAL 3.6.2 / PROJ 9.1.1:
  //   printf "E N\n" | gdaltransform -s_srs EPSG:32617 -t_srs EPSG:4326 -output_xy   (lon lat)
  //   printf "300000 7000000\n" | gdaltransform -s_srs EPSG:32733 -t_srs EPSG:4326 -output_xy
  struct Case {
    double e, n;
    int zone;
    bool north;
    double lon, lat;
  };
  const Case cases[] = {
      {552000, 4120000, 17, true, -80.4138438462942, 37.2250564350229},
      {552051, 4120051, 17, true, -80.4132654285231, 37.2255132827971},
      {500000, 4120000, 17, true, -81.0, 37.2265069158668},
      {320000, 5500000, 17, true, -83.4924435108733, 49.625707284598},
      {700000, 100000, 17, true, -79.2027247709181, 0.904282609864961},
      {300000, 7000000, 33, false, 12.9824943448063, -27.1079795236266},
  };
  constexpr double kMetresPerDegree = 111320.0;  // upper bound for both axes
  for (const Case& c : cases) {
    const sim::LatLon p = sim::utm_to_wgs84(c.e, c.n, c.zone, c.north);
    CHECK(std::abs(p.lat_deg - c.lat) * kMetresPerDegree < 1e-4);
    CHECK(std::abs(p.lon_deg - c.lon) * kMetresPerDegree < 1e-4);
    const Eigen::Vector2d back = sim::wgs84_to_utm(p, c.zone, c.north);
    CHECK(std::abs(back.x() - c.e) < 1e-6);
    CHECK(std::abs(back.y() - c.n) < 1e-6);
  }
  // The map frame is UTM shifted by the origin.
  const sim::LatLon origin = sim::map_to_wgs84({0.0, 0.0}, sim::GeoReference{});
  CHECK(origin.lat_deg == Approx(37.2250564350229).margin(1e-9));
  CHECK(origin.lon_deg == Approx(-80.4138438462942).margin(1e-9));
  CHECK_THROWS_AS(sim::utm_to_wgs84(0, 0, 61, true), std::invalid_argument);
  sim::GeoReference bad;
  bad.epsg = 4326;
  CHECK_FALSE(bad.IsValid());
  CHECK_THROWS_AS(sim::map_to_wgs84({0, 0}, bad), std::invalid_argument);
}

TEST_CASE("GPS fixes are written as latitude and longitude") {
  const Fixture& f = dataset();
  const fs::path csv = f.dir / "truth" / "gps_wgs84.csv";
  sim::write_gps_wgs84(csv, {0.0, 1.5}, {{0.0, 0.0}, {51.0, 51.0}}, f.geo);
  std::ifstream in(csv);
  std::string header, row0, row1;
  std::getline(in, header);
  std::getline(in, row0);
  std::getline(in, row1);
  CHECK(header == "t_s,lat_deg,lon_deg");
  CHECK(row0 == "0.000000,37.225056435,-80.413843846");
  CHECK(row1 == "1.500000,37.225513283,-80.413265429");
  CHECK_THROWS_AS(sim::write_gps_wgs84(csv, {0.0}, {}, f.geo), std::invalid_argument);
}

TEST_CASE("write_georeference names a missing raster or a wrong DEM") {
  const fs::path dir = temp_path("test_geo_bad");
  fs::create_directories(dir / "sensor" / "aerial");
  fs::create_directories(dir / "truth" / "aerial");
  sim::AerialGrid grid;
  grid.width_px = 8;
  grid.height_px = 8;
  cv::imwrite((dir / "sensor/aerial/orthophoto.png").string(),
              cv::Mat(8, 8, CV_8UC3, cv::Scalar(0)));
  try {
    sim::write_georeference(dir, grid, {});
    FAIL("no error");
  } catch (const std::runtime_error& e) {
    CHECK(std::string(e.what()).find("dem.tiff: raster not found") != std::string::npos);
  }
  cv::imwrite((dir / "sensor/aerial/dem.tiff").string(), cv::Mat(8, 8, CV_8U, cv::Scalar(0)));
  cv::imwrite((dir / "truth/aerial/labels.png").string(), cv::Mat(8, 8, CV_8U, cv::Scalar(0)));
  CHECK_THROWS_WITH(sim::write_georeference(dir, grid, {}), Catch::Contains("not a CV_32F raster"));
  fs::remove_all(dir);
}

TEST_CASE("the .prj WKT is GDAL's own for the EPSG code") {
  if (run("command -v gdalsrsinfo").empty()) {
    WARN("gdalsrsinfo not installed: skipped (Debian package gdal-bin)");
    return;
  }
  auto strip = [](std::string s) {
    s.erase(std::remove_if(s.begin(), s.end(),
                           [](char c) { return std::isspace(static_cast<unsigned char>(c)); }),
            s.end());
    return s;
  };
  for (int epsg : {32617, 32733}) {
    sim::GeoReference geo;
    geo.epsg = epsg;
    CHECK(strip(sim::crs_wkt(geo)) ==
          strip(run("gdalsrsinfo -o wkt1 EPSG:" + std::to_string(epsg))));
  }
}
