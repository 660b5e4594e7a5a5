// The simulator and the localizer meet only through a dataset on disk: what sim writes, the
// localizer's reader must read back exactly, and the same scenario + seed must give the same
// bytes whatever the thread count.
#include <lzf.h>
#include <tbb/global_control.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "command.hpp"
#include "localizer/dataset.hpp"
#include "same_files.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/semantic_class.hpp"
#include "sim/simulate.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

sim::SimulationConfig tiny_config() {
  sim::SimulationConfig c;
  c.name = "tiny";
  c.generator.seed = 5;
  c.generator.size_m = 90.0f;
  c.generator.num_vehicles = 4;
  c.generator.num_containers = 1;
  c.street_route_length_m = 12.0;
  c.frame_period_s = 2.0;
  c.aerial_resolution_m = 0.5;
  c.robot.camera = sim::PinholeCamera::from_hfov(160, 128, 90.0);
  c.changes.move_count = 1;
  c.changes.add_count = 1;
  c.seed = 3;
  return c;
}

}  // namespace

TEST_CASE("a simulated dataset reads back through the localizer's reader") {
  const fs::path dir = temp_path("test_dataset_roundtrip");
  const sim::SimulationSummary summary = sim::simulate(tiny_config(), dir);
  REQUIRE(summary.num_frames >= 4);

  const localizer::Dataset d = localizer::Dataset::open(dir);
  CHECK(d.frames().size() == summary.num_frames);
  CHECK(d.slam().size() == summary.num_frames);
  CHECK(d.aerial().grid.resolution_m == Approx(0.5));
  CHECK(d.aerial().dem_m.size() == d.aerial().orthophoto.size());
  REQUIRE(d.calibration().camera);
  CHECK(d.calibration().camera->width_px == 160);
  CHECK(d.calibration().T_base_lidar.translation().z() == Approx(0.85));
  // The SLAM frame is the first base pose.
  CHECK(d.slam().front().T.translation().norm() == Approx(0.0).margin(1e-9));

  std::size_t points = 0;
  for (std::size_t k = 0; k < d.frames().size(); ++k) {
    const localizer::PointCloud cloud = d.load_scan(k);
    points += cloud.points.size();
    REQUIRE(cloud.ring.size() == cloud.points.size());
    for (std::uint16_t r : cloud.ring) REQUIRE(r < 32);
    CHECK(fs::file_size(dir / "truth/labels" / d.frames()[k].scan.stem().concat(".label")) ==
          4 * cloud.points.size());
    CHECK(d.load_image(k).size() == cv::Size(160, 128));
  }
  CHECK(points == summary.num_points);
  CHECK(fs::exists(dir / "truth/aerial/labels.png"));
  CHECK(fs::exists(dir / "truth/aerial/overview.png"));
  CHECK(cli::read_text(dir / "truth/changes.yaml").find("kind: moved") != std::string::npos);
  CHECK(cli::read_text(dir / "truth/changes.yaml").find("kind: added") != std::string::npos);
  // No partial folders are left beside the dataset.
  for (const auto& e : fs::directory_iterator(dir.parent_path()))
    CHECK(e.path().filename().string().find(".ugvreg_test_dataset_roundtrip.partial") ==
          std::string::npos);
}

TEST_CASE("LiDAR points projected with the calibration see the class of their own true label") {
  const fs::path dir = temp_path("test_dataset_projection");
  sim::SimulationConfig c = tiny_config();
  c.robot.camera = sim::PinholeCamera::from_hfov(344, 275, 90.0);
  c.lidar.range_noise_sigma_m = 0.0f;
  sim::simulate(c, dir);
  const localizer::Dataset d = localizer::Dataset::open(dir);
  const localizer::PinholeIntrinsics& k = *d.calibration().camera;
  const Eigen::Isometry3d T_camera_lidar =
      d.calibration().T_base_camera.inverse() * d.calibration().T_base_lidar;
  std::size_t projected = 0, agree = 0;
  for (std::size_t f = 0; f < d.frames().size(); ++f) {
    const localizer::PointCloud cloud = d.load_scan(f);
    const std::string stem = d.frames()[f].scan.stem().string();
    const cv::Mat truth =
        cv::imread((dir / "truth/images" / (stem + "_label.png")).string(), cv::IMREAD_GRAYSCALE);
    std::ifstream in(dir / "truth/labels" / (stem + ".label"), std::ios::binary);
    std::vector<std::uint32_t> labels(cloud.points.size());
    in.read(reinterpret_cast<char*>(labels.data()),
            static_cast<std::streamsize>(labels.size() * 4));
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const Eigen::Vector3d p = T_camera_lidar * cloud.points[i].cast<double>();
      if (p.z() < 0.5) continue;
      const int u = static_cast<int>(std::lround(k.fx_px * p.x() / p.z() + k.cx_px));
      const int v = static_cast<int>(std::lround(k.fy_px * p.y() / p.z() + k.cy_px));
      if (u < 0 || v < 0 || u >= truth.cols || v >= truth.rows) continue;
      ++projected;
      // The .label files hold SemanticKITTI ids (docs/DATASET.md, "Class table").
      agree +=
          sim::class_info(static_cast<sim::SemanticClass>(truth.at<std::uint8_t>(v, u))).kitti_id ==
          (labels[i] & 0xFFFFu);
    }
  }
  REQUIRE(projected > 1000);
  INFO(agree << " of " << projected << " projected points agree");
  // Disagreements are only at class boundaries (a ray grazing an edge, the 1.2 px of pixel
  // rounding) and where the camera and the LiDAR, 15 cm apart, see past different edges.
  CHECK(static_cast<double>(agree) / static_cast<double>(projected) >= 0.95);
}

TEST_CASE("same scenario and seed give a byte-identical dataset for 1 and 2 threads") {
  const fs::path a = temp_path("test_dataset_threads1"), b = temp_path("test_dataset_threads2");
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    sim::simulate(tiny_config(), a);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    sim::simulate(tiny_config(), b);
  }
  const std::size_t files = check_same_files(a, b);
  CHECK(files > 10);
  // A different seed changes the scans.
  const fs::path c = temp_path("test_dataset_seed");
  sim::SimulationConfig other = tiny_config();
  other.seed = 4;
  sim::simulate(other, c);
  CHECK(cli::read_text(a / "sensor/scans/000000.pcd") !=
        cli::read_text(c / "sensor/scans/000000.pcd"));
}

TEST_CASE("a failing simulation leaves nothing behind") {
  const fs::path dir = temp_path("test_dataset_failing");
  sim::SimulationConfig c = tiny_config();
  c.scene_file = fs::path(UGVREG_TEST_DATA_DIR) / "does_not_exist" / "scene.yaml";
  CHECK_THROWS(sim::simulate(c, dir));
  CHECK_FALSE(fs::exists(dir));
  c = tiny_config();
  c.changes.remove_ids = {"no_such_object"};
  CHECK_THROWS_WITH(sim::simulate(c, dir), Catch::Contains("no_such_object"));
  CHECK_FALSE(fs::exists(dir));
}

TEST_CASE("the PCD writer and reader agree field by field") {
  const fs::path dir = temp_path("test_dataset_pcd");
  fs::create_directories(dir);
  sim::LidarScan scan;
  scan.points.push_back({1.5f, -2.25f, 0.125f, 77.0f, 3, 0.0125f, 100, 2.0f, 4});
  scan.points.push_back({-10.0f, 20.0f, -1.0f, 255.0f, 31, 0.099f, 35999, 22.0f, 1});
  sim::write_pcd(dir / "a.pcd", scan);
  const localizer::PointCloud cloud = localizer::read_pcd(dir / "a.pcd");
  REQUIRE(cloud.points.size() == 2);
  CHECK(cloud.points[0] == Eigen::Vector3f(1.5f, -2.25f, 0.125f));
  CHECK(cloud.points[1] == Eigen::Vector3f(-10.0f, 20.0f, -1.0f));
  CHECK(cloud.intensity == std::vector<float>{77.0f, 255.0f});
  CHECK(cloud.ring == std::vector<std::uint16_t>{3, 31});
}

TEST_CASE("malformed dataset files give errors naming the file") {
  const fs::path dir = temp_path("test_dataset_malformed");
  fs::create_directories(dir);
  auto write = [&dir](const char* name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  const fs::path truncated =
      write("truncated.pcd",
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\n"
            "POINTS 10\nDATA binary\n0123456789");
  CHECK_THROWS_WITH(localizer::read_pcd(truncated),
                    Catch::Contains("truncated.pcd") && Catch::Contains("truncated"));
  const fs::path no_z = write(
      "no_z.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  CHECK_THROWS_WITH(localizer::read_pcd(no_z),
                    Catch::Contains("no_z.pcd") && Catch::Contains("'z'"));
  const fs::path compressed = write(
      "c.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary_compressed\n");
  CHECK_THROWS_WITH(localizer::read_pcd(compressed), Catch::Contains("binary_compressed"));
  CHECK_THROWS_WITH(localizer::read_pcd(dir / "missing.pcd"),
                    Catch::Contains("missing.pcd") && Catch::Contains("not found"));

  const fs::path tum_nan = write("nan.txt", "0 1 2 3 0 0 0 1\n1 nan 2 3 0 0 0 1\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_nan),
                    Catch::Contains("nan.txt") && Catch::Contains("line 2"));
  const fs::path tum_time = write("time.txt", "1 1 2 3 0 0 0 1\n0.5 1 2 3 0 0 0 1\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_time), Catch::Contains("increase"));
  const fs::path tum_quat = write("quat.txt", "1 1 2 3 0 0 0 2\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_quat), Catch::Contains("unit"));

  const fs::path map = write("map.yaml",
                             "format: ugvreg-map-1\nresolution_m: -1\norigin_x_m: 0\norigin_y_m: "
                             "0\nwidth_px: 2\nheight_px: 2\n");
  CHECK_THROWS_WITH(localizer::read_map_grid(map),
                    Catch::Contains("map.yaml") && Catch::Contains("resolution_m"));
  const fs::path bad_yaml = write("bad.yaml", "resolution_m: [1, 2\n");
  CHECK_THROWS_WITH(localizer::read_map_grid(bad_yaml),
                    Catch::Contains("bad.yaml") && Catch::Contains("malformed"));
  const fs::path image = write("image.png", "not a png");
  CHECK_THROWS_WITH(localizer::read_image(image, 1),
                    Catch::Contains("image.png") && Catch::Contains("readable"));
  CHECK_THROWS_WITH(localizer::Dataset::open(dir), Catch::Contains("sensor"));
}

// --- Real-log formats and hostile inputs ---------------------------------------------------
// Every reader must answer a corrupt or hostile file with a DatasetError naming the file and the
// problem, never another exception, a crash or a silently wrong result.

namespace {

// A scratch folder for the test cases below, removed when the program exits.
const fs::path& scratch() {
  static const fs::path dir = [] {
    const fs::path d = temp_path("test_dataset_hostile");
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

fs::path write_file(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  return file;
}

// Runs `read`; it must throw a DatasetError whose message names `file` and contains `what`.
template <typename Read>
void expect_error(Read read, const fs::path& file, const std::string& what) {
  std::string message;
  bool dataset_error = false;
  try {
    read();
  } catch (const localizer::DatasetError& e) {
    message = e.what();
    dataset_error = true;
  } catch (const std::exception& e) {
    message = std::string("another exception: ") + e.what();
  }
  INFO("expected a DatasetError naming " << file << " and '" << what << "', got: " << message);
  CHECK(dataset_error);
  CHECK(message.find(file.string()) != std::string::npos);
  CHECK(message.find(what) != std::string::npos);
}

struct TestPoint {
  float x, y, z, intensity;
  std::uint16_t ring;
  double t;
};

// Points with every field in use; point 3 has no return (NaN), as PCL writes it.
std::vector<TestPoint> test_points(std::size_t n) {
  std::vector<TestPoint> p;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 0.37 * static_cast<double>(i);
    p.push_back({static_cast<float>(12.0 * std::cos(a)), static_cast<float>(-7.5 * std::sin(a)),
                 static_cast<float>(0.01 * static_cast<double>(i) - 1.0),
                 static_cast<float>(i % 256), static_cast<std::uint16_t>(i % 32),
                 1e-5 * static_cast<double>(i)});
  }
  p[3].x = p[3].y = p[3].z = std::numeric_limits<float>::quiet_NaN();
  return p;
}

template <typename T>
void append(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

std::uint32_t as_u32(std::size_t n) { return static_cast<std::uint32_t>(n); }

// The PCD PCL writes for `points` (fields x y z intensity ring t), organised as width x height.
std::string pcd_bytes(const std::vector<TestPoint>& points, const std::string& data,
                      std::size_t width) {
  const std::size_t n = points.size();
  std::string out =
      "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity ring t\n"
      "SIZE 4 4 4 4 2 8\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH " +
      std::to_string(width) + "\nHEIGHT " + std::to_string(n / width) +
      "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) + "\nDATA " + data + "\n";
  if (data == "ascii") {
    char line[160];
    for (const TestPoint& p : points) {
      std::snprintf(line, sizeof line, "%.9g %.9g %.9g %.9g %u %.17g\n", static_cast<double>(p.x),
                    static_cast<double>(p.y), static_cast<double>(p.z),
                    static_cast<double>(p.intensity), static_cast<unsigned>(p.ring), p.t);
      out += line;
    }
  } else if (data == "binary") {
    for (const TestPoint& p : points) {
      append(out, p.x), append(out, p.y), append(out, p.z), append(out, p.intensity),
          append(out, p.ring), append(out, p.t);
    }
  } else {  // binary_compressed: all x, then all y, ..., LZF-compressed, after the two sizes
    std::string planes;
    for (const TestPoint& p : points) append(planes, p.x);
    for (const TestPoint& p : points) append(planes, p.y);
    for (const TestPoint& p : points) append(planes, p.z);
    for (const TestPoint& p : points) append(planes, p.intensity);
    for (const TestPoint& p : points) append(planes, p.ring);
    for (const TestPoint& p : points) append(planes, p.t);
    std::string lzf(planes.size() * 3 / 2 + 8, '\0');
    const unsigned int size =
        lzf_compress(planes.data(), as_u32(planes.size()), lzf.data(), as_u32(lzf.size()));
    REQUIRE(size > 0);
    REQUIRE(size < planes.size());
    append(out, std::uint32_t{size});
    append(out, as_u32(planes.size()));
    out.append(lzf.data(), size);
  }
  return out;
}

void check_same_cloud(const localizer::PointCloud& a, const localizer::PointCloud& b) {
  REQUIRE(a.points.size() == b.points.size());
  CHECK(a.points == b.points);
  CHECK(a.intensity == b.intensity);
  CHECK(a.ring == b.ring);
}

const char* const kHeader3 = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

}  // namespace

TEST_CASE("a binary_compressed PCD reads back equal to the same cloud in ascii and binary") {
  const std::vector<TestPoint> points = test_points(200);
  const fs::path dir = scratch() / "pcd_formats";
  const localizer::PointCloud ascii =
      localizer::read_pcd(write_file(dir / "ascii.pcd", pcd_bytes(points, "ascii", 200)));
  const localizer::PointCloud binary =
      localizer::read_pcd(write_file(dir / "binary.pcd", pcd_bytes(points, "binary", 200)));
  // Organised 50 x 4, as a PCL driver writes a cloud with NaN for rays without a return.
  const localizer::PointCloud compressed = localizer::read_pcd(
      write_file(dir / "compressed.pcd", pcd_bytes(points, "binary_compressed", 50)));
  REQUIRE(binary.points.size() == points.size() - 1);  // the NaN point is "no return"
  for (std::size_t i = 0, k = 0; i < points.size(); ++i) {
    if (i == 3) continue;
    CHECK(binary.points[k] == Eigen::Vector3f(points[i].x, points[i].y, points[i].z));
    CHECK(binary.intensity[k] == points[i].intensity);
    CHECK(binary.ring[k] == points[i].ring);
    ++k;
  }
  check_same_cloud(ascii, binary);
  check_same_cloud(compressed, binary);
}

TEST_CASE(
    "binary_compressed leaves padding fields out and keeps a field's COUNT elements together") {
  // FIELDS x y z _ normal ring: binary stores the 4 padding bytes per point; binary_compressed
  // (as PCL writes it) stores planes x, y, z, normal (3 floats per point), ring, without "_".
  const fs::path dir = scratch() / "pcd_padding";
  const std::size_t n = 64;
  const std::string header =
      "FIELDS x y z _ normal ring\nSIZE 4 4 4 4 4 2\nTYPE F F F F F U\nCOUNT 1 1 1 1 3 1\nWIDTH "
      "64\n"
      "HEIGHT 1\nPOINTS 64\nDATA ";
  std::string binary = header + "binary\n", planes;
  for (std::size_t i = 0; i < n; ++i) {
    const float v[7] = {
        static_cast<float>(i), -static_cast<float>(i) / 4, 0.5f, 99.0f, 0.0f, 0.6f, 0.8f};
    binary.append(reinterpret_cast<const char*>(v), sizeof v);
    append(binary, static_cast<std::uint16_t>(i % 32));
  }
  for (int field = 0; field < 3; ++field) {
    for (std::size_t i = 0; i < n; ++i)
      append(planes, field == 0   ? static_cast<float>(i)
                     : field == 1 ? -static_cast<float>(i) / 4
                                  : 0.5f);
  }
  for (std::size_t i = 0; i < n; ++i)
    append(planes, 0.0f), append(planes, 0.6f), append(planes, 0.8f);
  for (std::size_t i = 0; i < n; ++i) append(planes, static_cast<std::uint16_t>(i % 32));
  std::string lzf(planes.size() * 2, '\0');
  const unsigned int size =
      lzf_compress(planes.data(), as_u32(planes.size()), lzf.data(), as_u32(lzf.size()));
  REQUIRE(size > 0);
  std::string compressed = header + "binary_compressed\n";
  append(compressed, std::uint32_t{size});
  append(compressed, as_u32(planes.size()));
  compressed.append(lzf.data(), size);
  const localizer::PointCloud a = localizer::read_pcd(write_file(dir / "binary.pcd", binary));
  const localizer::PointCloud b =
      localizer::read_pcd(write_file(dir / "compressed.pcd", compressed));
  REQUIRE(a.points.size() == n);
  CHECK(a.points[9] == Eigen::Vector3f(9.0f, -2.25f, 0.5f));
  CHECK(a.ring[9] == 9);
  check_same_cloud(a, b);
}

TEST_CASE(
    "PCDs whose data disagrees with their header are rejected naming the file and the problem") {
  const fs::path dir = scratch() / "pcd_hostile";
  const std::vector<TestPoint> points = test_points(5);
  auto pcd = [&](const std::string& name, const std::string& bytes) {
    return write_file(dir / name, bytes);
  };
  auto rejects = [&](const std::string& name, const std::string& bytes, const std::string& what) {
    const fs::path f = pcd(name, bytes);
    expect_error([&] { (void)localizer::read_pcd(f); }, f, what);
  };
  // More data than the header says, and less.
  rejects("trailing.pcd", pcd_bytes(points, "binary", 5) + "xy",
          "PCD binary data has 2 bytes more than the header's 5 points x 26 bytes");
  rejects("short.pcd",
          pcd_bytes(points, "binary", 5).substr(0, pcd_bytes(points, "binary", 5).size() - 1),
          "PCD binary data is truncated");
  rejects("extra_line.pcd", pcd_bytes(points, "ascii", 5) + "1 2 3 4 5 6\n",
          "line 17: more PCD ascii data than the header's 5 points");
  const std::string ascii = pcd_bytes(points, "ascii", 5);
  rejects("missing_line.pcd", ascii.substr(0, ascii.rfind('\n', ascii.size() - 2) + 1),
          "PCD ascii data is truncated (4 of 5 points)");
  rejects("short_line.pcd",
          std::string(kHeader3) + "WIDTH 2\nPOINTS 2\nDATA ascii\n1.000 2.000 3.000\n4.000 5.000\n",
          "line 10: point 1 has 2 values, the header's fields 3");
  rejects("word.pcd", std::string(kHeader3) + "WIDTH 1\nDATA ascii\n1 2 abc\n",
          "line 8: 'abc' is not a number");
  // The header's own consistency.
  rejects("points.pcd", std::string(kHeader3) + "WIDTH 2\nHEIGHT 2\nPOINTS 5\nDATA ascii\n",
          "PCD POINTS (5) != WIDTH * HEIGHT (2 * 2)");
  rejects("negative.pcd", std::string(kHeader3) + "WIDTH -1\nDATA ascii\n",
          "PCD header line 6 (WIDTH): expected one whole number");
  rejects("twice.pcd", std::string(kHeader3) + "WIDTH 1\nWIDTH 1\nDATA ascii\n1 2 3\n",
          "(WIDTH): appears twice");
  rejects("type.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F X\nWIDTH 1\nDATA ascii\n1 2 3\n",
          "PCD field 'z': TYPE 'X' is not F, U or I");
  rejects("half.pcd", "FIELDS x y z\nSIZE 4 4 2\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
          "PCD field 'z': floating-point SIZE 2 is not supported");
  rejects("size3.pcd", "FIELDS x y z\nSIZE 4 4 3\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
          "PCD field 'z': SIZE '3' is not 1, 2, 4 or 8");
  rejects("count0.pcd",
          std::string(
              "FIELDS x y z i\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 0\nWIDTH 1\nDATA ascii\n"),
          "PCD field 'i': COUNT '0'");
  rejects("dup.pcd", "FIELDS x y z x\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nDATA ascii\n1 2 3 4\n",
          "PCD field 'x': appears twice in FIELDS");
  rejects("lz4.pcd", std::string(kHeader3) + "WIDTH 1\nDATA binary_lz4\n",
          "PCD DATA 'binary_lz4' is not supported");
  rejects("viewpoint.pcd",
          std::string(kHeader3) + "WIDTH 1\nVIEWPOINT 5 0 0 1 0 0 0\nDATA ascii\n1 2 3\n",
          "not the identity");
  rejects("no_data.pcd", "# " + std::string(1100000, 'a'),
          "no DATA line in the first 1048576 bytes");
  // Absurd sizes are refused before anything is allocated for them.
  rejects(
      "huge_binary.pcd",
      std::string(kHeader3) + "WIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\nDATA binary\n0123",
      "PCD binary data is truncated: the header's 4000000000 points x 12 bytes need 48000000000 "
      "bytes, the file has 4");
  rejects("huge_ascii.pcd", std::string(kHeader3) + "WIDTH 4000000000\nDATA ascii\n1 2 3\n",
          "PCD ascii data is truncated: the header's 4000000000 points of 3 values need more than "
          "the file's 6 bytes");
  rejects("huge_wh.pcd",
          std::string(kHeader3) + "WIDTH 4294967295\nHEIGHT 4294967295\nDATA binary\n",
          "PCD binary data is truncated");
  {
    std::string b = std::string(kHeader3) +
                    "WIDTH 357913941\nDATA binary_compressed\n";  // 4294967292 bytes uncompressed
    append(b, std::uint32_t{6}), append(b, std::uint32_t{4294967292u});
    b += "abcdef";
    rejects("huge_compressed.pcd", b, "6 LZF bytes cannot expand to 4294967292");
  }
  // binary_compressed sizes and data.
  const std::string good = pcd_bytes(test_points(40), "binary_compressed", 40);
  const std::size_t data_at = good.find("DATA binary_compressed\n") + 23;
  {
    std::string b = good;
    b[data_at + 4] = static_cast<char>(b[data_at + 4] + 1);  // uncompressed size off by one
    rejects("uncompressed.pcd", b,
            "PCD binary_compressed uncompressed size 1041 disagrees with the header's 40 points x "
            "26 bytes");
  }
  rejects("compressed_short.pcd", good.substr(0, good.size() - 3),
          "PCD binary_compressed data is truncated");
  rejects("compressed_trailing.pcd", good + "zz",
          "PCD binary_compressed data has 2 bytes after its");
  rejects("compressed_sizes.pcd", good.substr(0, data_at + 5),
          "PCD binary_compressed data is truncated (5 bytes; the two size words alone take 8)");
  {
    std::string b = good;
    for (std::size_t i = data_at + 8; i < b.size(); ++i)
      b[i] = static_cast<char>(0xE0);  // back references before the start
    rejects("corrupt.pcd", b, "PCD binary_compressed LZF data is corrupt");
  }
  // Values the cloud keeps.
  rejects("ring.pcd",
          "FIELDS x y z ring\nSIZE 4 4 4 4\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 70000\n",
          "PCD point 0: ring 70000 is not a whole number in 0..65535");
  rejects("far.pcd", std::string(kHeader3) + "WIDTH 1\nDATA ascii\n1e7 2 3\n",
          "PCD point 0: coordinate beyond");
  fs::create_directories(dir / "directory.pcd");
  expect_error([&] { (void)localizer::read_pcd(dir / "directory.pcd"); }, dir / "directory.pcd",
               "is not a regular file");
}

TEST_CASE("NaN points are dropped in every PCD format, finite data is kept exactly") {
  const fs::path dir = scratch() / "pcd_nan";
  const localizer::PointCloud a = localizer::read_pcd(write_file(
      dir / "a.pcd",
      std::string(kHeader3) + "WIDTH 3\nDATA ascii\n1.5 -2.25 0.125\nnan nan nan\n-10 20 -1\n"));
  REQUIRE(a.points.size() == 2);
  CHECK(a.points[0] == Eigen::Vector3f(1.5f, -2.25f, 0.125f));
  CHECK(a.points[1] == Eigen::Vector3f(-10.0f, 20.0f, -1.0f));
  CHECK(a.intensity.empty());
  CHECK(a.ring.empty());
  // A file that ends without a newline and an empty cloud are fine.
  CHECK(localizer::read_pcd(
            write_file(dir / "b.pcd", std::string(kHeader3) + "WIDTH 1\nDATA ascii\n1 2 3"))
            .points.size() == 1);
  CHECK(localizer::read_pcd(
            write_file(dir / "c.pcd", std::string(kHeader3) + "WIDTH 0\nDATA binary\n"))
            .points.empty());
}

namespace {

const char* const kCalibration =
    "format: ugvreg-calibration-1\n"
    "T_base_lidar: {translation_m: [0.0, 0.0, 0.85], rotation_xyzw: [0, 0, 0, 1]}\n"
    "T_base_camera: {translation_m: [0.35, 0, 0.7], rotation_xyzw: [0.5, -0.5, 0.5, -0.5]}\n"
    "camera: {model: pinhole, width_px: 688, height_px: 550, fx_px: 344, fy_px: 344, cx_px: 343.5, "
    "cy_px: 274.5}\n"
    "lidar: {model: HDL-32E, rotation_hz: 10}\n";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

const char* const kMapYaml =
    "format: ugvreg-map-1\nresolution_m: 0.5\norigin_x_m: 0\norigin_y_m: 20\nwidth_px: "
    "40\nheight_px: 40\n";

}  // namespace

TEST_CASE("calibration.yaml: the format tag and implausible values are errors") {
  const fs::path f = scratch() / "calibration" / "calibration.yaml";
  write_file(f, kCalibration);
  const localizer::Calibration good = localizer::read_calibration(f);
  REQUIRE(good.camera);
  CHECK(good.camera->width_px == 688);
  CHECK(good.lidar_rotation_hz == Approx(10.0));
  const std::vector<std::pair<std::string, std::string>> cases = {
      {replaced(kCalibration, "format: ugvreg-calibration-1\n", ""), "missing key 'format'"},
      {replaced(kCalibration, "ugvreg-calibration-1", "ugvreg-calibration-2"),
       "format is 'ugvreg-calibration-2', expected 'ugvreg-calibration-1'"},
      {replaced(kCalibration, "[0.0, 0.0, 0.85]", "[0.0, 0.0, 7.5]"),
       "T_base_lidar height (z, m) = 7.5 is outside the plausible range [-1, 5]"},
      {replaced(kCalibration, "[0.35, 0, 0.7]", "[12, 0, 0.7]"),
       "T_base_camera.translation_m is 12.0204 m from the base; a mount is within 10 m"},
      {replaced(kCalibration, "[0.0, 0.0, 0.85]", "[.nan, 0.0, 0.85]"),
       "T_base_lidar.translation_m is not finite"},
      {replaced(kCalibration, "rotation_xyzw: [0, 0, 0, 1]", "rotation_xyzw: [0, 0, 0, 1.01]"),
       "T_base_lidar quaternion is not unit length"},
      {replaced(kCalibration, "width_px: 688", "width_px: 0"),
       "camera.width_px = 0 is outside the plausible range [1, 10000]"},
      {replaced(kCalibration, "height_px: 550", "height_px: 12000"),
       "camera.height_px = 12000 is outside"},
      {replaced(kCalibration, "fx_px: 344", "fx_px: -344"),
       "camera.fx_px = -344 is outside the plausible range (0, 100000)"},
      {replaced(kCalibration, "fy_px: 344", "fy_px: 2e5"), "camera.fy_px = 200000 is outside"},
      {replaced(kCalibration, "cx_px: 343.5", "cx_px: 900"),
       "camera.cx_px (principal point within the image, 25 % margin) = 900"},
      {replaced(kCalibration, "cy_px: 274.5", "cy_px: -200"), "camera.cy_px"},
      {replaced(kCalibration, "model: pinhole", "model: fisheye"),
       "camera.model must be 'pinhole'"},
      {replaced(kCalibration, "rotation_hz: 10", "rotation_hz: 0.5"),
       "lidar.rotation_hz = 0.5 is outside the plausible range [1, 50]"},
      {replaced(kCalibration, "rotation_hz: 10", "rotation_hz: 100"), "lidar.rotation_hz = 100"},
      {replaced(kCalibration, "width_px: 688", "width_px: 1e9"),
       "key 'width_px' has the wrong type"},
      {replaced(kCalibration, "camera: {model", "camera: 3\nx: {model"),
       "'camera' must be a mapping"},
      {"just a string\n", "is not a YAML mapping"},
      {"", "is not a YAML mapping"},
      {"format: [1, 2\n", "malformed YAML"},
      {std::string(kCalibration) + "# " + std::string(1100000, 'x') + "\n",
       "bytes; a dataset YAML file may have at most 1048576"},
  };
  for (const auto& [text, what] : cases) {
    write_file(f, text);
    expect_error([&] { (void)localizer::read_calibration(f); }, f, what);
  }
  expect_error([&] { (void)localizer::read_calibration(f.parent_path() / "none.yaml"); },
               f.parent_path() / "none.yaml", "file not found");
}

TEST_CASE("map.yaml: the format tag and implausible grids are errors") {
  const fs::path f = scratch() / "map" / "map.yaml";
  write_file(f, kMapYaml);
  CHECK(localizer::read_map_grid(f).width_px == 40);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {replaced(kMapYaml, "format: ugvreg-map-1\n", ""), "missing key 'format'"},
      {replaced(kMapYaml, "ugvreg-map-1", "ugvreg-map-9"), "format is 'ugvreg-map-9'"},
      {replaced(kMapYaml, "resolution_m: 0.5", "resolution_m: 0.001"),
       "resolution_m = 0.001 is outside the plausible range [0.01, 10]"},
      {replaced(kMapYaml, "resolution_m: 0.5", "resolution_m: 11"), "resolution_m = 11 is outside"},
      {replaced(kMapYaml, "resolution_m: 0.5", "resolution_m: .nan"), "resolution_m is not finite"},
      {replaced(kMapYaml, "width_px: 40", "width_px: 0"),
       "width_px = 0 is outside the plausible range [1, 20000]"},
      {replaced(kMapYaml, "height_px: 40", "height_px: 20001"), "height_px = 20001 is outside"},
      {replaced(kMapYaml, "origin_x_m: 0", "origin_x_m: .inf"), "origin_x_m is not finite"},
      {replaced(kMapYaml, "origin_y_m: 20", "origin_y_m: north"),
       "key 'origin_y_m' has the wrong type"},
  };
  for (const auto& [text, what] : cases) {
    write_file(f, text);
    expect_error([&] { (void)localizer::read_map_grid(f); }, f, what);
  }
}

namespace {

// A minimal valid dataset (40 x 40 map, flat DEM, two frames, no camera) whose files a test
// case then breaks one at a time.
struct MiniDataset {
  fs::path dir;
  explicit MiniDataset(const std::string& name) : dir(scratch() / name) {
    fs::remove_all(dir);
    const fs::path s = dir / "sensor";
    write_file(s / "aerial/map.yaml", kMapYaml);
    write_file(s / "calibration.yaml",
               "format: ugvreg-calibration-1\nT_base_lidar: {translation_m: [0, 0, 0.8], "
               "rotation_xyzw: [0, 0, 0, 1]}\n");
    write_file(s / "frames.csv",
               "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1,0.5,scans/000001.pcd,\n");
    write_file(s / "slam.txt", "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1\n");
    write_file(s / "scans/000000.pcd", std::string(kHeader3) + "WIDTH 1\nDATA ascii\n1 2 3\n");
    REQUIRE(cv::imwrite((s / "aerial/orthophoto.png").string(),
                        cv::Mat(40, 40, CV_8UC3, cv::Scalar(90, 90, 90))));
    dem(cv::Mat(40, 40, CV_32F, cv::Scalar(0.0f)));
  }
  fs::path sensor(const std::string& file) const { return dir / "sensor" / file; }
  void dem(const cv::Mat& m) const { REQUIRE(cv::imwrite(sensor("aerial/dem.tiff").string(), m)); }
};

// An uncompressed float32 TIFF, written field by field, with a GDAL_NODATA tag (42113), which
// OpenCV cannot write; claimed_* may differ from the data's true size.
std::string tiff_with_nodata(const cv::Mat& dem, const std::string& nodata, int claimed_width,
                             int claimed_height) {
  struct Entry {
    std::uint16_t tag, type;
    std::uint32_t count, value;
  };
  const std::uint32_t data_bytes = as_u32(dem.total() * 4), text_at = 8, pixels_at = 8 + 64;
  std::vector<Entry> entries = {{256, 4, 1, static_cast<std::uint32_t>(claimed_width)},
                                {257, 4, 1, static_cast<std::uint32_t>(claimed_height)},
                                {258, 3, 1, 32},
                                {259, 3, 1, 1},
                                {262, 3, 1, 1},
                                {273, 4, 1, pixels_at},
                                {277, 3, 1, 1},
                                {278, 4, 1, static_cast<std::uint32_t>(dem.rows)},
                                {279, 4, 1, data_bytes},
                                {284, 3, 1, 1},
                                {339, 3, 1, 3},
                                {42113, 2, as_u32(nodata.size() + 1), text_at}};
  std::string out = "II";
  append(out, std::uint16_t{42});
  append(out, pixels_at + data_bytes);  // the directory follows the pixels
  std::string text = nodata;
  text.resize(64, '\0');
  out += text;
  out.append(reinterpret_cast<const char*>(dem.data), data_bytes);
  append(out, static_cast<std::uint16_t>(entries.size()));
  for (const Entry& e : entries)
    append(out, e.tag), append(out, e.type), append(out, e.count), append(out, e.value);
  append(out, std::uint32_t{0});
  return out;
}

}  // namespace

TEST_CASE("DEM NoData: NaN, -9999 and the GDAL_NODATA value become NaN, never a height") {
  const MiniDataset d("dem_nodata");
  cv::Mat dem(40, 40, CV_32F, cv::Scalar(1.25f));
  dem.at<float>(3, 4) = std::numeric_limits<float>::quiet_NaN();
  dem.at<float>(5, 6) = -9999.0f;
  d.dem(dem);
  const localizer::Dataset a = localizer::Dataset::open(d.dir);
  CHECK(std::isnan(a.aerial().dem_m.at<float>(3, 4)));
  CHECK(std::isnan(a.aerial().dem_m.at<float>(5, 6)));
  CHECK(a.aerial().dem_m.at<float>(5, 7) == 1.25f);
  CHECK(cv::countNonZero(a.aerial().dem_m == a.aerial().dem_m) == 40 * 40 - 2);

  // A GDAL_NODATA tag of -32767: those pixels are NoData (without the tag, an implausible height).
  dem.at<float>(7, 8) = -32767.0f;
  write_file(d.sensor("aerial/dem.tiff"), tiff_with_nodata(dem, "-32767", 40, 40));
  const localizer::Dataset b = localizer::Dataset::open(d.dir);
  CHECK(std::isnan(b.aerial().dem_m.at<float>(7, 8)));
  CHECK(std::isnan(b.aerial().dem_m.at<float>(3, 4)));
  CHECK(b.aerial().dem_m.at<float>(7, 9) == 1.25f);
  CHECK(cv::countNonZero(b.aerial().dem_m == b.aerial().dem_m) == 40 * 40 - 3);
  write_file(d.sensor("aerial/dem.tiff"), tiff_with_nodata(dem, " nan ", 40, 40));
  expect_error([&] { (void)localizer::Dataset::open(d.dir); }, d.sensor("aerial/dem.tiff"),
               "pixel (col 8, row 7) height -32767 m is not plausible");
}

TEST_CASE("a DEM of the wrong size, type or content is an error naming dem.tiff") {
  const MiniDataset d("dem_bad");
  const fs::path tiff = d.sensor("aerial/dem.tiff");
  auto rejects = [&](const std::string& what) {
    expect_error([&] { (void)localizer::Dataset::open(d.dir); }, tiff, what);
  };
  d.dem(cv::Mat(40, 30, CV_32F, cv::Scalar(0.0f)));
  rejects("is 30 x 40 px, map.yaml says 40 x 40 px");
  d.dem(cv::Mat(40, 40, CV_8U, cv::Scalar(0)));
  rejects("must be single-channel float32");
  cv::Mat dem(40, 40, CV_32F, cv::Scalar(0.0f));
  dem.at<float>(2, 1) = std::numeric_limits<float>::infinity();
  d.dem(dem);
  rejects("pixel (col 1, row 2) height inf m is not plausible");
  dem.at<float>(2, 1) = -3.4e38f;  // ArcGIS's NoData, here without a tag to say so
  d.dem(dem);
  rejects("pixel (col 1, row 2) height -3.4e+38 m is not plausible");
  d.dem(cv::Mat(40, 40, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN())));
  rejects("has no pixel with data (all NoData)");
  // A tiny file claiming a huge raster is refused from its header, before decoding.
  write_file(tiff,
             tiff_with_nodata(cv::Mat(40, 40, CV_32F, cv::Scalar(0.0f)), "-9999", 100000, 100000));
  rejects("is 100000 x 100000 px, map.yaml says 40 x 40 px");
  write_file(tiff, tiff_with_nodata(cv::Mat(40, 40, CV_32F, cv::Scalar(0.0f)), "none", 40, 40));
  rejects("GDAL_NODATA tag 'none' is not a number");
  write_file(tiff, "II*\0\xff\xff\xff\x7f" + std::string(16, '\0'));
  rejects("malformed TIFF");
  REQUIRE(cv::imwrite(d.sensor("aerial/orthophoto.png").string(),
                      cv::Mat(41, 40, CV_8UC3, cv::Scalar(0, 0, 0))));
  expect_error([&] { (void)localizer::Dataset::open(d.dir); }, d.sensor("aerial/orthophoto.png"),
               "is 40 x 41 px, map.yaml says 40 x 40 px");
}

TEST_CASE("frames.csv and slam.txt: bad rows are errors naming the file and the line") {
  const MiniDataset d("frames_slam");
  const fs::path csv = d.sensor("frames.csv"), slam = d.sensor("slam.txt");
  REQUIRE(localizer::Dataset::open(d.dir).frames().size() == 2);
  const std::string header = "index,t_s,scan,image\n", row0 = "0,0.0,scans/000000.pcd,\n";
  const std::vector<std::pair<std::string, std::string>> frames_cases = {
      {"index,time,scan\n" + row0, "first line must be the header 'index,t_s,scan,image'"},
      {header + row0 + "1,0.5,scans/000001.pcd\n",
       "line 3: expected 4 columns 'index,t_s,scan,image', found 3"},
      {header + row0 + "1,0.5,scans/000001.pcd,,\n", "line 3: expected 4 columns"},
      {header + row0 + "1x,0.5,scans/000001.pcd,\n", "line 3: index '1x' is not a whole number"},
      {header + row0 + "-1,0.5,scans/000001.pcd,\n", "line 3: index '-1'"},
      {header + row0 + "1,0.5s,scans/000001.pcd,\n", "line 3: t_s '0.5s' is not a number"},
      {header + row0 + "1,nan,scans/000001.pcd,\n", "line 3: t_s is not finite"},
      {header + row0 + "1,0.0,scans/000001.pcd,\n", "line 3: t_s 0 does not increase (previous 0)"},
      {header + row0 + "0,0.5,scans/000001.pcd,\n", "line 3: index 0 does not increase"},
      {header + row0 + "1,0.5,/etc/passwd,\n",
       "line 3: path '/etc/passwd' must be relative to sensor/"},
      {header, "no frames"},
  };
  for (const auto& [text, what] : frames_cases) {
    write_file(csv, text);
    expect_error([&] { (void)localizer::Dataset::open(d.dir); }, csv, what);
  }
  // An empty scan cell is a frame without a scan (a LiDAR blackout): listed, loaded without one.
  write_file(csv, header + row0 + "1,0.5,,\n");
  {
    const localizer::Dataset blackout = localizer::Dataset::open(d.dir);
    REQUIRE(blackout.frames().size() == 2);
    CHECK(blackout.frames()[1].scan.empty());
    const localizer::SensorFrame f = blackout.load_frame(1);
    CHECK_FALSE(f.scan.has_value());
    CHECK(f.index == 1);
    CHECK(blackout.load_frame(0).scan.has_value());
    expect_error([&] { (void)blackout.load_scan(1); }, csv, "line 3 names no scan");
  }
  write_file(csv, header + row0 + "1,0.5,scans/000001.pcd,\n");
  const std::vector<std::pair<std::string, std::string>> slam_cases = {
      {"0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1 7\n",
       "line 2: expected 8 values 't x y z qx qy qz qw', found 9"},
      {"0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0\n", "line 2: expected 8 values"},
      {"0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1x\n", "line 2: '1x' is not a finite number"},
      {"0 0 0 0 0 0 0 1\n0.5 inf 0 0 0 0 0 1\n", "line 2: 'inf' is not a finite number"},
      {"0 0 0 0 0 0 0 1\n# comment\n0 1 0 0 0 0 0 1\n",
       "line 3: timestamps must increase (0 after 0)"},
      {"0 0 0 0 0 0 0 1\n", "has 1 poses for 2 frames"},
      {"0 0 0 0 0 0 0 1\n0.7 1 0 0 0 0 0 1\n",
       "pose 1 is not at its frame's time (frames.csv line 3)"},
  };
  for (const auto& [text, what] : slam_cases) {
    write_file(slam, text);
    expect_error([&] { (void)localizer::Dataset::open(d.dir); }, slam, what);
  }
  fs::remove(slam);
  expect_error([&] { (void)localizer::Dataset::open(d.dir); }, slam, "file not found");
  fs::remove(csv);
  expect_error([&] { (void)localizer::Dataset::open(d.dir); }, csv, "file not found");
}

TEST_CASE("a missing scan names frames.csv's line, an image must have the camera's size") {
  const MiniDataset d("missing_scan");
  const localizer::Dataset a = localizer::Dataset::open(d.dir);
  CHECK(a.load_scan(0).points.size() == 1);
  expect_error([&] { (void)a.load_scan(1); }, d.sensor("scans/000001.pcd"),
               "file not found (named on frames.csv line 3)");

  write_file(d.sensor("calibration.yaml"), kCalibration);
  write_file(d.sensor("frames.csv"),
             "index,t_s,scan,image\n0,0.0,scans/000000.pcd,images/0.png\n1,0.5,scans/"
             "000000.pcd,images/1.png\n");
  fs::create_directories(d.sensor("images"));
  REQUIRE(cv::imwrite(d.sensor("images/0.png").string(),
                      cv::Mat(550, 688, CV_8UC3, cv::Scalar(1, 2, 3))));
  REQUIRE(cv::imwrite(d.sensor("images/1.png").string(),
                      cv::Mat(550, 600, CV_8UC3, cv::Scalar(1, 2, 3))));
  const localizer::Dataset b = localizer::Dataset::open(d.dir);
  CHECK(b.load_image(0).size() == cv::Size(688, 550));
  expect_error([&] { (void)b.load_image(1); }, d.sensor("images/1.png"),
               "is 600 x 550 px, calibration.yaml's camera says 688 x 550 px");
}

// --- Names, limits and the YAML the simulator writes (docs/SCENARIOS.md "Limits") -------------

TEST_CASE("a scenario name with YAML syntax and a newline round-trips through dataset.yaml") {
  const fs::path dir = temp_path("test_dataset_odd_name");
  sim::SimulationConfig c = tiny_config();
  c.name = "site A: run #1 'quoted' \"double\"\n- second line: {x} [y] & *z %";
  sim::simulate(c, dir);
  const YAML::Node meta = YAML::LoadFile((dir / "dataset.yaml").string());
  CHECK(meta["format"].as<std::string>() == "ugvreg-dataset-1");
  CHECK(meta["scenario"].as<std::string>() == c.name);
  CHECK(meta["seed"].as<std::uint64_t>() == 3);
  CHECK(meta["frames"].as<std::size_t>() >= 4);
  // Every YAML file of the dataset parses, and the localizer reads the dataset.
  for (const char* f :
       {"sensor/calibration.yaml", "sensor/aerial/map.yaml", "truth/changes.yaml"}) {
    INFO(f);
    CHECK_NOTHROW(YAML::LoadFile((dir / f).string()));
  }
  const YAML::Node changes = YAML::LoadFile((dir / "truth/changes.yaml").string());
  CHECK(changes["structural"].size() == 2);  // one moved, one added
  CHECK(localizer::Dataset::open(dir).frames().size() == meta["frames"].as<std::size_t>());
  // An ordinary name stays a plain word, as before the emitter.
  const fs::path plain = temp_path("test_dataset_plain_name");
  sim::simulate(tiny_config(), plain);
  CHECK(cli::read_text(plain / "dataset.yaml")
            .rfind("format: ugvreg-dataset-1\nscenario: tiny\nseed: 3\nframes: ", 0) == 0);
  c.robot.render_camera = false;  // only dataset.yaml matters below
  c.street_route_length_m = 2.0;
  for (const char* word : {"true", "null", "123", "-", ""}) {
    c.name = word;
    INFO(word);
    const fs::path d = temp_path("test_dataset_word_name");
    sim::simulate(c, d);
    CHECK(YAML::LoadFile((d / "dataset.yaml").string())["scenario"].as<std::string>() == word);
  }
}

TEST_CASE("object ids that need quoting survive truth/changes.yaml") {
  // The courtyard with its car renamed to an id full of YAML syntax, removed by the changes.
  const fs::path site = temp_path("test_dataset_odd_id_scene");
  fs::copy(fs::path(UGVREG_SOURCE_DIR) / "scenes" / "courtyard", site, fs::copy_options::recursive);
  std::string yaml = cli::read_text(site / "scene.yaml");
  yaml.replace(yaml.find("id: \"car_0\""), 11, "id: \"car: #0 'x'\"");
  std::ofstream(site / "scene.yaml", std::ios::trunc) << yaml;
  sim::SimulationConfig c = tiny_config();
  c.scene_file = site / "scene.yaml";
  c.waypoints_m = {{3.0, 3.5}, {20.0, 3.5}};
  c.changes = {};
  c.changes.remove_ids = {"car: #0 'x'"};
  const fs::path dir = temp_path("test_dataset_odd_id");
  sim::simulate(c, dir);
  const YAML::Node changes = YAML::LoadFile((dir / "truth/changes.yaml").string());
  REQUIRE(changes["structural"].size() == 1);
  CHECK(changes["structural"][0]["kind"].as<std::string>() == "removed");
  CHECK(changes["structural"][0]["id"].as<std::string>() == "car: #0 'x'");
}

TEST_CASE(
    "limits: long routes, many frames, huge maps and images, waypoints off the site are refused up "
    "front") {
  struct Case {
    const char* what;
    std::function<void(sim::SimulationConfig&)> edit;
    const char* key;
  };
  const std::vector<Case> cases{
      {"1e9 m of streets", [](sim::SimulationConfig& c) { c.street_route_length_m = 1e9; },
       "route.streets.length_m"},
      {"4294967296 m of streets",
       [](sim::SimulationConfig& c) { c.street_route_length_m = 4294967296.0; },
       "route.streets.length_m"},
      {"a 60 km polyline",
       [](sim::SimulationConfig& c) {
         c.generator.size_m = 5000.0f;
         c.generator.ground_cell_m = 2.0f;
         c.aerial_resolution_m = 1.0;
         for (int i = 0; i < 13; ++i) c.waypoints_m.emplace_back(i % 2 ? 4999.0 : 1.0, 100.0 * i);
       },
       "route.waypoints_m"},
      {"600001 frames", [](sim::SimulationConfig& c) { c.speed_mps = 1e-5; },
       "frames: the route gives 600001 frames"},
      {"a waypoint off the site",
       [](sim::SimulationConfig& c) {
         c.waypoints_m = {{10, 10}, {20, 10}, {500, 10}};
       },
       "route.waypoints_m[2] (500, 10) lies outside the site [0, 90] x [0, 90]"},
      {"a NaN waypoint",
       [](sim::SimulationConfig& c) {
         c.waypoints_m = {{10, 10}, {NAN, 10}};
       },
       "route.waypoints_m[1] is not finite"},
      {"a 100000 px map",
       [](sim::SimulationConfig& c) {
         c.generator.size_m = 5000.0f;
         c.generator.ground_cell_m = 2.0f;
         c.aerial_resolution_m = 0.05;
       },
       "aerial.resolution_m"},
      {"a camera 100000 px wide",
       [](sim::SimulationConfig& c) { c.robot.camera.width_px = 100000; }, "camera.width_px"},
      {"a camera 1 px high", [](sim::SimulationConfig& c) { c.robot.camera.height_px = 1; },
       "camera.height_px"},
      {"a 1 km LiDAR range", [](sim::SimulationConfig& c) { c.lidar.max_range_m = 1000.0f; },
       "lidar.max_range_m"},
      {"10 m of range noise", [](sim::SimulationConfig& c) { c.lidar.range_noise_sigma_m = 10.0f; },
       "lidar.range_noise_sigma_m"},
      {"10^9 new obstacles", [](sim::SimulationConfig& c) { c.changes.add_count = 1000000000; },
       "changes.add"},
      {"10^5 generated vehicles",
       [](sim::SimulationConfig& c) { c.generator.num_vehicles = 100000; },
       "scene.generate.num_vehicles"},
      {"a corner radius of 1 km", [](sim::SimulationConfig& c) { c.corner_radius_m = 1000.0; },
       "route.corner_radius_m"},
  };
  for (const Case& k : cases) {
    INFO(k.what);
    sim::SimulationConfig c = tiny_config();
    k.edit(c);
    std::string why;
    CHECK_FALSE(c.IsValid(&why));
    CHECK_THAT(why, Catch::Contains(k.key));
    const fs::path dir = temp_path("test_dataset_limits");
    CHECK_THROWS_WITH(sim::simulate(c, dir), Catch::Contains(k.key));
    CHECK_FALSE(fs::exists(dir));
  }
  // At the limits themselves the config is valid.
  sim::SimulationConfig c = tiny_config();
  c.street_route_length_m = sim::kMaxRouteLength_m;
  c.speed_mps = 10.0;
  c.frame_period_s = 5.0;
  c.robot.camera =
      sim::PinholeCamera::from_hfov(sim::kMaxImageSide_px, sim::kMinImageSide_px, 90.0);
  c.lidar.max_range_m = sim::kMaxLidarRange_m;
  std::string why;
  CHECK(c.IsValid(&why));
  c.street_route_length_m =
      6249.9375;  // 99999 periods of 1/16 s at 1 m/s: exactly kMaxFrames frames
  c.speed_mps = 1.0;
  c.frame_period_s = 0.0625;
  CHECK(c.planned_frames() == sim::kMaxFrames);
  CHECK(c.IsValid(&why));
  c.street_route_length_m = 6250.0;
  CHECK_FALSE(c.IsValid(&why));
  CHECK_THAT(why, Catch::Contains("100001 frames"));
}

TEST_CASE("waypoints outside a scene file's bounds are refused naming the waypoint and the scene") {
  sim::SimulationConfig c = tiny_config();
  c.scene_file = fs::path(UGVREG_SOURCE_DIR) / "scenes" / "courtyard" / "scene.yaml";
  c.waypoints_m = {{3.0, 3.5}, {30.0, 3.5}};
  c.changes = {};
  std::string why;
  CHECK(c.IsValid(&why));  // the site is known only once the scene file is read
  const fs::path dir = temp_path("test_dataset_off_scene");
  CHECK_THROWS_WITH(
      sim::simulate(c, dir),
      Catch::Contains("route.waypoints_m[1] (30, 3.5) lies outside the site [0, 24] x [0, 24]") &&
          Catch::Contains(c.scene_file.string()));
  CHECK_FALSE(fs::exists(dir));
}
