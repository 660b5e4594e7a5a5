// The command-line program turns bad input into a clear message and a non-zero exit, and
// writes nothing when it fails.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "flat_map.hpp"
#include "localizer/dataset.hpp"
#include "sim/simulate.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

using cli::read_text;
using cli::write;

// stdout and stderr together.
struct Result {
  int exit_code;
  std::string output;
};

Result run(const std::string& args) {
  const cli::Streams r = cli::run(args + " 2>&1");
  return {r.exit_code, r.out};
}

fs::path scratch(const std::string& name) { return temp_path("test_cli_" + name); }

// A non-zero exit, and stderr holding every one of `expected`.
void check_refused(const std::string& args, const std::vector<std::string>& expected) {
  const cli::Streams r = cli::run(args);
  INFO("ugvreg " << args << "\nexit " << r.exit_code << "\nstdout: " << r.out
                 << "\nstderr: " << r.err);
  CHECK(r.exit_code != 0);
  for (const std::string& e : expected) CHECK(r.err.find(e) != std::string::npos);
}

// A hand-made minimal dataset: flat DEM, one frame whose scan is `pcd`.
void write_minimal_dataset(const fs::path& d, const std::string& pcd) {
  write_flat_map_side(d);
  write(d / "sensor/frames.csv", "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n");
  write(d / "sensor/slam.txt", "0 0 0 0 0 0 0 1\n");
  write(d / "sensor/scans/000000.pcd", pcd);
}

// The number after "key": in the object of `variant` in metrics.json's "variants".
double metric(const std::string& metrics_json, const std::string& variant, const std::string& key) {
  std::size_t at = metrics_json.find("\"variants\"");
  REQUIRE(at != std::string::npos);
  at = metrics_json.find("\"" + variant + "\"", at);
  REQUIRE(at != std::string::npos);
  at = metrics_json.find("\"" + key + "\":", at);
  REQUIRE(at != std::string::npos);
  return std::stod(metrics_json.substr(metrics_json.find(':', at) + 1));
}

// The line "check VARIANT ... KEY ..." of `run --check`'s output ("" if none).
std::string check_line(const std::string& output, const std::string& variant,
                       const std::string& key) {
  std::istringstream lines(output);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("check " + variant + " ", 0) == 0 &&
        line.find(" " + key + " ") != std::string::npos)
      return line;
  return "";
}

}  // namespace

TEST_CASE("malformed scenario YAML: the file and the problem are named, nothing is written") {
  const fs::path dir = scratch("yaml");
  const fs::path out = dir / "out";
  struct Case {
    const char* text;
    const char* expected;
  };
  const Case cases[] = {
      {"format: ugvreg-scenario-1\nscene: {generate: {seed: [1\n", "malformed YAML"},
      {"format: ugvreg-scenario-1\nscnee: {}\n", "'scnee' is not a known key"},
      {"format: ugvreg-scenario-1\nroute: {speed_mps: fast}\n",
       "'route.speed_mps' has the wrong type"},
      {"format: ugvreg-scenario-1\nroute: {speed_mps: -1}\n", "speed_mps"},
      {"format: ugvreg-scenario-1\nlidar: {rotation_hz: 50}\n", "lidar"},
      {"format: ugvreg-scenario-1\nmission: {season: monsoon}\n",
       "'mission.season' must be summer, autumn or winter"},
      {"format: something-else\n", "'format' must be"},
      {"format: ugvreg-scenario-1\nscene: {file: nowhere/scene.yaml}\n", "nowhere/scene.yaml"},
  };
  int k = 0;
  for (const Case& c : cases) {
    const fs::path file = write(dir / ("s" + std::to_string(k++) + ".yaml"), c.text);
    const Result r = run("simulate --scenario " + file.string() + " --out " + out.string());
    INFO(c.text << "\n->\n" << r.output);
    CHECK(r.exit_code != 0);
    CHECK(r.output.find(file.filename().string()) != std::string::npos);
    CHECK(r.output.find(c.expected) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("missing inputs and bad options are rejected") {
  const fs::path out = scratch("missing") / "out";
  Result r = run("simulate --scenario /nonexistent/scenario.yaml --out " + out.string());
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("/nonexistent/scenario.yaml") != std::string::npos);
  r = run("localize --dataset /nonexistent/dataset --out " + out.string());
  CHECK(r.exit_code != 0);
  r = run("frobnicate");
  CHECK(r.exit_code != 0);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE(
    "ugvreg run --check: bounds and 'below' pass, fail with exit 3, or name a bad check file") {
  // A tiny scenario (60 m site, an L-shaped 28 m route), oracle labels so that no segmenter is
  // needed.
  const fs::path d = scratch("run_check");
  const fs::path scenario = write(
      d / "tiny.yaml",
      "format: ugvreg-scenario-1\nname: tiny\nseed: 1\n"
      "scene:\n  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}\n"
      "route:\n  waypoints_m: [[14, 30], [30, 30], [30, 42]]\n  speed_mps: 2.0\nframes: {period_s: "
      "1.0}\n"
      "camera: {width_px: 160, height_px: 120, hfov_deg: 90}\nlocalizer: {num_particles: 200}\n");
  const std::string run_args = "run --scenario " + scenario.string() +
                               " --runs 1 --semantics oracle --out " + (d / "out").string();
  const Result pass = run(run_args + " --check " +
                          write(d / "pass.yaml", "RANGE: {mean_truth_m: 1000}\n").string());
  INFO(pass.output);
  REQUIRE(pass.exit_code == 0);
  CHECK(check_line(pass.output, "RANGE", "mean_truth_m").find(" ok") != std::string::npos);
  // The intersection heat map is drawn at the frame where the true heading turns most (brute
  // force here, from the TUM quaternions of truth/poses.txt, 3 frames either side).
  {
    std::ifstream metrics(d / "out" / "results" / "metrics.json");
    std::stringstream buffer;
    buffer << metrics.rdbuf();
    const std::string text = buffer.str();
    const std::size_t at = text.find("\"intersection\"");
    REQUIRE(at != std::string::npos);
    const int frame = std::stoi(text.substr(text.find(':', at) + 1));
    std::vector<double> yaw;
    std::ifstream poses(d / "out" / "dataset" / "truth" / "poses.txt");
    for (std::string line; std::getline(poses, line);) {
      if (line.empty() || line[0] == '#') continue;
      double t, x, y, z, qx, qy, qz, qw;
      REQUIRE(std::sscanf(line.c_str(), "%lf %lf %lf %lf %lf %lf %lf %lf", &t, &x, &y, &z, &qx, &qy,
                          &qz, &qw) == 8);
      yaw.push_back(std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)));
    }
    REQUIRE(yaw.size() >= 7);
    const auto turn = [&yaw](int k) {
      return std::abs(std::remainder(yaw[k + 3] - yaw[k - 3], 2.0 * M_PI));
    };
    int expected = 3;
    for (int k = 3; k + 3 < static_cast<int>(yaw.size()); ++k)
      if (turn(k) > turn(expected)) expected = k;
    INFO("frame " << frame << " turns " << turn(frame) << " rad, the largest turn is "
                  << turn(expected) << " at " << expected);
    REQUIRE(frame >= 3);
    REQUIRE(frame + 3 < static_cast<int>(yaw.size()));
    CHECK(turn(frame) >= turn(expected) - 1e-6);  // the largest turn (poses.txt has 9 decimals)
    CHECK(turn(frame) > 1.4);                     // the route's 90 degree corner
    CHECK(fs::exists(d / "out" / "results" / "RANGE-SEMANTIC_heatmap_intersection.png"));
  }
  // Numeric bounds are enforced: set from this run's own metrics.json (the rerun on the same
  // dataset and seeds gives the same errors), 1 cm below the measured mean errors the check
  // fails with exit 3 and names each metric, 1 cm above it passes.
  {
    const std::string metrics = read_text(d / "out" / "results" / "metrics.json");
    const double truth_m = metric(metrics, "RANGE", "mean_truth_m");
    const double gps_m = metric(metrics, "RANGE-SEMANTIC-FULL", "mean_gps_m");
    const auto bounds = [truth_m, gps_m](double margin_m) {
      char text[160];
      std::snprintf(text, sizeof text,
                    "RANGE: {mean_truth_m: %.6f}\nRANGE-SEMANTIC-FULL: {mean_gps_m: %.6f}\n",
                    truth_m + margin_m, gps_m + margin_m);
      return std::string(text);
    };
    INFO("measured: RANGE mean_truth_m " << truth_m << ", RANGE-SEMANTIC-FULL mean_gps_m "
                                         << gps_m);
    const Result tight = run(run_args + " --reuse-dataset --check " +
                             write(d / "tight.yaml", bounds(-0.01)).string());
    INFO(tight.output);
    CHECK(tight.exit_code == 3);
    CHECK(tight.output.find("regression check") != std::string::npos);
    const std::string truth_line = check_line(tight.output, "RANGE", "mean_truth_m");
    const std::string gps_line = check_line(tight.output, "RANGE-SEMANTIC-FULL", "mean_gps_m");
    CHECK(truth_line.find("FAILED") != std::string::npos);
    CHECK(gps_line.find("FAILED") != std::string::npos);
    const Result loose = run(run_args + " --reuse-dataset --check " +
                             write(d / "loose.yaml", bounds(0.01)).string());
    INFO(loose.output);
    CHECK(loose.exit_code == 0);
    CHECK(check_line(loose.output, "RANGE", "mean_truth_m").find(" ok") != std::string::npos);
    CHECK(check_line(loose.output, "RANGE-SEMANTIC-FULL", "mean_gps_m").find(" ok") !=
          std::string::npos);
    CHECK(loose.output.find("FAILED") == std::string::npos);
  }
  // A variant is never below itself: the check fails, and says which comparison did.
  const Result fail =
      run(run_args + " --reuse-dataset --check " +
          write(d / "fail.yaml", "RANGE-SEMANTIC: {below: RANGE-SEMANTIC}\n").string());
  INFO(fail.output);
  CHECK(fail.exit_code == 3);
  CHECK(fail.output.find("below RANGE-SEMANTIC") != std::string::npos);
  CHECK(fail.output.find("FAILED") != std::string::npos);
  // An unknown variant to compare with names the file and the variant.
  const fs::path bad = write(d / "bad.yaml", "RANGE-SEMANTIC: {below: RANGE-PLUS}\n");
  const Result wrong = run(run_args + " --reuse-dataset --check " + bad.string());
  INFO(wrong.output);
  CHECK(wrong.exit_code != 0);
  CHECK(wrong.exit_code != 3);
  CHECK(wrong.output.find(bad.string()) != std::string::npos);
  CHECK(wrong.output.find("RANGE-PLUS") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("a dataset with a corrupt scan: localize names the scan and writes no estimates") {
  // A hand-made minimal dataset: flat DEM, one frame whose PCD is broken.
  const fs::path d = scratch("corrupt");
  write_minimal_dataset(
      d,
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 5\nHEIGHT 1\nDATA ascii\n1 2 3\n");
  const fs::path out = scratch("corrupt_out");
  const Result r =
      run("localize --dataset " + d.string() + " --method range --out " + out.string());
  INFO(r.output);
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("000000.pcd") != std::string::npos);
  CHECK(r.output.find("truncated") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  // Range-semantic without a segmentation source is refused up front, before any work.
  const Result s =
      run("localize --dataset " + d.string() + " --method range-semantic --out " + out.string());
  CHECK(s.exit_code != 0);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE(
    "a Velodyne capture becomes the dataset's scans: pcap-to-scans, then localize as before") {
  // Simulate a small dataset (with its lidar.pcap), rebuild sensor/scans from the pcap alone,
  // and localize on both: the same points give the same trajectory.
  const fs::path d = scratch("pcap_dataset");
  sim::SimulationConfig c;
  c.generator.seed = 5;
  c.generator.size_m = 90.0f;
  c.street_route_length_m = 40.0;
  c.frame_period_s = 2.0;
  c.aerial_resolution_m = 0.5;
  c.robot.render_camera = false;
  sim::simulate(c, d);
  const fs::path scans = scratch("pcap_scans");
  Result r = run("pcap-to-scans --pcap " + (d / "sensor/lidar.pcap").string() + " --out " +
                 scans.string());
  INFO(r.output);
  REQUIRE(r.exit_code == 0);
  const fs::path e = scratch("pcap_dataset_from_pcap");
  fs::copy(d, e, fs::copy_options::recursive);
  fs::remove_all(e / "sensor/scans");
  fs::copy(scans / "scans", e / "sensor/scans", fs::copy_options::recursive);
  const localizer::Dataset a = localizer::Dataset::open(d), b = localizer::Dataset::open(e);
  REQUIRE(a.frames().size() == b.frames().size());
  for (std::size_t k = 0; k < a.frames().size(); ++k)
    CHECK(a.load_scan(k).points.size() == b.load_scan(k).points.size());
  const fs::path est_d = scratch("pcap_dataset_est"),
                 est_e = scratch("pcap_dataset_from_pcap_est");  // not inside the input
  for (const auto& [ds, est] : {std::pair{d, est_d}, std::pair{e, est_e}}) {
    r = run("localize --dataset " + ds.string() + " --method range --out " + est.string());
    INFO(r.output);
    REQUIRE(r.exit_code == 0);
  }
  const auto full_a = localizer::read_tum(est_d / "full.txt"),
             full_b = localizer::read_tum(est_e / "full.txt");
  REQUIRE(full_a.size() == full_b.size());
  for (std::size_t k = 0; k < full_a.size(); ++k)
    CHECK((full_a[k].T.translation() - full_b[k].T.translation()).norm() <
          0.35);  // within a map pixel
  r = run("pcap-to-scans --pcap " + (d / "sensor/calibration.yaml").string() + " --out " +
          scratch("bad").string());
  CHECK(r.exit_code != 0);
  CHECK(r.output.find("calibration.yaml") != std::string::npos);
}

TEST_CASE(
    "make-scene: a bad --size-m or an unwritable --out is named on stderr, and nothing is "
    "written") {
  const fs::path d = scratch("make_scene");
  const RemoveAtExit cleanup{d};
  const fs::path out = d / "scene";
  check_refused("make-scene --size-m abc --out " + out.string(), {"--size-m", "abc"});
  check_refused("make-scene --size-m 10 --out " + out.string(), {"size_m", "[20, 5000]"});
  CHECK_FALSE(fs::exists(out));
  // --out below a plain file.
  const fs::path file = write(d / "file.txt", "not a folder\n");
  check_refused("make-scene --size-m 60 --out " + (file / "scene").string(),
                {file.string(), "directory"});
}

TEST_CASE(
    "evaluate: a missing dataset, a malformed estimate file, an estimate off the truth's times are "
    "named on stderr") {
  const fs::path d = scratch("evaluate");
  const RemoveAtExit cleanup{d};
  const fs::path dataset = d / "dataset", est = d / "est";
  write(dataset / "truth/poses.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n");
  write(dataset / "truth/gps.txt", "0 0 1 0 0 0 0 1\n1 1 1 0 0 0 0 1\n2 2 1 0 0 0 0 1\n");
  write(est / "full.txt", "0 0 0 0 0 0 0 1\n1 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n");
  const std::string args = " --estimates " + est.string();
  check_refused("evaluate --dataset " + (d / "nowhere").string() + args,
                {"--dataset", (d / "nowhere").string()});
  check_refused(
      "evaluate --dataset " + dataset.string() + " --estimates " + (d / "nowhere").string(),
      {"--estimates", (d / "nowhere").string()});
  // No truth/ in the dataset folder.
  check_refused("evaluate --dataset " + est.string() + args,
                {(est / "truth/poses.txt").string(), "file not found"});
  // A line of three numbers.
  write(est / "online.txt", "0 0 0 0 0 0 0 1\n1 1 0\n");
  check_refused("evaluate --dataset " + dataset.string() + args,
                {(est / "online.txt").string(), "line 2", "t x y z qx qy qz qw"});
  // 2 ms after the truth's t = 1 s.
  write(est / "online.txt", "0 0 0 0 0 0 0 1\n1.002 1 0 0 0 0 0 1\n2 2 0 0 0 0 0 1\n");
  check_refused("evaluate --dataset " + dataset.string() + args,
                {(est / "online.txt").string(), "no truth/GPS pose at t = 1.002"});
  CHECK_FALSE(fs::exists(est / "evaluation.json"));
  CHECK_FALSE(fs::exists(est / "errors_online.csv"));
}

TEST_CASE(
    "export-training: bad numeric options are named on stderr before any rendering, and nothing is "
    "written") {
  const fs::path d = scratch("export_training");
  const RemoveAtExit cleanup{d};
  const std::string out = " --out " + (d / "training").string();
  check_refused("export-training --seeds 101,abc" + out, {"--seeds", "abc"});
  check_refused("export-training --seeds 101 --size-m 60 --tiles -1" + out, {"tile", ">= 0"});
  check_refused("export-training --seeds 101 --size-m 60 --images -3" + out, {"image", ">= 0"});
  check_refused("export-training --seeds 101 --size-m 10" + out, {"size_m", "[40, 1000]"});
  check_refused("export-training --seeds 101 --tiles 1.5" + out, {"--tiles", "1.5"});
  CHECK_FALSE(fs::exists(d / "training"));
  // --out below a plain file.
  const fs::path file = write(d / "file.txt", "not a folder\n");
  check_refused("export-training --seeds 101 --size-m 60 --tiles 1 --images 1 --out " +
                    (file / "training").string(),
                {file.string()});
}

TEST_CASE(
    "train-segmenter: a missing or malformed training folder and a bad --trees are named on "
    "stderr") {
  const fs::path d = scratch("train_segmenter");
  const RemoveAtExit cleanup{d};
  const fs::path data = d / "training";
  const std::string out = " --out " + (d / "models").string();
  check_refused("train-segmenter --data " + (d / "nowhere").string() + out,
                {"--data", (d / "nowhere").string()});
  fs::create_directories(data);
  check_refused("train-segmenter --data " + data.string() + out,
                {(data / "manifest.csv").string(), "file not found"});
  write(data / "manifest.csv", "domain,rgb\naerial,aerial/000000_rgb.png\n");
  check_refused("train-segmenter --data " + data.string() + out,
                {(data / "manifest.csv").string(), "no 'label' column"});
  write(data / "manifest.csv",
        "domain,rgb,label\naerial,aerial/000000_rgb.png,aerial/000000_label.png\n");
  check_refused("train-segmenter --data " + data.string() + out,
                {(data / "aerial/000000_rgb.png").string(), "file not found"});
  // A readable training set (one tiny aerial tile), but no forest of zero trees.
  fs::create_directories(data / "aerial");
  cv::imwrite((data / "aerial/000000_rgb.png").string(),
              cv::Mat(8, 8, CV_8UC3, cv::Scalar(60, 120, 60)));
  cv::imwrite((data / "aerial/000000_label.png").string(), cv::Mat(8, 8, CV_8U, cv::Scalar(3)));
  check_refused("train-segmenter --trees 0 --data " + data.string() + out,
                {"num_trees", "[1, 1000]"});
  check_refused("train-segmenter --trees abc --data " + data.string() + out, {"--trees", "abc"});
  CHECK_FALSE(fs::exists(d / "models" / "aerial.yml"));
}

TEST_CASE(
    "segment-eval: missing folders, a bad --every and a missing or foreign model file are named on "
    "stderr") {
  const fs::path d = scratch("segment_eval");
  const RemoveAtExit cleanup{d};
  const fs::path dataset = d / "dataset", models = d / "models";
  write_minimal_dataset(dataset, "VERSION 0.7\n");
  fs::create_directories(models);
  const std::string both = " --dataset " + dataset.string() + " --models " + models.string();
  check_refused(
      "segment-eval --dataset " + (d / "nowhere").string() + " --models " + models.string(),
      {"--dataset", (d / "nowhere").string()});
  check_refused(
      "segment-eval --dataset " + dataset.string() + " --models " + (d / "nowhere").string(),
      {"--models", (d / "nowhere").string()});
  check_refused("segment-eval --every 0" + both, {"--every must be >= 1"});
  check_refused("segment-eval --every x" + both, {"--every", "x"});
  // Either model may be read first: the message names the one it read.
  check_refused("segment-eval" + both, {models.string() + "/", ".yml: model file not found"});
  for (const char* name : {"aerial.yml", "ground.yml"})
    write(models / name, "%YAML:1.0\n---\nformat: something-else\n");
  check_refused("segment-eval" + both, {models.string() + "/", ".yml: not a segmenter model"});
}
