// docs/RELIABILITY.md, case by case: hostile inputs and dangerous --out folders given to the
// `ugvreg` program. Every case must exit non-zero with a message on stderr that names the file
// (or option) and the problem, and leave every file that existed before exactly as it was,
// with no partial output beside it. Then the success side of the policy (an earlier output
// replaced, a merge into a dataset, a corrupt cache recomputed) and commands killed with
// SIGKILL at random points.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include "cli.hpp"
#include "temp_dir.hpp"

extern char** environ;

namespace fs = std::filesystem;
using cli::read_text;
using cli::write;

namespace {

const fs::path kRoot = temp_path("test_reliability");

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// A tiny scenario (60 m site, a 26 m L-shaped route, 14 frames; about 2 s to simulate).
const char* const kTinyScenario =
    "format: ugvreg-scenario-1\nname: tiny\nseed: 1\n"
    "scene:\n  generate: {seed: 7, size_m: 60, num_vehicles: 4, num_containers: 1}\n"
    "route:\n  waypoints_m: [[14, 30], [30, 30], [30, 42]]\n  speed_mps: 2.0\nframes: {period_s: "
    "1.0}\n"
    "camera: {width_px: 160, height_px: 120, hfov_deg: 90}\nlocalizer: {num_particles: 200}\n";

// Read-only inputs shared by the cases: a scenario, its dataset and RANGE estimates.
struct Fixture {
  fs::path dir, scenario, dataset, estimates, cache;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.dir = kRoot / "fixture";
    x.scenario = write(x.dir / "tiny.yaml", kTinyScenario);
    x.dataset = x.dir / "ds";
    x.estimates = x.dir / "est";
    x.cache = kRoot / "cache";
    const cli::Streams s =
        cli::run("simulate --scenario " + q(x.scenario) + " --out " + q(x.dataset));
    REQUIRE(s.exit_code == 0);
    const cli::Streams l = cli::run("localize --method range --cache " + q(x.cache) +
                                    " --dataset " + q(x.dataset) + " --out " + q(x.estimates));
    REQUIRE(l.exit_code == 0);
    return x;
  }();
  return f;
}

// A hand-made one-frame dataset that localizes (flat ground, a square room of walls around
// the robot); each case below breaks one of its files.
const char* const kMapYaml =
    "format: ugvreg-map-1\nresolution_m: 0.5\norigin_x_m: 0\norigin_y_m: 20\nwidth_px: "
    "40\nheight_px: 40\n";
const char* const kCalibration =
    "format: ugvreg-calibration-1\n"
    "T_base_lidar: {translation_m: [0, 0, 0.8], rotation_xyzw: [0, 0, 0, 1]}\n"
    "lidar: {model: HDL-32E, rotation_hz: 10}\n";

std::string room_pcd() {
  std::string points;
  int n = 0;
  for (int i = 0; i < 360; ++i) {
    const double a = i * M_PI / 180.0, c = std::cos(a), s = std::sin(a);
    const double t = 6.0 / std::max(std::abs(c), std::abs(s));  // walls of a 12 m square
    for (double z : {-0.5, 0.5, 1.5}) {
      char line[96];
      std::snprintf(line, sizeof line, "%.3f %.3f %.3f\n", t * c, t * s, z);
      points += line;
      ++n;
    }
  }
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH " +
         std::to_string(n) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " + std::to_string(n) +
         "\nDATA ascii\n" + points;
}

fs::path minimal_dataset(const fs::path& d) {
  write(d / "sensor/aerial/map.yaml", kMapYaml);
  write(d / "sensor/calibration.yaml", kCalibration);
  write(d / "sensor/frames.csv",
        "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1,1.0,scans/000001.pcd,\n");
  write(d / "sensor/slam.txt", "0 0 0 0 0 0 0 1\n1 0.5 0 0 0 0 0 1\n");
  write(d / "sensor/scans/000000.pcd", room_pcd());
  write(d / "sensor/scans/000001.pcd", room_pcd());
  cv::Mat dem(40, 40, CV_32F, cv::Scalar(0.0f));
  for (int i = 0; i < 40; ++i) {  // a wall all round the map
    dem.at<float>(0, i) = dem.at<float>(39, i) = dem.at<float>(i, 0) = dem.at<float>(i, 39) = 5.0f;
  }
  cv::imwrite((d / "sensor/aerial/orthophoto.png").string(),
              cv::Mat(40, 40, CV_8UC3, cv::Scalar(90, 90, 90)));
  cv::imwrite((d / "sensor/aerial/dem.tiff").string(), dem);
  return d;
}

std::string localize_minimal(const fs::path& dir) {
  return "localize --method range --cache '' --dataset " + q(dir / "ds") + " --out " +
         q(dir / "est");
}

struct Case {
  const char* id;    // the row in docs/RELIABILITY.md
  const char* what;  // the row's text
  // Makes the case's files in `dir` and returns the arguments to ugvreg.
  std::function<std::string(const fs::path& dir)> setup;
  // Each must appear in stderr; "{dir}" stands for the case's folder.
  std::vector<std::string> expect;
  bool run_in_dir = false;  // run with `dir` as the current folder
  int exit_code =
      1;  // 1: bad input; 2: a bad command line (an option's value, a missing file named on it)
};

std::vector<Case> cases() {
  const Fixture& f = fixture();
  const std::string sim = "simulate --scenario " + q(f.scenario);
  const std::string loc = "localize --method range --cache '' --dataset " + q(f.dataset);
  auto user_files = [](const fs::path& d) {
    write(d / "notes.txt", "a user's file\n");
    write(d / "theirs/thesis.tex", "a user's folder\n");
  };
  auto dataset_with = [](const fs::path& d, const std::string& file, const std::string& text) {
    minimal_dataset(d / "ds");
    write(d / "ds" / file, text);
    return localize_minimal(d);
  };
  auto dem_with = [](const fs::path& d, const cv::Mat& dem) {
    minimal_dataset(d / "ds");
    cv::imwrite((d / "ds/sensor/aerial/dem.tiff").string(), dem);
    return localize_minimal(d);
  };
  cv::Mat noise(40, 40, CV_32F);
  cv::randu(noise, 0.0f, 10.0f);
  cv::Mat nodata(40, 40, CV_32F, cv::Scalar(-9999.0f));
  nodata(cv::Rect(10, 10, 3, 3)).setTo(0.0f);
  return {
      // --- --out ------------------------------------------------------------------------------
      {"O1",
       "simulate --out an existing file",
       [=](const fs::path& d) {
         user_files(d);
         return sim + " --out " + q(d / "notes.txt");
       },
       {"notes.txt", "not a folder"}},
      {"O2",
       "simulate --out an unrelated non-empty folder",
       [=](const fs::path& d) {
         user_files(d);
         return sim + " --out " + q(d / "theirs");
       },
       {"theirs", "was not written by ugvreg", "--overwrite"}},
      {"O3",
       "simulate --out ''",
       [=](const fs::path& d) {
         user_files(d);
         return sim + " --out ''";
       },
       {"--out is empty"}},
      {"O4",
       "simulate --out . (the current folder)",
       [=](const fs::path& d) {
         user_files(d);
         return sim + " --out .";
       },
       {"current folder"},
       true},
      {"O5",
       "simulate --out the folder holding the scenario",
       [=](const fs::path& d) {
         const fs::path s = write(d / "s.yaml", kTinyScenario);
         return "simulate --scenario " + q(s) + " --out " + q(d);
       },
       {"contains the input"}},
      {"O6",
       "localize --out the input dataset",
       [=](const fs::path&) { return loc + " --out " + q(f.dataset); },
       {"is the input", f.dataset.string()}},
      {"O7",
       "localize --out a folder inside the input dataset (its sensor/)",
       [=](const fs::path&) { return loc + " --out " + q(f.dataset / "sensor"); },
       {"inside the input"}},
      {"O8",
       "localize --out a folder that contains the input dataset",
       [=](const fs::path&) { return loc + " --out " + q(f.dir); },
       {"contains the input"}},
      {"O9",
       "localize --out .",
       [=](const fs::path& d) {
         user_files(d);
         return loc + " --out .";
       },
       {"current folder"},
       true},
      {"O10",
       "localize --out ''",
       [=](const fs::path&) { return loc + " --out ''"; },
       {"--out is empty"}},
      {"O11",
       "localize --out an existing file",
       [=](const fs::path& d) {
         user_files(d);
         return loc + " --out " + q(d / "notes.txt");
       },
       {"notes.txt", "not a folder"}},
      {"O12",
       "localize --out the output of another command (a dataset)",
       [=](const fs::path& d) {
         fs::create_directories(d);
         fs::copy(f.estimates, d / "ds_like");
         write(d / "ds_like/ugvreg-output.json", "{\"command\": \"simulate\"}\n");
         return loc + " --out " + q(d / "ds_like");
       },
       {"holds the output of `ugvreg simulate`"}},
      {"O13",
       "make-scene --out an unrelated non-empty folder",
       [=](const fs::path& d) {
         user_files(d);
         return "make-scene --size-m 60 --out " + q(d / "theirs");
       },
       {"theirs", "was not written by ugvreg"}},
      {"O14",
       "export-training --out an unrelated non-empty folder",
       [=](const fs::path& d) {
         user_files(d);
         return "export-training --seeds 101 --size-m 60 --out " + q(d / "theirs");
       },
       {"theirs", "was not written by ugvreg"}},
      {"O15",
       "train-segmenter --out the training folder it reads",
       [=](const fs::path& d) {
         fs::create_directories(d / "training");
         return "train-segmenter --data " + q(d / "training") + " --out " + q(d / "training");
       },
       {"is the input"}},
      {"O16",
       "train-segmenter --out an unrelated non-empty folder",
       [=](const fs::path& d) {
         user_files(d);
         fs::create_directories(d / "training");
         return "train-segmenter --data " + q(d / "training") + " --out " + q(d / "theirs");
       },
       {"theirs", "was not written by ugvreg"}},
      {"O17",
       "run --out an unrelated non-empty folder",
       [=](const fs::path& d) {
         user_files(d);
         return "run --runs 1 --semantics oracle --scenario " + q(f.scenario) + " --out " +
                q(d / "theirs");
       },
       {"theirs", "was not written by ugvreg"}},
      {"O18",
       "run --out an existing file",
       [=](const fs::path& d) {
         user_files(d);
         return "run --runs 1 --semantics oracle --scenario " + q(f.scenario) + " --out " +
                q(d / "notes.txt");
       },
       {"notes.txt", "not a folder"}},
      {"O19",
       "pcap-to-scans --out a folder whose frames.csv it did not write",
       [=](const fs::path& d) {
         write(d / "cap.pcap", "x");
         write(d / "sensor/frames.csv", "index,t_s,scan,image\n");
         return "pcap-to-scans --pcap " + q(d / "cap.pcap") + " --out " + q(d / "sensor");
       },
       {"frames.csv exists", "--overwrite"}},
      {"O20",
       "pcap-to-scans --out an existing file",
       [=](const fs::path& d) {
         user_files(d);
         write(d / "cap.pcap", "x");
         return "pcap-to-scans --pcap " + q(d / "cap.pcap") + " --out " + q(d / "notes.txt");
       },
       {"notes.txt", "not a folder"}},
      {"O21",
       "pcap-to-scans --out ''",
       [=](const fs::path& d) {
         write(d / "cap.pcap", "x");
         return "pcap-to-scans --pcap " + q(d / "cap.pcap") + " --out ''";
       },
       {"--out is empty"}},
      {"O22",
       "evaluate over evaluation files in a folder localize did not write",
       [=](const fs::path& d) {
         fs::create_directories(d / "mine");
         for (const char* n : {"online.txt", "full.txt"}) fs::copy(f.estimates / n, d / "mine" / n);
         write(d / "mine/evaluation.json", "{\"mine\": true}\n");
         return "evaluate --dataset " + q(f.dataset) + " --estimates " + q(d / "mine");
       },
       {"evaluation.json exists", "--overwrite"}},
      {"O23",
       "segment-eval --out an existing file",
       [=](const fs::path& d) {
         user_files(d);
         fs::create_directories(d / "models");
         return "segment-eval --dataset " + q(f.dataset) + " --models " + q(d / "models") +
                " --out " + q(d / "notes.txt");
       },
       {"notes.txt", "exists", "--overwrite"}},
      {"O24",
       "segment-eval --out a folder",
       [=](const fs::path& d) {
         user_files(d);
         fs::create_directories(d / "models");
         return "segment-eval --dataset " + q(f.dataset) + " --models " + q(d / "models") +
                " --out " + q(d / "theirs");
       },
       {"theirs", "is a folder"}},
      // --- evaluate ---------------------------------------------------------------------------
      {"E1",
       "evaluate an empty online.txt (was: mean 0.00 m, exit 0)",
       [=](const fs::path& d) {
         write(d / "est/online.txt", "");
         fs::copy(f.estimates / "full.txt", d / "est/full.txt");
         return "evaluate --dataset " + q(f.dataset) + " --estimates " + q(d / "est");
       },
       {"online.txt", "holds no poses"}},
      {"E2",
       "evaluate estimates at times the truth does not have",
       [=](const fs::path& d) {
         write(d / "est/online.txt", "12345.5 0 0 0 0 0 0 1\n");
         fs::copy(f.estimates / "full.txt", d / "est/full.txt");
         return "evaluate --dataset " + q(f.dataset) + " --estimates " + q(d / "est");
       },
       {"online.txt", "no truth"}},
      {"E3",
       "evaluate a good online.txt and a malformed full.txt: no errors_online.csv either",
       [=](const fs::path& d) {
         write(d / "est/online.txt", read_text(f.estimates / "online.txt"));
         write(d / "est/full.txt", "0 1 2\n");
         return "evaluate --dataset " + q(f.dataset) + " --estimates " + q(d / "est");
       },
       {"full.txt"}},
      {"E4",
       "evaluate a dataset without truth/",
       [=](const fs::path& d) {
         minimal_dataset(d / "ds");
         return "evaluate --dataset " + q(d / "ds") + " --estimates " + q(f.estimates);
       },
       {"truth/poses.txt", "not found"}},
      // --- the localizer's inputs -------------------------------------------------------------
      {"L1",
       "a PCD with more points than its header says",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/scans/000001.pcd", room_pcd() + "1 2 3\n");
       },
       {"000001.pcd"}},
      {"L2",
       "a PCD cut short",
       [=](const fs::path& d) {
         const std::string p = room_pcd();
         return dataset_with(d, "sensor/scans/000001.pcd", p.substr(0, p.size() - 300));
       },
       {"000001.pcd"}},
      {"L3",
       "a PCD whose POINTS is not WIDTH * HEIGHT",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/scans/000001.pcd",
                             std::regex_replace(room_pcd(), std::regex("POINTS \\d+"), "POINTS 7"));
       },
       {"000001.pcd", "POINTS"}},
      {"L4",
       "a binary PCD header claiming 4e9 points",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/scans/000001.pcd",
                             "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 "
                             "1\nWIDTH 4000000000\nHEIGHT 1\nPOINTS 4000000000\nDATA binary\nabc");
       },
       {"000001.pcd"}},
      {"L5",
       "a PCD with an unsupported field type",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/scans/000001.pcd",
             std::regex_replace(room_pcd(), std::regex("TYPE F F F"), "TYPE F F Q"));
       },
       {"000001.pcd", "TYPE"}},
      {"L6",
       "calibration: the LiDAR 99999 m above the base",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/calibration.yaml",
             std::regex_replace(kCalibration, std::regex("0, 0, 0.8"), "0, 0, 99999"));
       },
       {"calibration.yaml", "translation_m"}},
      {"L7",
       "calibration: a camera principal point at 1e308 px",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/calibration.yaml",
             std::string(kCalibration) +
                 "camera: {model: pinhole, width_px: 160, height_px: 120, fx_px: 80, fy_px: 80, "
                 "cx_px: 1e308, cy_px: 60}\nT_base_camera: {translation_m: [0.2, 0, 1], "
                 "rotation_xyzw: [-0.5, 0.5, -0.5, 0.5]}\n");
       },
       {"calibration.yaml", "cx_px"}},
      {"L8",
       "calibration: rotation_hz -2147483648",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/calibration.yaml",
                             std::regex_replace(kCalibration, std::regex("rotation_hz: 10"),
                                                "rotation_hz: -2147483648"));
       },
       {"calibration.yaml", "rotation_hz"}},
      {"L9",
       "calibration: another format tag",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/calibration.yaml",
                             std::regex_replace(kCalibration, std::regex("ugvreg-calibration-1"),
                                                "ros-camera-info"));
       },
       {"calibration.yaml", "format"}},
      {"L10",
       "calibration: a rotation that is not a unit quaternion",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/calibration.yaml",
             std::regex_replace(kCalibration, std::regex("0, 0, 0, 1\\]"), "0, 0, 0, 3]"));
       },
       {"calibration.yaml", "quaternion"}},
      {"L11",
       "map.yaml: resolution 0",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/aerial/map.yaml",
             std::regex_replace(kMapYaml, std::regex("resolution_m: 0.5"), "resolution_m: 0"));
       },
       {"map.yaml", "resolution_m"}},
      {"L12",
       "map.yaml: a width of 10^9 pixels",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/aerial/map.yaml",
             std::regex_replace(kMapYaml, std::regex("width_px: 40"), "width_px: 1000000000"));
       },
       {"map.yaml", "width_px"}},
      {"L13",
       "map.yaml: a duplicate key",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/aerial/map.yaml",
                             std::string(kMapYaml) + "resolution_m: 0.25\n");
       },
       {"map.yaml", "resolution_m"}},
      {"L14",
       "a DEM whose size disagrees with map.yaml",
       [=](const fs::path& d) { return dem_with(d, cv::Mat(30, 40, CV_32F, cv::Scalar(0.0f))); },
       {"dem.tiff"}},
      {"L15",
       "a DEM of noise (no ground region: was localized on 1 pixel)",
       [=](const fs::path& d) { return dem_with(d, noise); },
       {"dem.tiff", "too little traversable ground"}},
      {"L16",
       "a DEM that is NoData (-9999) but for a 3 x 3 block (was: the block became the map)",
       [=](const fs::path& d) { return dem_with(d, nodata); },
       {"dem.tiff", "too little traversable ground"}},
      {"L17",
       "a DEM that is not an image",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/aerial/dem.tiff", "II*\x01garbage");
       },
       {"dem.tiff"}},
      {"L18",
       "frames.csv: a row with a missing field",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/frames.csv",
                             "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1\n");
       },
       {"frames.csv", "line 3"}},
      {"L19",
       "frames.csv: time going backwards",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/frames.csv",
             "index,t_s,scan,image\n0,1.0,scans/000000.pcd,\n1,0.5,scans/000001.pcd,\n");
       },
       {"frames.csv"}},
      {"L20",
       "frames.csv: a scan that does not exist",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/frames.csv",
             "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1,1.0,scans/000009.pcd,\n");
       },
       {"000009.pcd"}},
      {"L21",
       "frames.csv: a non-finite time",
       [=](const fs::path& d) {
         return dataset_with(
             d, "sensor/frames.csv",
             "index,t_s,scan,image\n0,0.0,scans/000000.pcd,\n1,nan,scans/000001.pcd,\n");
       },
       {"frames.csv"}},
      {"L22",
       "slam.txt: a malformed line",
       [=](const fs::path& d) {
         return dataset_with(d, "sensor/slam.txt", "0 0 0 0 0 0 0 1\n1 0.5 zero 0 0 0 0 1\n");
       },
       {"slam.txt", "line 2"}},
      {"L23",
       "slam.txt: fewer poses than frames",
       [=](const fs::path& d) { return dataset_with(d, "sensor/slam.txt", "0 0 0 0 0 0 0 1\n"); },
       {"slam.txt"}},
      {"L24",
       "a dataset without sensor/",
       [=](const fs::path& d) {
         fs::create_directories(d / "ds");
         return localize_minimal(d);
       },
       {"sensor"}},
      {"L25",
       "--heatmaps names a frame the dataset does not have",
       [=](const fs::path& d) {
         minimal_dataset(d / "ds");
         return localize_minimal(d) + " --heatmaps 0,7";
       },
       {"--heatmaps", "frame 7"}},
      {"L26",
       "--models holding files that are not segmenter models",
       [=](const fs::path& d) {
         minimal_dataset(d / "ds");
         for (const char* n : {"aerial.yml", "ground.yml"})
           write(d / "models" / n, "%YAML:1.0\n---\nformat: something-else\n");
         return "localize --method range-semantic --cache '' --models " + q(d / "models") +
                " --dataset " + q(d / "ds") + " --out " + q(d / "est");
       },
       {"models/", "not a segmenter model"}},
      {"L27",
       "pcap-to-scans on a file that is not a capture",
       [=](const fs::path& d) {
         write(d / "cap.pcap", "definitely not a pcap file, just text\n");
         return "pcap-to-scans --pcap " + q(d / "cap.pcap") + " --out " + q(d / "sensor");
       },
       {"cap.pcap", "magic"}},
      {"L28",
       "pcap-to-scans on an empty file",
       [=](const fs::path& d) {
         write(d / "cap.pcap", "");
         return "pcap-to-scans --pcap " + q(d / "cap.pcap") + " --out " + q(d / "sensor");
       },
       {"cap.pcap"}},
      // --- scenario files ---------------------------------------------------------------------
      {"S1",
       "a street route of 1e9 m (was: frames until the disk is full)",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nroute: {streets: {length_m: 1e9}}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "length_m"}},
      {"S2",
       "a frame period so short the route needs 4294967296 frames",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml", "format: ugvreg-scenario-1\nframes: {period_s: 1e-9}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "period_s"}},
      {"S3",
       "waypoints outside the site (was: a dataset with 0 LiDAR points, exit 0)",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nscene: {generate: {size_m: 60}}\nroute: "
                        "{waypoints_m: [[10, 10], [500, 10]]}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "waypoint"}},
      {"S4",
       "a duplicate top-level key (was: the first value won)",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml", "format: ugvreg-scenario-1\nseed: 1\nseed: 2\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "seed"}},
      {"S5",
       "a scalar where a section is expected",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml", "format: ugvreg-scenario-1\ncamera: 5\n")) + " --out " +
                q(d / "out");
       },
       {"s.yaml", "camera"}},
      {"S6",
       "a camera 100000 pixels wide",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml", "format: ugvreg-scenario-1\ncamera: {width_px: 100000}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "width_px"}},
      {"S7",
       "10^9 particles",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nlocalizer: {num_particles: 1000000000}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "num_particles"}},
      {"S8",
       "a site of 10^6 m",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nscene: {generate: {size_m: 1000000}}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "size_m"}},
      {"S9",
       "a waypoint that is not a pair of numbers",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nroute: {waypoints_m: [[10, 10], [20]]}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "waypoints_m"}},
      {"S10",
       "a duplicate key inside a section",
       [=](const fs::path& d) {
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nroute: {speed_mps: 1, speed_mps: 2}\n")) +
                " --out " + q(d / "out");
       },
       {"s.yaml", "speed_mps"}},
      {"S11",
       "a scene folder whose OBJ file is missing",
       [=](const fs::path& d) {
         fs::copy(fs::path(UGVREG_SOURCE_DIR) / "scenes/courtyard", d / "scene",
                  fs::copy_options::recursive);
         fs::remove(d / "scene/static.obj");
         return "simulate --scenario " +
                q(write(d / "s.yaml",
                        "format: ugvreg-scenario-1\nscene: {file: scene/scene.yaml}\n")) +
                " --out " + q(d / "out");
       },
       {".obj"}},
      {"S12",
       "the scenario file does not exist",
       [=](const fs::path& d) {
         return "simulate --scenario " + q(d / "nowhere.yaml") + " --out " + q(d / "out");
       },
       {"nowhere.yaml"},
       false,
       2},
      // --- options ----------------------------------------------------------------------------
      {"C1",
       "run --runs 0",
       [=](const fs::path& d) {
         return "run --runs 0 --scenario " + q(f.scenario) + " --out " + q(d / "out");
       },
       {"--runs"}},
      {"C2",
       "localize --seed abc",
       [=](const fs::path& d) { return loc + " --seed abc --out " + q(d / "out"); },
       {"--seed", "abc"},
       false,
       2},
      {"C3",
       "localize --method foo",
       [=](const fs::path& d) { return loc + " --method foo --out " + q(d / "out"); },
       {"--method", "foo"},
       false,
       2},
      {"C4",
       "pcap-to-scans --every 0",
       [=](const fs::path& d) {
         write(d / "cap.pcap", "x");
         return "pcap-to-scans --every 0 --pcap " + q(d / "cap.pcap") + " --out " + q(d / "out");
       },
       {"--every"}},
      {"C5",
       "make-scene --size-m -5",
       [=](const fs::path& d) { return "make-scene --size-m -5 --out " + q(d / "out"); },
       {"size_m"}},
      {"C6",
       "make-scene --size-m 1e9",
       [=](const fs::path& d) { return "make-scene --size-m 1e9 --out " + q(d / "out"); },
       {"size_m"}},
      {"C7",
       "export-training --tiles -1",
       [=](const fs::path& d) {
         return "export-training --seeds 101 --size-m 60 --tiles -1 --out " + q(d / "out");
       },
       {"tile"}},
      {"C8",
       "train-segmenter --trees 0 on a missing folder",
       [=](const fs::path& d) {
         return "train-segmenter --trees 0 --data " + q(d / "nowhere") + " --out " + q(d / "out");
       },
       {"--data", "nowhere"},
       false,
       2},
      {"C9",
       "run --check with a malformed check file",
       [=](const fs::path& d) {
         return "run --runs 1 --semantics oracle --scenario " + q(f.scenario) + " --check " +
                q(write(d / "check.yaml", "RANGE: [1\n")) + " --out " + q(d / "out");
       },
       {"check.yaml"}},
      {"C10",
       "segment-eval --every 0",
       [=](const fs::path& d) {
         fs::create_directories(d / "models");
         return "segment-eval --every 0 --dataset " + q(f.dataset) + " --models " + q(d / "models");
       },
       {"--every"}},
  };
}

std::string replace_dir(std::string s, const fs::path& dir) {
  for (std::size_t at; (at = s.find("{dir}")) != std::string::npos;) s.replace(at, 5, dir.string());
  return s;
}

}  // namespace

TEST_CASE("the hand-made dataset of the L cases localizes as it is", "[reliability]") {
  const fs::path d = kRoot / "minimal";
  minimal_dataset(d / "ds");
  const cli::Streams r = cli::run(localize_minimal(d));
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK(fs::exists(d / "est" / "online.txt"));
}

TEST_CASE(
    "hostile inputs and --out folders: exit 1, the file and the problem named, nothing lost or "
    "left",
    "[reliability]") {
  const Fixture& f = fixture();
  const cli::Snapshot fixture_before = cli::snapshot(f.dir);
  for (const Case& c : cases()) {
    const fs::path dir = kRoot / "cases" / c.id;
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string args = c.setup(dir);
    const cli::Snapshot before = cli::snapshot(dir);
    const cli::Streams r = c.run_in_dir ? cli::run_in(dir, args) : cli::run(args);
    INFO(c.id << ": " << c.what << "\nugvreg " << args << "\nexit " << r.exit_code
              << "\nstderr: " << r.err);
    CHECK(r.exit_code == c.exit_code);
    for (const std::string& e : c.expect) CHECK_THAT(r.err, Catch::Contains(replace_dir(e, dir)));
    CHECK_THAT(r.err, Catch::Contains("ugvreg: error: "));
    CHECK(cli::difference(before, cli::snapshot(dir)) == "");
    CHECK(cli::difference(fixture_before, cli::snapshot(f.dir)) == "");
  }
}

TEST_CASE("docs/RELIABILITY.md lists exactly the cases this test runs", "[reliability]") {
  const std::string doc = read_text(fs::path(UGVREG_SOURCE_DIR) / "docs" / "RELIABILITY.md");
  std::set<std::string> documented, tested;
  const std::regex row("\\| ([OELSC][0-9]+) \\|.*");
  std::istringstream lines(doc);
  std::smatch m;
  for (std::string line; std::getline(lines, line);)
    if (std::regex_match(line, m, row)) documented.insert(m[1]);
  for (const Case& c : cases()) tested.insert(c.id);
  CHECK(documented == tested);
  CHECK(tested.size() >= 60);
}

// --- The success side of the policy ------------------------------------------------------------

TEST_CASE(
    "an earlier output of the same command is replaced whole, --overwrite replaces a user's folder",
    "[reliability]") {
  const Fixture& f = fixture();
  const fs::path d = kRoot / "replace";
  fs::remove_all(d);
  // The paper's tracker: its estimates depend on the seed, so the second run's differ.
  const std::string loc = "localize --method range --tracker paper --cache " + q(f.cache) +
                          " --dataset " + q(f.dataset);
  REQUIRE(cli::run(loc + " --out " + q(d / "est") + " --seed 1").exit_code == 0);
  const std::string first = read_text(d / "est/online.txt");
  write(d / "est/stale.txt", "left by hand\n");
  REQUIRE(cli::run(loc + " --out " + q(d / "est") + " --seed 2").exit_code == 0);
  CHECK(read_text(d / "est/online.txt") != first);
  CHECK_FALSE(fs::exists(d / "est/stale.txt"));  // replaced whole, not merged
  CHECK(read_text(d / "est/ugvreg-output.json").find("\"localize\"") != std::string::npos);
  write(d / "theirs/thesis.tex", "a user's folder\n");
  const cli::Streams r = cli::run(loc + " --out " + q(d / "theirs") + " --overwrite");
  INFO(r.err);
  CHECK(r.exit_code == 0);
  CHECK(fs::exists(d / "theirs/online.txt"));
  CHECK_FALSE(fs::exists(d / "theirs/thesis.tex"));
  for (const auto& e : fs::directory_iterator(d)) CHECK(e.path().filename().string()[0] != '.');
}

TEST_CASE("pcap-to-scans merges into a dataset's sensor/ and touches nothing else there",
          "[reliability]") {
  const Fixture& f = fixture();
  const fs::path d = kRoot / "merge";
  fs::remove_all(d);
  fs::create_directories(d);
  fs::copy(f.dataset, d / "ds", fs::copy_options::recursive);
  const fs::path sensor = d / "ds" / "sensor";
  REQUIRE(fs::exists(sensor / "lidar.pcap"));
  cli::Snapshot others = cli::snapshot(sensor);
  for (auto it = others.begin(); it != others.end();)
    it = (it->first == "frames.csv" || it->first.rfind("scans", 0) == 0) ? others.erase(it)
                                                                         : std::next(it);
  const std::string args =
      "pcap-to-scans --pcap " + q(sensor / "lidar.pcap") + " --out " + q(sensor);
  // frames.csv is the simulator's: replaced only when asked.
  const cli::Streams refused = cli::run(args);
  CHECK(refused.exit_code == 1);
  CHECK_THAT(refused.err, Catch::Contains("frames.csv exists"));
  const cli::Streams merged = cli::run(args + " --overwrite");
  INFO(merged.err);
  REQUIRE(merged.exit_code == 0);
  cli::Snapshot after = cli::snapshot(sensor);
  for (const auto& [path, v] : others) {
    INFO(path);
    CHECK(after[path] == v);
  }
  CHECK(fs::exists(sensor / "scans/000000.pcd"));
  CHECK(read_text(sensor / "frames.csv")
            .rfind("index,t_s,scan,image\n0,0.000000,scans/000000.pcd,", 0) == 0);
  // A second merge needs no --overwrite: scans/ and frames.csv are its own now.
  CHECK(cli::run(args).exit_code == 0);
  for (const auto& e : fs::directory_iterator(sensor))
    CHECK(e.path().filename().string()[0] != '.');
}

TEST_CASE("a corrupt descriptor cache is recomputed and gives the same estimates",
          "[reliability]") {
  const Fixture& f = fixture();
  const fs::path d = kRoot / "cache_case";
  fs::remove_all(d);
  const fs::path cache = d / "cache";
  const std::string loc =
      "localize --method range --cache " + q(cache) + " --dataset " + q(f.dataset) + " --out ";
  REQUIRE(cli::run(loc + q(d / "est0")).exit_code == 0);
  const std::string reference = read_text(d / "est0/online.txt");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(cache)) files.push_back(e.path());
  REQUIRE(files.size() == 1);
  const std::string good = read_text(files[0]);
  std::string flipped = good, huge = good;
  flipped[good.size() / 3] =
      static_cast<char>(flipped[good.size() / 3] ^ 0x40);  // inside the pixel list or ranges
  for (int i = 8; i < 16; ++i)
    huge[static_cast<std::size_t>(i)] = '\x7f';  // the pixel count: ~9e18
  int k = 1;
  for (const std::string& bad :
       {flipped, huge, good.substr(0, good.size() / 2), std::string("UGVDESC3")}) {
    write(files[0], bad);
    const fs::path est = d / ("est" + std::to_string(k++));
    const cli::Streams r = cli::run(loc + q(est));
    INFO(r.err << r.out);
    REQUIRE(r.exit_code == 0);
    CHECK(r.out.find("from cache") == std::string::npos);  // recomputed
    CHECK(read_text(est / "online.txt") == reference);
    CHECK(read_text(files[0]) == good);  // and rewritten
  }
}

// --- kill -9 ----------------------------------------------------------------------------------

namespace {

// Starts ugvreg with `args` (no shell; output discarded), returns its pid.
pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  std::string exe = UGVREG_EXE;
  argv.push_back(exe.data());
  std::vector<std::string> copy = args;
  for (std::string& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(rc == 0);
  return pid;
}

// Runs to the end; the exit code.
int finish(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// `out` holds either exactly the earlier output, or a complete new one (its manifest names
// `command`), or the earlier output was moved aside by a process killed between its two renames
// (the next command puts it back).
bool intact(const fs::path& out, const cli::Snapshot& earlier, const std::string& command,
            pid_t killed) {
  if (cli::snapshot(out) == earlier) return true;
  if (fs::exists(out) &&
      read_text(out / "ugvreg-output.json").find("\"" + command + "\"") != std::string::npos)
    return true;
  const fs::path aside =
      out.parent_path() / ("." + out.filename().string() + ".old-" + std::to_string(killed));
  return !fs::exists(out) && cli::snapshot(aside) == earlier;
}

// Hidden staging or moved-aside folders left beside `out`.
std::vector<std::string> leftovers(const fs::path& out) {
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(out.parent_path())) {
    const std::string name = e.path().filename().string();
    if (name.rfind("." + out.filename().string() + ".", 0) == 0 ||
        name.rfind(".." + out.filename().string() + ".", 0) == 0)
      left.push_back(name);
  }
  return left;
}

struct Killable {
  const char* command;
  std::vector<std::string> args;  // without --out
  std::vector<std::string>
      parts;  // the folders below --out that are outputs of their own ("" = --out itself)
  const char* part_command;  // the command named in each part's manifest
};

}  // namespace

TEST_CASE(
    "commands killed with SIGKILL at random points: earlier outputs intact, nothing partial once "
    "rerun",
    "[reliability]") {
  const Fixture& f = fixture();
  const fs::path d = kRoot / "kill";
  fs::remove_all(d);
  fs::create_directories(d);
  // Training data for train-segmenter, made once.
  REQUIRE(cli::run("export-training --seeds 101 --size-m 60 --tiles 2 --images 2 --out " +
                   q(d / "training"))
              .exit_code == 0);
  const std::string cache = (d / "cache").string();
  const std::vector<Killable> commands = {
      {"simulate", {"simulate", "--scenario", f.scenario.string()}, {""}, "simulate"},
      {"localize",
       {"localize", "--method", "range", "--cache", cache, "--dataset", f.dataset.string()},
       {""},
       "localize"},
      {"train-segmenter",
       {"train-segmenter", "--trees", "4", "--samples", "4000", "--data",
        (d / "training").string()},
       {""},
       "train-segmenter"},
      {"run",
       {"run", "--runs", "1", "--semantics", "oracle", "--cache", cache, "--scenario",
        f.scenario.string()},
       {"dataset", "results"},
       nullptr},
  };
  std::mt19937 rng(20261217);
  for (const Killable& k : commands) {
    const fs::path out = d / (std::string(k.command) + "_out");
    std::vector<std::string> args = k.args;
    args.insert(args.end(), {"--out", out.string()});
    // The earlier output, and how long the command takes.
    const auto t0 = std::chrono::steady_clock::now();
    REQUIRE(finish(spawn(args)) == 0);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<cli::Snapshot> earlier;
    for (const std::string& part : k.parts)
      earlier.push_back(cli::snapshot(part.empty() ? out : out / part));
    int killed_before_the_end = 0;
    for (int trial = 0; trial < 4; ++trial) {
      const double at = std::uniform_real_distribution<double>(0.0, 1.1 * seconds)(rng);
      const pid_t pid = spawn(args);
      std::this_thread::sleep_for(std::chrono::duration<double>(at));
      ::kill(pid, SIGKILL);
      int status = 0;
      ::waitpid(pid, &status, 0);
      killed_before_the_end += WIFSIGNALED(status) ? 1 : 0;
      for (std::size_t p = 0; p < k.parts.size(); ++p) {
        const fs::path part = k.parts[p].empty() ? out : out / k.parts[p];
        INFO(k.command << " killed after " << at << " s of " << seconds << " s, part '"
                       << k.parts[p] << "'");
        CHECK(intact(
            part, earlier[p],
            k.part_command ? k.part_command : (k.parts[p] == "dataset" ? "simulate" : "run"), pid));
      }
      // The next run cleans up after the killed one and completes.
      REQUIRE(finish(spawn(args)) == 0);
      for (const std::string& part : k.parts) {
        const fs::path folder = part.empty() ? out : out / part;
        INFO(k.command << ": left beside " << folder);
        CHECK(leftovers(folder).empty());
        earlier[&part - &k.parts[0]] = cli::snapshot(folder);
      }
    }
    INFO(k.command);
    CHECK(killed_before_the_end >= 1);  // the trials did interrupt it
  }
}
