// Tests of the sweep's logic (docs/SWEEPS.md) on synthetic records: statistics against brute force,
// merging independent of how seeds were split into shards, comparisons, the gate's verdicts, and
// the expansion of a sweep file. The engines themselves run in tests/test_sweep.sh.

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "sweep.hpp"
#include "sweep_gate.hpp"
#include "sweep_stats.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;
using namespace ugvreg;

namespace {

// One run's record as run_shard writes it; the metrics are functions of the seed.
json run_record(std::uint64_t seed, double truth_m, bool online) {
  json r{{"seed", seed},
         {"mean_truth_m", truth_m},
         {"median_truth_m", truth_m * 0.9},
         {"p95_truth_m", truth_m * 2},
         {"max_truth_m", truth_m * 3},
         {"mean_gps_m", truth_m + 4},
         {"mean_heading_deg", 1.0},
         {"first_fix_s", seed == 2 ? -1.0 : 3.0}};
  if (online)
    r["online"] = {{"mean_tracking_m", truth_m * 0.5},
                   {"median_tracking_m", truth_m * 0.4},
                   {"p95_tracking_m", truth_m},
                   {"max_tracking_m", truth_m * 1.5},
                   {"mean_heading_tracking_deg", 1.0},
                   {"first_fix_frame", 2},
                   {"calibration_95", 0.95},
                   {"frames_localizing", 2},
                   {"frames_tracking", 20},
                   {"frames_lost", 0},
                   {"faults", json::array()}};
  return r;
}

double truth_of(std::uint64_t seed) {
  return 1.0 + 0.1 * static_cast<double>(seed % 7) + 0.01 * static_cast<double>(seed);
}

json shard(const std::vector<std::uint64_t>& seeds, bool first) {
  json online = json::array(), full = json::array();
  for (std::uint64_t k : seeds) {
    online.push_back(run_record(k, truth_of(k), true));
    full.push_back(run_record(k, truth_of(k) / 4, false));
  }
  json variants{{"RANGE", online}, {"RANGE-FULL", full}};
  if (first) variants["RANGE-GRID"] = json::array({run_record(seeds.front(), 0.8, true)});
  return {{"result", "s@p0"},
          {"scenario", "s"},
          {"seeds", seeds},
          {"first", first},
          {"frames", 20},
          {"semantics", "oracle"},
          {"provenance", {{"git_commit", "x"}}},
          {"variants", variants},
          {"faults", json::array()},
          {"independent_predictions", json::object()}};
}

}  // namespace

TEST_CASE("summarize equals brute-force mean, quantiles, max and standard error") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  for (int n : {1, 2, 3, 20}) {
    std::vector<double> v(static_cast<std::size_t>(n));
    for (double& x : v) x = u(rng);
    const Summary s = summarize(v);
    double mean = 0;
    for (double x : v) mean += x / n;
    double var = 0;
    for (double x : v) var += (x - mean) * (x - mean);
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    const auto q = [&sorted](double p) {  // linear interpolation between order statistics
      const double at = p * static_cast<double>(sorted.size() - 1);
      const std::size_t i = static_cast<std::size_t>(at);
      return i + 1 < sorted.size()
                 ? sorted[i] + (at - static_cast<double>(i)) * (sorted[i + 1] - sorted[i])
                 : sorted[i];
    };
    CHECK(s.n == v.size());
    CHECK(s.mean == Approx(mean).epsilon(1e-12));
    CHECK(s.median == Approx(q(0.5)).epsilon(1e-12));
    CHECK(s.p95 == Approx(q(0.95)).epsilon(1e-12));
    CHECK(s.max == sorted.back());
    CHECK(s.stderr_mean == Approx(n < 2 ? 0.0 : std::sqrt(var / (n - 1) / n)).margin(1e-12));
  }
}

TEST_CASE(
    "merging gives the same metrics however the seeds were split into shards and in whatever "
    "order") {
  const json one = merge_result({shard({1, 2, 3, 4, 5, 6}, true)}, json());
  const json split =
      merge_result({shard({5, 6}, false), shard({1, 2}, true), shard({3, 4}, false)}, json());
  CHECK(one.dump() == split.dump());
  const json& r = one["variants"]["RANGE"];
  CHECK(r["runs_truth_m"].size() == 6);
  CHECK(r["runs_truth_m"][0].get<double>() == truth_of(1));
  CHECK(r["stats"]["p95_truth_m"]["n"] == 6);
  CHECK(r["stats"]["first_fix_s"]["n"] == 5);  // seed 2 never got a fix
  CHECK(r["stats"]["first_fix_s"]["never"] == 1);
  CHECK(r["stats"]["calibration_95"]["mean"].get<double>() == Approx(0.95));
  CHECK(r["online"]["frames_tracking"] == 20);                       // the first seed's block
  CHECK(one["variants"]["RANGE-GRID"]["runs_truth_m"].size() == 1);  // the grid tracker: once
  CHECK_FALSE(one["variants"]["RANGE-FULL"].contains("online"));
}

TEST_CASE("a comparison gives the difference of the means and the combined standard error") {
  const json a = merge_result({shard({1, 2, 3}, true)}, json());
  json later = shard({1, 2, 3}, true);
  for (json& run : later["variants"]["RANGE"])
    run["mean_truth_m"] = run["mean_truth_m"].get<double>() + 0.5;
  const json b = merge_result({later}, json());
  const json c = compare_metrics(a, b);
  const json& m = c["s"]["RANGE"]["mean_truth_m"];
  CHECK(m["difference"].get<double>() == Approx(0.5));
  const double se = a["variants"]["RANGE"]["stats"]["mean_truth_m"]["stderr"].get<double>();
  CHECK(m["stderr"].get<double>() == Approx(std::sqrt(2.0) * se));  // same spread on both sides
}

TEST_CASE(
    "the gate fails beyond max(3 SE, tolerance), reports improvements, and passes an unchanged "
    "result") {
  const json base_result = merge_result({shard({1, 2, 3, 4, 5}, true)}, json());
  const json baseline = make_baseline(base_result);
  SECTION("unchanged") {
    const GateReport g = gate(base_result, baseline);
    CHECK(g.pass());
    CHECK(g.better == 0);
    CHECK(g.lines.size() > 10);
  }
  const double se =
      base_result["variants"]["RANGE"]["stats"]["mean_truth_m"]["stderr"].get<double>();
  REQUIRE(se > 0.02);
  const auto shifted = [&](const char* variant, double by_m) {
    json s = shard({1, 2, 3, 4, 5}, true);
    for (json& run : s["variants"][variant])
      run["mean_truth_m"] = run["mean_truth_m"].get<double>() + by_m;
    return merge_result({s}, json());
  };
  const auto verdict = [](const GateReport& g, const std::string& variant,
                          const std::string& metric) {
    for (const GateLine& l : g.lines)
      if (l.variant == variant && l.metric == metric) return l.verdict;
    return std::string("missing");
  };
  // 3 SE of the difference = 3 * sqrt(2) * se: a shift of 4.5 se fails, of 4 se does not.
  CHECK(verdict(gate(shifted("RANGE", 4.5 * se), baseline), "RANGE", "mean_truth_m") == "worse");
  CHECK_FALSE(gate(shifted("RANGE", 4.5 * se), baseline).pass());
  CHECK(verdict(gate(shifted("RANGE", 4.0 * se), baseline), "RANGE", "mean_truth_m") == "same");
  CHECK(verdict(gate(shifted("RANGE", -4.5 * se), baseline), "RANGE", "mean_truth_m") == "better");
  CHECK(gate(shifted("RANGE", -4.5 * se), baseline).pass());
  // Zero spread (the grid tracker): the tolerance of 0.05 m decides.
  CHECK(verdict(gate(shifted("RANGE-GRID", 0.04), baseline), "RANGE-GRID", "mean_truth_m") ==
        "same");
  CHECK(verdict(gate(shifted("RANGE-GRID", 0.06), baseline), "RANGE-GRID", "mean_truth_m") ==
        "worse");
  // Calibration is judged by its distance from 0.95, in both directions.
  json s = shard({1, 2, 3, 4, 5}, true);
  for (json& run : s["variants"]["RANGE-GRID"]) run["online"]["calibration_95"] = 0.995;
  CHECK(verdict(gate(merge_result({s}, json()), baseline), "RANGE-GRID", "calibration_95") ==
        "worse");
  // Runs that lose their first fix are worse, whatever the times of the others.
  s = shard({1, 2, 3, 4, 5}, true);
  s["variants"]["RANGE"][0]["first_fix_s"] = -1.0;
  CHECK(verdict(gate(merge_result({s}, json()), baseline), "RANGE",
                "first_fix_s (runs without a fix)") == "worse");
}

TEST_CASE(
    "a sweep file expands into its grid's Cartesian product and overrides reach the scenario") {
  const fs::path dir = empty_temp_dir("test_sweep");
  const fs::path scenario = dir / "s.yaml";
  std::ofstream(scenario)
      << "format: ugvreg-scenario-1\nname: s\nseed: 1\nscene:\n  file: scene/scene.yaml\n"
         "localizer: {num_particles: 300}\n";
  const fs::path file = dir / "sweep.yaml";
  std::ofstream(file)
      << "format: ugvreg-sweep-1\nscenarios: [s.yaml]\noverrides: {route.streets.length_m: 30}\n"
         "grid:\n  localizer.range_threshold_m: [4, 5, 6]\n  localizer.num_particles: [100, "
         "200]\nseeds: [4, 5]\n";
  const Sweep sw = load_sweep(file);
  CHECK(sw.name == "sweep");
  REQUIRE(sw.points.size() == 6);
  CHECK(sw.seeds == std::vector<std::uint64_t>{4, 5});
  CHECK(sw.points[1].id == "p1");
  CHECK(sw.points[1].label() ==
        "length_m=30, range_threshold_m=4, num_particles=200");  // the first key varies slowest
  CHECK(sw.points[5].label() == "length_m=30, range_threshold_m=6, num_particles=200");
  const YAML::Node out = apply_overrides(YAML::LoadFile(scenario.string()), scenario, sw.points[5]);
  CHECK(out["localizer"]["num_particles"].as<int>() == 200);
  CHECK(out["localizer"]["range_threshold_m"].as<double>() == 6.0);
  CHECK(out["route"]["streets"]["length_m"].as<double>() == 30.0);
  CHECK(fs::path(out["scene"]["file"].as<std::string>()) ==
        (dir / "scene/scene.yaml").lexically_normal());
  // Bad sweep files name the file and the key.
  const auto error_of = [&](const std::string& text) {
    std::ofstream(file) << text;
    try {
      load_sweep(file);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(error_of("format: ugvreg-sweep-1\nscenarios: [s.yaml]\nseeds: 0\n").find("'seeds'") !=
        std::string::npos);
  CHECK(
      error_of("format: ugvreg-sweep-1\nscenarios: [nope.yaml]\nseeds: 2\n").find("missing file") !=
      std::string::npos);
  CHECK(error_of("format: ugvreg-sweep-1\nscenarios: [s.yaml]\nseeds: 2\ngrid: {a.b: []}\n")
            .find("'grid.a.b'") != std::string::npos);
  CHECK(error_of("format: ugvreg-sweep-1\nscenarios: [s.yaml]\nseeds: [1, 1]\n").find("twice") !=
        std::string::npos);
  CHECK(error_of("format: ugvreg-sweep-1\nscenarios: [s.yaml]\nseeds: 2\nshards: 3\n")
            .find("'shards'") != std::string::npos);
  CHECK(error_of("scenarios: [s.yaml]\nseeds: 2\n").find("'format'") != std::string::npos);
}
