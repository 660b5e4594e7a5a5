// The simulator and the localizer meet only through a dataset on disk: what sim writes, the
// localizer's reader must read back exactly, and the same scenario + seed must give the same
// bytes whatever the thread count.
#include <catch2/catch.hpp>

#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <tbb/global_control.h>
#include <unistd.h>

#include "localizer/dataset.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/simulate.hpp"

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

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("ugvreg_test_dataset_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

std::string bytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("a simulated dataset reads back through the localizer's reader") {
  const fs::path dir = temp_dir("roundtrip");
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
    CHECK(fs::file_size(dir / "truth/labels" / d.frames()[k].scan.stem().concat(".label")) == 4 * cloud.points.size());
    CHECK(d.load_image(k).size() == cv::Size(160, 128));
  }
  CHECK(points == summary.num_points);
  CHECK(fs::exists(dir / "truth/aerial/labels.png"));
  CHECK(fs::exists(dir / "truth/aerial/overview.png"));
  CHECK(bytes(dir / "truth/changes.yaml").find("kind: moved") != std::string::npos);
  CHECK(bytes(dir / "truth/changes.yaml").find("kind: added") != std::string::npos);
  // No partial folders are left beside the dataset.
  for (const auto& e : fs::directory_iterator(dir.parent_path()))
    CHECK(e.path().filename().string().find(".ugvreg_test_dataset_roundtrip.partial") == std::string::npos);
}

TEST_CASE("LiDAR points projected with the calibration see the class of their own true label") {
  const fs::path dir = temp_dir("projection");
  sim::SimulationConfig c = tiny_config();
  c.robot.camera = sim::PinholeCamera::from_hfov(344, 275, 90.0);
  c.lidar.range_noise_sigma_m = 0.0f;
  sim::simulate(c, dir);
  const localizer::Dataset d = localizer::Dataset::open(dir);
  const localizer::PinholeIntrinsics& k = *d.calibration().camera;
  const Eigen::Isometry3d T_camera_lidar = d.calibration().T_base_camera.inverse() * d.calibration().T_base_lidar;
  std::size_t projected = 0, agree = 0;
  for (std::size_t f = 0; f < d.frames().size(); ++f) {
    const localizer::PointCloud cloud = d.load_scan(f);
    const std::string stem = d.frames()[f].scan.stem().string();
    const cv::Mat truth = cv::imread((dir / "truth/images" / (stem + "_label.png")).string(), cv::IMREAD_GRAYSCALE);
    std::ifstream in(dir / "truth/labels" / (stem + ".label"), std::ios::binary);
    std::vector<std::uint32_t> labels(cloud.points.size());
    in.read(reinterpret_cast<char*>(labels.data()), static_cast<std::streamsize>(labels.size() * 4));
    for (std::size_t i = 0; i < cloud.points.size(); ++i) {
      const Eigen::Vector3d p = T_camera_lidar * cloud.points[i].cast<double>();
      if (p.z() < 0.5) continue;
      const int u = static_cast<int>(std::lround(k.fx_px * p.x() / p.z() + k.cx_px));
      const int v = static_cast<int>(std::lround(k.fy_px * p.y() / p.z() + k.cy_px));
      if (u < 0 || v < 0 || u >= truth.cols || v >= truth.rows) continue;
      ++projected;
      agree += truth.at<std::uint8_t>(v, u) == (labels[i] & 0xFFFFu);
    }
  }
  REQUIRE(projected > 1000);
  INFO(agree << " of " << projected << " projected points agree");
  // Disagreements are only at class boundaries (a ray grazing an edge, the 1.2 px of pixel
  // rounding) and where the camera and the LiDAR, 15 cm apart, see past different edges.
  CHECK(static_cast<double>(agree) / static_cast<double>(projected) >= 0.95);
}

TEST_CASE("same scenario and seed give a byte-identical dataset for 1 and 2 threads") {
  const fs::path a = temp_dir("threads1"), b = temp_dir("threads2");
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    sim::simulate(tiny_config(), a);
  }
  {
    tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
    sim::simulate(tiny_config(), b);
  }
  std::size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), a);
    INFO(rel);
    REQUIRE(fs::exists(b / rel));
    CHECK(bytes(e.path()) == bytes(b / rel));
    ++files;
  }
  CHECK(files > 10);
  // A different seed changes the scans.
  const fs::path c = temp_dir("seed");
  sim::SimulationConfig other = tiny_config();
  other.seed = 4;
  sim::simulate(other, c);
  CHECK(bytes(a / "sensor/scans/000000.pcd") != bytes(c / "sensor/scans/000000.pcd"));
}

TEST_CASE("a failing simulation leaves nothing behind") {
  const fs::path dir = temp_dir("failing");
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
  const fs::path dir = temp_dir("pcd");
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
  const fs::path dir = temp_dir("malformed");
  fs::create_directories(dir);
  auto write = [&dir](const char* name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  const fs::path truncated = write("truncated.pcd",
                                   "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 10\nHEIGHT 1\n"
                                   "POINTS 10\nDATA binary\n0123456789");
  CHECK_THROWS_WITH(localizer::read_pcd(truncated), Catch::Contains("truncated.pcd") && Catch::Contains("truncated"));
  const fs::path no_z = write("no_z.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  CHECK_THROWS_WITH(localizer::read_pcd(no_z), Catch::Contains("no_z.pcd") && Catch::Contains("'z'"));
  const fs::path compressed = write("c.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary_compressed\n");
  CHECK_THROWS_WITH(localizer::read_pcd(compressed), Catch::Contains("binary_compressed"));
  CHECK_THROWS_WITH(localizer::read_pcd(dir / "missing.pcd"), Catch::Contains("missing.pcd") && Catch::Contains("not found"));

  const fs::path tum_nan = write("nan.txt", "0 1 2 3 0 0 0 1\n1 nan 2 3 0 0 0 1\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_nan), Catch::Contains("nan.txt") && Catch::Contains("line 2"));
  const fs::path tum_time = write("time.txt", "1 1 2 3 0 0 0 1\n0.5 1 2 3 0 0 0 1\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_time), Catch::Contains("increase"));
  const fs::path tum_quat = write("quat.txt", "1 1 2 3 0 0 0 2\n");
  CHECK_THROWS_WITH(localizer::read_tum(tum_quat), Catch::Contains("unit"));

  const fs::path map = write("map.yaml", "format: ugvreg-map-1\nresolution_m: -1\norigin_x_m: 0\norigin_y_m: 0\nwidth_px: 2\nheight_px: 2\n");
  CHECK_THROWS_WITH(localizer::read_map_grid(map), Catch::Contains("map.yaml") && Catch::Contains("resolution_m"));
  const fs::path bad_yaml = write("bad.yaml", "resolution_m: [1, 2\n");
  CHECK_THROWS_WITH(localizer::read_map_grid(bad_yaml), Catch::Contains("bad.yaml") && Catch::Contains("malformed"));
  const fs::path image = write("image.png", "not a png");
  CHECK_THROWS_WITH(localizer::read_image(image, 1), Catch::Contains("image.png") && Catch::Contains("readable"));
  CHECK_THROWS_WITH(localizer::Dataset::open(dir), Catch::Contains("sensor"));
}
