// ROS 2 bags (docs/INTEROP.md, "ROS 2 bags (MCAP)"): our MCAP writer and reader, the CDR
// messages against hand-computed bytes, export-mcap -> import-mcap on a simulated dataset (scans,
// images, trajectories, calibration and localization identical), a bag whose CDR the test writes
// byte by byte as a driver stack would, which imports and localizes, and malformed bags and
// inputs that must fail with a clear message and leave nothing behind. The independent reader
// (@mcap/core) is the ctest entry mcap:independent-reader (tests/mcap_check/run.sh).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "cli.hpp"
#include "localizer/dataset.hpp"
#include "mcap.hpp"
#include "ros_msgs.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace ugvreg;
using cli::read_text;
using cli::write;

namespace {

const fs::path kRoot = temp_path("test_mcap");

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// `ugvreg simulate` of a tiny scenario (60 m site, 3 waypoints, small camera): DIR/tiny.yaml,
// dataset DIR/ds.
void simulate_tiny(const fs::path& dir) {
  const fs::path scenario = write(
      dir / "tiny.yaml",
      "format: ugvreg-scenario-1\nname: tiny\nseed: 1\n"
      "scene:\n  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}\n"
      "route:\n  waypoints_m: [[14, 30], [30, 30], [30, 42]]\n  speed_mps: 2.0\nframes: {period_s: "
      "1.0}\n"
      "camera: {width_px: 160, height_px: 120, hfov_deg: 90}\nlocalizer: {num_particles: 200}\n");
  REQUIRE(cli::run("simulate --scenario " + q(scenario) + " --out " + q(dir / "ds")).exit_code ==
          0);
}

// --- a byte-level CDR writer of the test's own (XCDR1 little-endian, as rosbag2 records) ------
struct Cdr {
  std::string b{"\x00\x01\x00\x00", 4};
  void pad(std::size_t n) {
    while ((b.size() - 4) % n) b.push_back('\0');
  }
  template <class T>
  Cdr& v(T x) {
    pad(sizeof(T));
    b.append(reinterpret_cast<const char*>(&x), sizeof(T));
    return *this;
  }
  Cdr& str(const std::string& s) {
    v<std::uint32_t>(static_cast<std::uint32_t>(s.size() + 1));
    b += s;
    b.push_back('\0');
    return *this;
  }
  Cdr& header(std::int64_t ns, const std::string& frame) {
    v<std::int32_t>(static_cast<std::int32_t>(ns / 1000000000))
        .v<std::uint32_t>(static_cast<std::uint32_t>(ns % 1000000000));
    return str(frame);
  }
  Cdr& u8(std::uint8_t x) {
    b.push_back(static_cast<char>(x));
    return *this;
  }
};

constexpr std::int64_t kT0 = 1700000000LL * 1000000000LL;

// A 12 m square room of walls seen from (dx, 0): the driver's padded layout x y z _ intensity
// ring _ time (32 bytes), organised in 2 rows of which the second is all no-returns (NaN).
std::string room_cloud(std::int64_t ns, double dx, std::size_t* points) {
  std::vector<std::array<float, 3>> xyz;
  for (int i = 0; i < 720; ++i) {
    const double a = i * M_PI / 360.0, c = std::cos(a), s = std::sin(a);
    // The robot is at (dx, 0) in the room's frame; the ray hits a wall of the square |x|,|y| = 6.
    const double tx = c > 0   ? (6 - dx) / c
                      : c < 0 ? (-6 - dx) / c
                              : 1e9,
                 ty = s != 0 ? 6 / std::abs(s) : 1e9;
    const double t = std::min(tx, ty);
    for (double z : {-0.6, 0.4, 1.4, 2.4})
      xyz.push_back({static_cast<float>(t * c), static_cast<float>(t * s), static_cast<float>(z)});
  }
  const std::size_t width = xyz.size();
  std::string data(2 * width * 32, '\0');
  const float nan = std::nanf("");
  for (std::size_t k = 0; k < 2 * width; ++k) {
    char* p = data.data() + 32 * k;
    const float x = k < width ? xyz[k][0] : nan, y = k < width ? xyz[k][1] : nan,
                z = k < width ? xyz[k][2] : nan;
    const float intensity = static_cast<float>(k % 200),
                time = static_cast<float>(k % width) * 1e-4f;
    const std::uint16_t ring = static_cast<std::uint16_t>(k % 32);
    std::memcpy(p, &x, 4), std::memcpy(p + 4, &y, 4), std::memcpy(p + 8, &z, 4);
    std::memcpy(p + 16, &intensity, 4), std::memcpy(p + 20, &ring, 2),
        std::memcpy(p + 24, &time, 4);
  }
  Cdr c;
  c.header(ns, "velodyne").v<std::uint32_t>(2).v<std::uint32_t>(static_cast<std::uint32_t>(width));
  c.v<std::uint32_t>(6);
  const std::pair<const char*, std::pair<std::uint32_t, std::uint8_t>> fields[] = {
      {"x", {0, 7}},          {"y", {4, 7}},     {"z", {8, 7}},
      {"intensity", {16, 7}}, {"ring", {20, 4}}, {"time", {24, 7}}};
  for (const auto& [name, f] : fields)
    c.str(name).v<std::uint32_t>(f.first).u8(f.second).v<std::uint32_t>(1);
  c.u8(0).v<std::uint32_t>(32).v<std::uint32_t>(static_cast<std::uint32_t>(32 * width));
  c.v<std::uint32_t>(static_cast<std::uint32_t>(data.size()));
  c.b += data;
  c.u8(0);  // is_dense: false (the NaN row)
  *points = width;
  return c.b;
}

std::string odometry(std::int64_t ns, double x) {
  Cdr c;
  c.header(ns, "odom").str("base_link");
  for (double v : {x, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0}) c.v<double>(v);
  for (int i = 0; i < 36 + 6 + 36; ++i) c.v<double>(0.0);
  return c.b;
}

std::string tf_message(
    std::int64_t ns,
    const std::vector<std::tuple<std::string, std::string, std::array<double, 7>>>& ts) {
  Cdr c;
  c.v<std::uint32_t>(static_cast<std::uint32_t>(ts.size()));
  for (const auto& [parent, child, v] : ts) {
    c.header(ns, parent).str(child);
    for (double x : v) c.v<double>(x);
  }
  return c.b;
}

std::string rgb_image(std::int64_t ns, int w, int h) {
  Cdr c;
  c.header(ns, "cam_optical")
      .v<std::uint32_t>(static_cast<std::uint32_t>(h))
      .v<std::uint32_t>(static_cast<std::uint32_t>(w))
      .str("rgb8")
      .u8(0);
  c.v<std::uint32_t>(static_cast<std::uint32_t>(3 * w));
  std::string data(static_cast<std::size_t>(3 * w * h), '\0');
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<char>((i * 7) % 251);
  c.v<std::uint32_t>(static_cast<std::uint32_t>(data.size()));
  c.b += data;
  return c.b;
}

std::string camera_info(std::int64_t ns, int w, int h) {
  Cdr c;
  c.header(ns, "cam_optical")
      .v<std::uint32_t>(static_cast<std::uint32_t>(h))
      .v<std::uint32_t>(static_cast<std::uint32_t>(w))
      .str("plumb_bob");
  c.v<std::uint32_t>(5);
  for (int i = 0; i < 5; ++i) c.v<double>(0.0);
  for (double v : {40.0, 0.0, 31.5, 0.0, 40.0, 23.5, 0.0, 0.0, 1.0}) c.v<double>(v);
  for (double v : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) c.v<double>(v);
  for (double v : {40.0, 0.0, 31.5, 0.0, 0.0, 40.0, 23.5, 0.0, 0.0, 0.0, 1.0, 0.0}) c.v<double>(v);
  for (int i = 0; i < 6; ++i) c.v<std::uint32_t>(0);
  c.u8(0);
  return c.b;
}

struct DriverBag {
  bool lidar = true, odom = true, tf_static = true, camera = true;
  std::string lidar_encoding = "cdr";
  char encapsulation = '\x01';  // of the scans
  mcap::Compression compression = mcap::Compression::kZstd;
};

// A bag as a robot records it: 10 Hz scans, 20 Hz odometry (scans between two of them), a
// 15 Hz raw rgb8 camera with its CameraInfo, tf_static with a chain base_link -> mount -> velodyne.
fs::path driver_bag(const fs::path& file, const DriverBag& o = {}) {
  fs::create_directories(file.parent_path());
  mcap::WriterOptions options;
  options.compression = o.compression;
  options.chunk_size = 256 * 1024;
  options.library = "test_mcap driver bag";
  mcap::Writer w(file, options);
  auto channel = [&](const char* topic, const char* type, const std::string& encoding = "cdr") {
    return w.add_channel(w.add_schema(type, "ros2msg", ros::ros2msg_schema(type)), topic, encoding,
                         {{"offered_qos_profiles", "- history: 3\n  depth: 0\n"}});
  };
  const auto ch_static = channel("/tf_static", ros::kTFMessage);
  const auto ch_scan = channel("/velodyne_points", ros::kPointCloud2, o.lidar_encoding);
  const auto ch_odom = channel("/odom", ros::kOdometry);
  const auto ch_image = channel("/camera/image_raw", ros::kImage);
  const auto ch_info = channel("/camera/camera_info", ros::kCameraInfo);
  auto put = [&](std::uint16_t ch, std::int64_t ns, const std::string& data) {
    w.write_message(ch, static_cast<std::uint64_t>(ns), static_cast<std::uint64_t>(ns), data);
  };
  if (o.tf_static)
    put(ch_static, kT0,
        tf_message(kT0, {{"base_link", "mount", {0.1, 0, 0.3, 0, 0, 0, 1}},
                         {"mount", "velodyne", {0, 0, 0.5, 0, 0, 0, 1}},
                         {"base_link", "cam_optical", {0.2, 0, 0.6, 0.5, -0.5, 0.5, -0.5}}}));
  for (int k = 0; k <= 80; ++k) {
    const std::int64_t ns = kT0 + k * 50000000LL;
    if (o.odom) put(ch_odom, ns, odometry(ns, 0.005 * k));
    if (o.camera && k % 4 == 0) {
      put(ch_image, ns + 1000000, rgb_image(ns + 1000000, 64, 48));
      put(ch_info, ns + 1000000, camera_info(ns + 1000000, 64, 48));
    }
    if (o.lidar && k % 2 == 1 && k < 80) {
      std::size_t n = 0;
      std::string scan = room_cloud(ns + 25000000, 0.005 * (k + 0.5) - 0.2, &n);
      scan[1] = o.encapsulation;
      put(ch_scan, ns + 25000000, scan);
    }
  }
  w.close();
  return file;
}

// The map of that room: 0.25 m pixels, walls 3 m high at |x - 10|, |y - 10| = 6 around (10, 10).
fs::path room_aerial(const fs::path& dir) {
  write(dir / "map.yaml",
        "format: ugvreg-map-1\nresolution_m: 0.25\norigin_x_m: 0\norigin_y_m: 20\nwidth_px: "
        "80\nheight_px: 80\n");
  cv::Mat dem(80, 80, CV_32F, cv::Scalar(0.0f));
  for (int r = 0; r < 80; ++r)
    for (int c = 0; c < 80; ++c) {
      const double x = (c + 0.5) * 0.25, y = 20 - (r + 0.5) * 0.25;
      if (std::abs(std::max(std::abs(x - 10), std::abs(y - 10)) - 6.0) < 0.3)
        dem.at<float>(r, c) = 3.0f;
    }
  cv::imwrite((dir / "dem.tiff").string(), dem);
  cv::imwrite((dir / "orthophoto.png").string(), cv::Mat(80, 80, CV_8UC3, cv::Scalar(90, 90, 90)));
  return dir;
}

// The data section of a binary PCD, and its FIELDS line.
std::pair<std::string, std::string> pcd_data(const fs::path& file) {
  const std::string text = read_text(file);
  const std::size_t data = text.find("DATA binary\n");
  const std::size_t fields = text.find("FIELDS ");
  REQUIRE(data != std::string::npos);
  return {text.substr(data + 12), text.substr(fields, text.find('\n', fields) - fields)};
}

// A failing command: non-zero exit, "ugvreg: error:" and `expected` on stderr, no --out.
void require_clean_failure(const cli::Streams& s, const std::string& expected,
                           const fs::path& out) {
  INFO("stderr: " << s.err);
  CHECK(s.exit_code != 0);
  CHECK(s.err.find("ugvreg: error:") != std::string::npos);
  CHECK(s.err.find(expected) != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  if (!fs::exists(out.parent_path())) return;
  for (const auto& e : fs::directory_iterator(out.parent_path()))
    CHECK(e.path().filename().string().find(".partial-") == std::string::npos);
}

}  // namespace

TEST_CASE("crc32 is the ISO-HDLC CRC the MCAP spec names") {
  CHECK(mcap::crc32("123456789", 9) == 0xCBF43926u);
  CHECK(mcap::crc32("6789", 4, mcap::crc32("12345", 5)) == 0xCBF43926u);
  CHECK(mcap::crc32("", 0) == 0u);
}

TEST_CASE(
    "the MCAP writer's files read back whole: chunks, indexes, attachments, metadata, statistics") {
  for (const mcap::Compression c :
       {mcap::Compression::kNone, mcap::Compression::kZstd, mcap::Compression::kLz4}) {
    const fs::path file = kRoot / ("rw_" + std::string(mcap::compression_name(c)) + ".mcap");
    fs::create_directories(kRoot);
    {
      mcap::WriterOptions o;
      o.compression = c;
      o.chunk_size = 1000;  // many chunks
      mcap::Writer w(file, o);
      const auto s = w.add_schema("std_msgs/msg/String", "ros2msg", "string data\n");
      const auto a = w.add_channel(s, "/a", "cdr", {{"k", "v"}});
      const auto b = w.add_channel(s, "/b", "cdr");
      for (int i = 0; i < 300; ++i)
        w.write_message(i % 3 ? a : b, 1000 + i, 2000 + i,
                        ros::encode(ros::String{"message " + std::to_string(i)}), i);
      w.write_attachment({5, 6, "notes.txt", "text/plain", "attached"});
      w.write_metadata({"meta", {{"x", "1"}}});
      w.close();
    }
    mcap::Reader r(file);
    CHECK(r.header().profile == "ros2");
    std::vector<std::string> texts;
    std::vector<std::uint64_t> times;
    std::string attachment, meta;
    mcap::Visitor v;
    v.on_message = [&](const mcap::MessageView& m) {
      texts.push_back(ros::decode_string(m.data).data);
      times.push_back(m.log_time);
      CHECK(m.publish_time == m.log_time + 1000);
      CHECK(m.schema->name == "std_msgs/msg/String");
    };
    v.on_attachment = [&](const mcap::Attachment& x) { attachment = x.name + "=" + x.data; };
    v.on_metadata = [&](const mcap::Metadata& x) { meta = x.name + ":" + x.metadata.at("x"); };
    const mcap::ScanSummary s = r.scan(v);
    REQUIRE(texts.size() == 300);
    CHECK(texts[299] == "message 299");
    CHECK(times.front() == 1000);
    CHECK(attachment == "notes.txt=attached");
    CHECK(meta == "meta:1");
    CHECK(s.has_summary);
    CHECK(s.chunk_count > 10);
    CHECK(s.channels.at(0).metadata.at("k") == "v");
    const auto summary = r.read_summary();
    REQUIRE(summary);
    REQUIRE(summary->statistics);
    CHECK(summary->statistics->message_count == 300);
    CHECK(summary->statistics->channel_message_counts.at(1) == 100);
    CHECK(summary->chunk_indexes.size() == s.chunk_count);
    CHECK(summary->chunk_indexes.front().compression == mcap::compression_name(c));
    CHECK(summary->attachment_index_count == 1);
  }
}

TEST_CASE("CDR: the bytes of hand-computed messages, big-endian input, and bounds") {
  // std_msgs/String "hi": encapsulation, length 3 (with the NUL), h i NUL.
  CHECK(ros::encode(ros::String{"hi"}) ==
        std::string("\x00\x01\x00\x00\x03\x00\x00\x00hi\x00", 11));
  // NavSatFix: stamp (8), frame "gps" (4 + 4), status int8 at 16, service uint16 at 18 (one pad
  // byte), latitude float64 at 24 (aligned to 8 from the end of the encapsulation header).
  ros::NavSatFix f;
  f.header = {{7, 9}, "gps"};
  f.status = 2;
  f.service = 0x0102;
  f.latitude = 1.5;
  const std::string b = ros::encode(f);
  REQUIRE(b.size() == 4 + 24 + 8 * 3 + 72 + 1);
  CHECK(b[4] == 7);
  CHECK(b[8] == 9);
  CHECK(b.substr(12, 8) == std::string("\x04\x00\x00\x00gps\x00", 8));
  CHECK(b[4 + 16] == 2);
  CHECK(b[4 + 18] == 2);
  CHECK(b[4 + 19] == 1);
  double lat = 0;
  std::memcpy(&lat, b.data() + 4 + 24, 8);
  CHECK(lat == 1.5);
  const ros::NavSatFix back = ros::decode_nav_sat_fix(b);
  CHECK(back.header.frame_id == "gps");
  CHECK(back.service == 0x0102);
  // Big-endian: 00 00 encapsulation, the same String.
  CHECK(ros::decode_string(std::string("\x00\x00\x00\x00\x00\x00\x00\x03hi\x00", 11)).data == "hi");
  // XCDR2 and lies.
  CHECK_THROWS_WITH(ros::decode_string(std::string("\x00\x07\x00\x00\x03\x00\x00\x00hi\x00", 11)),
                    Catch::Contains("0x0007"));
  CHECK_THROWS_WITH(ros::decode_string(std::string("\x00\x01\x00\x00\xff\xff\xff\x7fhi\x00", 11)),
                    Catch::Contains("needs 2147483647 bytes"));
  CHECK_THROWS_WITH(ros::decode_tf_message(std::string("\x00\x01\x00\x00\xff\xff\xff\xff", 8)),
                    Catch::Contains("a sequence of 4294967295"));
  // Every type round-trips through its encoder and decoder.
  ros::PointCloud2 c;
  c.header = {{1, 2}, "velodyne"};
  c.width = 2;
  c.fields = {{"x", 0, ros::PointField::kFloat32, 1}};
  c.point_step = 4;
  c.row_step = 8;
  c.data = std::string(8, '\x01');
  const ros::PointCloud2 c2 = ros::decode_point_cloud2(ros::encode(c));
  CHECK((c2.fields.size() == 1 && c2.fields[0].name == "x" && c2.data == c.data &&
         c2.row_step == 8 && c2.is_dense));
  ros::Odometry o;
  o.pose.position = {1, 2, 3};
  o.child_frame_id = "base_link";
  CHECK(ros::decode_odometry(ros::encode(o)).pose.position.z == 3);
  ros::CameraInfo ci;
  ci.d = {0.1, 0.2};
  ci.k[8] = 1;
  ci.roi_do_rectify = true;
  const ros::CameraInfo ci2 = ros::decode_camera_info(ros::encode(ci));
  CHECK((ci2.d.size() == 2 && ci2.d[1] == 0.2 && ci2.k[8] == 1 && ci2.roi_do_rectify));
  ros::PoseWithCovarianceStamped p;
  p.covariance[35] = 0.25;
  CHECK(ros::decode_pose_with_covariance_stamped(ros::encode(p)).covariance[35] == 0.25);
  // The schema text names every dependency once, after the 80 '=' delimiter.
  const std::string schema = ros::ros2msg_schema(ros::kOdometry);
  CHECK(schema.find("MSG: geometry_msgs/Pose\n") != std::string::npos);
  CHECK(schema.find("\n" + std::string(80, '=') + "\nMSG: builtin_interfaces/Time\n") !=
        std::string::npos);
  CHECK(schema.find("MSG: std_msgs/Header") == schema.rfind("MSG: std_msgs/Header"));
}

TEST_CASE(
    "export-mcap then import-mcap gives back the dataset: scans, images, trajectories, "
    "localization") {
  const fs::path dir = kRoot / "roundtrip";
  simulate_tiny(dir);
  const fs::path estimates =
      write(dir / "estimates.csv",
            "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad\n"
            "0,0.0,localizing,,,,,,,\n1,1.0,tracking,15.5,30.2,0.1,0.25,0.01,0.3,0.05\n");
  for (const char* compression : {"zstd", "lz4", "none"}) {
    DYNAMIC_SECTION("compression " << compression) {
      const fs::path bag = dir / (std::string("ds_") + compression + ".mcap"),
                     imported = dir / (std::string("imp_") + compression);
      const cli::Streams e =
          cli::run("export-mcap --dataset " + q(dir / "ds") + " --out " + q(bag) + " --estimates " +
                   q(estimates) + " --compression " + compression);
      INFO(e.err);
      REQUIRE(e.exit_code == 0);
      const cli::Streams l = cli::run("import-mcap --mcap " + q(bag) + " --list");
      CHECK(l.out.find("/velodyne_points                     sensor_msgs/msg/PointCloud2           "
                       "       14") != std::string::npos);
      CHECK(l.out.find("/ugvreg/estimate                     "
                       "geometry_msgs/msg/PoseWithCovarianceStamped  1") != std::string::npos);
      const cli::Streams i = cli::run("import-mcap --mcap " + q(bag) + " --out " + q(imported));
      INFO(i.err);
      REQUIRE(i.exit_code == 0);

      const localizer::Dataset a = localizer::Dataset::open(dir / "ds"),
                               b = localizer::Dataset::open(imported);
      REQUIRE(a.frames().size() == b.frames().size());
      for (std::size_t k = 0; k < a.frames().size(); ++k) {
        CHECK(std::abs(a.frames()[k].t_s - b.frames()[k].t_s) < 1e-9);
        CHECK(pcd_data(a.frames()[k].scan) ==
              pcd_data(b.frames()[k].scan));  // fields and every byte of every point
        CHECK(read_text(a.frames()[k].image) ==
              read_text(b.frames()[k].image));                    // the PNG files byte for byte
        CHECK(a.slam()[k].T.matrix() == b.slam()[k].T.matrix());  // bit for bit
      }
      CHECK(a.calibration().T_base_lidar.matrix() == b.calibration().T_base_lidar.matrix());
      CHECK(a.calibration().T_base_camera.matrix() == b.calibration().T_base_camera.matrix());
      CHECK(a.calibration().camera->fx_px == b.calibration().camera->fx_px);
      CHECK(a.calibration().camera->cy_px == b.calibration().camera->cy_px);
      CHECK(b.calibration().lidar_rotation_hz == a.calibration().lidar_rotation_hz);
      for (const char* f : {"map.yaml", "dem.tiff", "orthophoto.png"})
        CHECK(read_text(dir / "ds/sensor/aerial" / f) == read_text(imported / "sensor/aerial" / f));
      if (std::string(compression) == "zstd") {
        for (const fs::path& d : {dir / "ds", imported})
          REQUIRE(cli::run("localize --method range --cache '' --dataset " + q(d) + " --out " +
                           q(d.string() + "_est"))
                      .exit_code == 0);
        CHECK(read_text(dir / "ds_est/online.txt") ==
              read_text(imported.string() + "_est/online.txt"));
        CHECK(read_text(dir / "ds_est/full.txt") == read_text(imported.string() + "_est/full.txt"));
        CHECK(!read_text(dir / "ds_est/full.txt").empty());
      }
    }
  }
}

TEST_CASE("a bag written as a ROS 2 driver stack records it imports and localizes") {
  const fs::path dir = kRoot / "driver";
  const fs::path bag = driver_bag(dir / "robot.mcap");
  const fs::path aerial = room_aerial(dir / "uav");
  const cli::Streams i = cli::run("import-mcap --mcap " + q(bag) + " --out " + q(dir / "ds") +
                                  " --every 5 --aerial " + q(aerial));
  INFO(i.out << i.err);
  REQUIRE(i.exit_code == 0);
  const localizer::Dataset ds = localizer::Dataset::open(dir / "ds");
  REQUIRE(ds.frames().size() == 8);  // 40 scans, every 5th
  // T_base_lidar through the chain base_link -> mount -> velodyne; the camera's optical frame.
  CHECK(ds.calibration().T_base_lidar.translation().isApprox(Eigen::Vector3d(0.1, 0, 0.8)));
  REQUIRE(ds.calibration().camera);
  CHECK(ds.calibration().camera->cx_px == 31.5);
  // The scan of frame 1 (scan 5, at 0.275 s): the NaN row dropped, the padded fields read.
  const localizer::PointCloud c = ds.load_scan(1);
  CHECK(c.points.size() == 2880);
  CHECK(c.ring.size() == 2880);
  CHECK(c.ring[33] == 1);
  CHECK(c.intensity[5] == 5.0f);
  // SLAM interpolated between the 20 Hz odometry messages: x = 0.005 * 20 * t.
  CHECK(std::abs(ds.frames()[1].t_s - 0.5) < 1e-9);  // t from the first scan (no ugvreg metadata)
  CHECK(std::abs(ds.slam()[1].T.translation().x() - 0.005 * (11 + 0.5)) < 1e-12);
  // rgb8 turned into BGR: the first pixel's bytes (0, 7, 14) as B = 14, G = 7, R = 0.
  const cv::Mat image = ds.load_image(1);
  CHECK(image.at<cv::Vec3b>(0, 0) == cv::Vec3b(14, 7, 0));
  const cli::Streams l = cli::run("localize --method range --cache '' --dataset " + q(dir / "ds") +
                                  " --out " + q(dir / "est"));
  INFO(l.err);
  REQUIRE(l.exit_code == 0);
  const auto online = localizer::read_tum(dir / "est/online.txt");
  REQUIRE(!online.empty());
  // The robot stands near the room's centre (10, 10) of the map: the estimate finds the room.
  CHECK((online.back().T.translation().head<2>() - Eigen::Vector2d(10, 10)).norm() < 1.5);
}

TEST_CASE("malformed bags and inputs: a clear error, non-zero exit, no partial output") {
  const fs::path dir = kRoot / "bad";
  fs::create_directories(dir);
  const fs::path good = driver_bag(dir / "good.mcap", {});
  const std::string bytes = read_text(good);
  const auto summary = mcap::Reader(good).read_summary();
  REQUIRE(summary);
  const mcap::ChunkIndex chunk = summary->chunk_indexes.at(1);
  std::uint64_t summary_start = 0;
  std::memcpy(&summary_start, bytes.data() + bytes.size() - 8 - 20, 8);
  int n = 0;
  auto import = [&](const std::string& content, const std::string& expected,
                    const std::string& extra = "") {
    const fs::path bag = write(dir / ("case" + std::to_string(++n) + ".mcap"), content);
    const fs::path out = dir / ("out" + std::to_string(n));
    INFO("case " << n << ": expecting '" << expected << "'");
    require_clean_failure(cli::run("import-mcap --mcap " + q(bag) + " --out " + q(out) + extra),
                          expected, out);
  };
  auto flipped = [&](std::uint64_t at) {
    std::string b = bytes;
    b[at] = static_cast<char>(b[at] ^ 0x20);
    return b;
  };
  import(bytes.substr(0, bytes.size() / 2), "no MCAP magic at the end");  // truncated
  import(bytes.substr(0, bytes.size() - 8) + std::string(8, 'x'),
         "no MCAP magic at the end");  // no trailing magic
  import("not a bag at all, just text\n", "not an MCAP file");
  import(flipped(chunk.chunk_start_offset + chunk.chunk_length - 40),
         "Chunk record");  // zstd or CRC
  import(flipped(summary_start + 30), "summary CRC mismatch");
  {  // a chunk whose record length runs past the file
    std::string b = bytes;
    const std::uint64_t huge = 1ull << 40;
    std::memcpy(b.data() + chunk.chunk_start_offset + 1, &huge, 8);
    import(b, "remain before the Footer");
  }
  {  // an uncompressed chunk with a flipped byte: the chunk CRC
    const fs::path plain =
        driver_bag(dir / "plain.mcap",
                   DriverBag{true, true, true, true, "cdr", '\x01', mcap::Compression::kNone});
    const std::string p = read_text(plain);
    const mcap::ChunkIndex c = mcap::Reader(plain).read_summary()->chunk_indexes.at(1);
    std::string b = p;
    b[c.chunk_start_offset + c.chunk_length - 100] ^= 0x01;
    import(b, "chunk CRC mismatch");
    // the data section CRC: a flipped letter of the Header's library text (no CRC of its own)
    std::string h = p;
    h[8 + 9 + 4 + 4 + 4 + 2] ^= 0x01;
    import(h, "data section CRC mismatch");
  }
  {
    DriverBag o;
    o.compression = mcap::Compression::kLz4;
    const std::string lz4 = read_text(driver_bag(dir / "lz4.mcap", o));
    std::string b = lz4;
    const std::size_t name = b.find(std::string("\x03\x00\x00\x00lz4", 7));
    REQUIRE(name != std::string::npos);
    b.replace(name + 4, 3, "brz");  // same length; the CRCs of data and summary are then stale too
    import(b, "unknown compression 'brz'");
  }
  DriverBag no_lidar;
  no_lidar.lidar = false;
  import(read_text(driver_bag(dir / "nolidar.mcap", no_lidar)),
         "no sensor_msgs/msg/PointCloud2 messages on the lidar topic /velodyne_points");
  DriverBag no_odom;
  no_odom.odom = false;
  import(read_text(driver_bag(dir / "noodom.mcap", no_odom)), "no odometry");
  DriverBag no_static;
  no_static.tf_static = false;
  import(read_text(driver_bag(dir / "nostatic.mcap", no_static)),
         "no transform from the base frame 'base_link' to the lidar's frame 'velodyne'");
  DriverBag json;
  json.lidar_encoding = "json";
  import(read_text(driver_bag(dir / "json.mcap", json)), "message encoding 'json' is not cdr");
  DriverBag xcdr2;
  xcdr2.encapsulation = '\x07';
  import(read_text(driver_bag(dir / "xcdr2.mcap", xcdr2)), "CDR encapsulation 0x0007");
  import(bytes, "no Image or CompressedImage messages on the camera topic /nothing",
         " --camera-topic /nothing");
  import(bytes, "topic /odom is of type 'nav_msgs/msg/Odometry'", " --lidar-topic /odom");

  // export-mcap: bad estimates and --out rules.
  const fs::path ds = dir / "ds";
  REQUIRE(cli::run("import-mcap --mcap " + q(good) + " --out " + q(ds) + " --every 5 --aerial " +
                   q(room_aerial(dir / "uav")))
              .exit_code == 0);
  const std::string header =
      "index,t_s,status,x_m,y_m,yaw_rad,cov_xx_m2,cov_xy_m2,cov_yy_m2,yaw_sigma_rad\n";
  const std::pair<std::string, std::string> bad_estimates[] = {
      {"index,t_s,x_m\n0,0,1\n", "line 1: the header must be"},
      {header + "0,0.0,happy,1,2,0,1,0,1,0.1\n", "line 2: status 'happy'"},
      {header + "0,0.0,tracking,1,2,,1,0,1,0.1\n", "line 2: the pose columns are partly empty"},
      {header + "0,0.0,tracking,1,2,0,1,5,1,0.1\n",
       "line 2: the covariance is not positive semi-definite"},
      {header + "0,1.0,tracking,1,2,0,1,0,1,0.1\n1,0.5,tracking,1,2,0,1,0,1,0.1\n",
       "line 3: t_s does not increase"},
      {header, "holds no estimates"},
  };
  for (const auto& [text, expected] : bad_estimates) {
    const fs::path est = write(dir / ("est" + std::to_string(++n) + ".csv"), text);
    const fs::path out = dir / ("bag" + std::to_string(n) + ".mcap");
    INFO(text);
    require_clean_failure(
        cli::run("export-mcap --dataset " + q(ds) + " --out " + q(out) + " --estimates " + q(est)),
        expected, out);
    CHECK(cli::run("export-mcap --dataset " + q(ds) + " --out " + q(out) + " --estimates " + q(est))
              .err.find(est.string()) != std::string::npos);
  }
  const fs::path existing = write(dir / "existing.mcap", "mine");
  const cli::Streams e = cli::run("export-mcap --dataset " + q(ds) + " --out " + q(existing));
  CHECK(e.exit_code == 1);
  CHECK(e.err.find("exists; pass --overwrite") != std::string::npos);
  CHECK(read_text(existing) == "mine");
  require_clean_failure(
      cli::run("export-mcap --dataset " + q(ds) + " --out " + q(ds / "sensor/x.mcap")),
      "inside the input", ds / "sensor/x.mcap");
  require_clean_failure(
      cli::run("export-mcap --dataset " + q(ds) + " --out " + q(dir / "nowhere/x.mcap")),
      "does not exist", dir / "nowhere/x.mcap");
  // import-mcap over a folder it did not write.
  write(dir / "theirs/notes.txt", "keep");
  const cli::Streams t = cli::run("import-mcap --mcap " + q(good) + " --out " + q(dir / "theirs"));
  CHECK(t.exit_code == 1);
  CHECK(read_text(dir / "theirs/notes.txt") == "keep");
  CHECK(cli::run("import-mcap --mcap " + q(good)).exit_code == 2);  // neither --out nor --list
}

TEST_CASE(
    "truth/labels/*.label hold SemanticKITTI ids, truth/labels.yaml their table, and the oracle "
    "reads them") {
  const fs::path dir = kRoot / "labels";
  simulate_tiny(dir);
  const std::map<std::uint32_t, std::string> kitti = {
      {0, "unlabeled"},   {10, "car"},   {40, "road"},    {48, "sidewalk"},    {50, "building"},
      {70, "vegetation"}, {71, "trunk"}, {72, "terrain"}, {99, "other-object"}};
  std::map<std::uint32_t, std::size_t> seen;
  std::set<std::uint32_t> instances;
  for (const auto& e : fs::directory_iterator(dir / "ds/truth/labels")) {
    const std::string b = read_text(e.path());
    const std::string pcd =
        read_text(dir / "ds/sensor/scans" / (e.path().stem().string() + ".pcd"));
    const std::size_t points = std::stoul(pcd.substr(pcd.find("\nPOINTS ") + 8));
    REQUIRE(b.size() == 4 * points);
    for (std::size_t i = 0; i < points; ++i) {
      std::uint32_t v = 0;
      std::memcpy(&v, b.data() + 4 * i, 4);
      ++seen[v & 0xFFFFu];
      if (v >> 16) instances.insert(v >> 16);
    }
  }
  for (const auto& [id, n] : seen)
    CHECK(kitti.count(id) == 1);  // only SemanticKITTI ids, none of the old 1..9
  CHECK(seen.count(40));          // road
  CHECK(seen.count(50));          // building
  CHECK(seen.count(10));          // the scene's vehicles, with instance ids
  CHECK(!instances.empty());
  // labels.yaml: semantic-kitti.yaml's keys; learning_map takes each id to the ugvreg class.
  const std::string yaml = read_text(dir / "ds/truth/labels.yaml");
  for (const char* key : {"\nlabels:\n", "\ncolor_map:\n", "\nlearning_map:\n",
                          "\nlearning_map_inv:\n", "\nlearning_ignore:\n"})
    CHECK(yaml.find(key) != std::string::npos);
  CHECK(yaml.find("  40: road\n") != std::string::npos);
  CHECK(yaml.find("  72: terrain\n") != std::string::npos);
  CHECK(yaml.find("  99: other-object\n") != std::string::npos);
  CHECK(yaml.find("  40: [255, 0, 255]\n") !=
        std::string::npos);  // semantic-kitti.yaml's road colour (B G R)
  const std::string learning = yaml.substr(yaml.find("\nlearning_map:\n"));
  CHECK(learning.find("  40: 1\n") != std::string::npos);  // road -> ugvreg road
  CHECK(learning.find("  10: 8\n") != std::string::npos);  // car -> vehicle
  // The oracle ablation reads them through that map: with the map broken it must fail.
  const std::string oracle =
      "localize --method range-semantic --semantics oracle --cache '' --dataset " + q(dir / "ds") +
      " --out ";
  const cli::Streams ok = cli::run(oracle + q(dir / "oracle"));
  INFO(ok.err);
  CHECK(ok.exit_code == 0);
  write(dir / "ds/truth/labels.yaml", "name: broken\n");
  const cli::Streams bad = cli::run(oracle + q(dir / "oracle2"));
  CHECK(bad.exit_code == 1);
  CHECK(bad.err.find("labels.yaml: no learning_map") != std::string::npos);
}
