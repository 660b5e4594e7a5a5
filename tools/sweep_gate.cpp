#include "sweep_gate.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "provenance.hpp"
#include "sweep_stats.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using ConfigError = std::runtime_error;  // a bad check or baseline file: the message names it

// The check file (docs/SCENARIOS.md): variants, each with bounds. On every variant: mean_truth_m,
// mean_gps_m (<=) and below (a variant whose mean error vs truth must be larger). On the online
// variants (RANGE, RANGE-SEMANTIC and their -GRID twins) also the tracking metrics:
// mean_tracking_m, p95_tracking_m, max_tracking_m, mean_heading_tracking_deg, first_fix_frame
// (<=), calibration_min (>=), calibration_max (<=), and for the faults of truth/faults.yaml
// lost_within_frames and recovered_within_frames (<=, every fault that has the figure; never is
// a failure).
const char* const kVariants[] = {
    "RANGE",      "RANGE-FULL",      "RANGE-SEMANTIC",      "RANGE-SEMANTIC-FULL",
    "RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC-GRID", "RANGE-SEMANTIC-GRID-FULL"};
const char* const kOnlineUpper[] = {"mean_tracking_m", "p95_tracking_m", "max_tracking_m",
                                    "mean_heading_tracking_deg", "first_fix_frame"};

bool online_variant(const std::string& name) {
  return name.size() < 5 || name.compare(name.size() - 5, 5, "-FULL") != 0;
}

YAML::Node load_check(const fs::path& check_file) {
  try {
    return YAML::LoadFile(check_file.string());
  } catch (const YAML::Exception& e) {
    throw ConfigError(check_file.string() + ": malformed YAML: " + e.what());
  }
}

void validate_check_file(const fs::path& check_file) {
  const YAML::Node bounds = load_check(check_file);
  if (!bounds.IsMap())
    throw ConfigError(check_file.string() + ": must map variants to their bounds");
  for (const auto& variant : bounds) {
    const std::string name = variant.first.Scalar();
    if (std::find(std::begin(kVariants), std::end(kVariants), name) == std::end(kVariants))
      throw ConfigError(check_file.string() + ": unknown variant '" + name + "'");
    if (!variant.second.IsMap())
      throw ConfigError(check_file.string() + ": '" + name + "' must map bounds to values");
    for (const auto& bound : variant.second) {
      const std::string key = bound.first.Scalar();
      const bool common = key == "below" || key == "mean_truth_m" || key == "mean_gps_m";
      const bool online = std::find(std::begin(kOnlineUpper), std::end(kOnlineUpper), key) !=
                              std::end(kOnlineUpper) ||
                          key == "calibration_min" || key == "calibration_max" ||
                          key == "lost_within_frames" || key == "recovered_within_frames";
      if (!common && !(online && online_variant(name)))
        throw ConfigError(check_file.string() + ": '" + name + "." + key +
                          "' is not a bound of this variant (docs/SCENARIOS.md)");
      if (key == "below") {
        if (!bound.second.IsScalar() || std::find(std::begin(kVariants), std::end(kVariants),
                                                  bound.second.Scalar()) == std::end(kVariants))
          throw ConfigError(check_file.string() + ": '" + name + ".below' names unknown variant '" +
                            bound.second.Scalar() + "'");
        continue;
      }
      try {
        (void)bound.second.as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError(check_file.string() + ": '" + name + "." + key + "' must be a number");
      }
    }
  }
}

// Compares the metrics with the bounds of a check file; prints every comparison.
bool check_result(const json& metrics, const fs::path& check_file) {
  const YAML::Node bounds = load_check(check_file);
  bool ok = true;
  auto report = [&ok](const std::string& name, const std::string& what, double value,
                      const char* op, double limit, bool pass) {
    std::printf("check %-26s %-26s %8.3f %s %8.3f  %s\n", name.c_str(), what.c_str(), value, op,
                limit, pass ? "ok" : "FAILED");
    ok = ok && pass;
  };
  for (const auto& variant : bounds) {
    const std::string name = variant.first.as<std::string>();
    const json& v = metrics["variants"][name];
    for (const auto& bound : variant.second) {
      const std::string key = bound.first.as<std::string>();
      if (key == "below") {  // this variant's error vs truth is smaller than another's
        const std::string other = bound.second.as<std::string>();
        report(name, "below " + other, v["mean_truth_m"].get<double>(), "< ",
               metrics["variants"][other]["mean_truth_m"].get<double>(),
               v["mean_truth_m"].get<double>() <
                   metrics["variants"][other]["mean_truth_m"].get<double>());
        continue;
      }
      const double limit = bound.second.as<double>();
      if (key == "mean_truth_m" || key == "mean_gps_m") {
        report(name, key, v[key].get<double>(), "<=", limit, v[key].get<double>() <= limit);
      } else if (key == "calibration_min" || key == "calibration_max") {
        const double c = v["online"]["calibration_95"].get<double>();
        report(name, key == "calibration_min" ? "calibration_95 >=" : "calibration_95 <=", c,
               key == "calibration_min" ? ">=" : "<=", limit,
               key == "calibration_min" ? c >= limit : c <= limit);
      } else if (key == "lost_within_frames" || key == "recovered_within_frames") {
        const std::string figure =
            key == "lost_within_frames" ? "lost_after_frames" : "recovered_after_frames";
        for (const json& f : v["online"]["faults"]) {
          if (f[figure].is_null()) continue;
          const int n = f[figure].get<int>();
          report(name,
                 f["type"].get<std::string>() + "@" + std::to_string(f["first_frame"].get<int>()) +
                     " " + figure,
                 n, "<=", limit, n >= 0 && n <= limit);
        }
      } else {
        const double value = v["online"][key].get<double>();
        report(name, key, value, "<=", limit,
               value <= limit && !(key == "first_fix_frame" && value < 0));
      }
    }
  }
  // The paper's finding on every scenario without faults: the FULL fit is no worse than online
  // (a kidnapping or a SLAM reset breaks the one similarity FULL fits).
  if (metrics["faults"].empty()) {
    for (const char* v : {"RANGE", "RANGE-SEMANTIC"}) {
      const double online = metrics["variants"][v]["mean_truth_m"].get<double>();
      const double full =
          metrics["variants"][std::string(v) + "-FULL"]["mean_truth_m"].get<double>();
      report(v, "FULL <= online", full, "<=", online, full <= online);
    }
  }
  return ok;
}

// The gated metrics (every per-run metric but the GPS difference and the frame counts) and their
// absolute tolerances: a change smaller than this never fails the gate, however small the spread.
struct Gated {
  const char* metric;
  bool online;  // from the `online` block (online variants)
  double tolerance;
};
const Gated kGated[] = {
    {"mean_truth_m", false, 0.05},
    {"median_truth_m", false, 0.05},
    {"p95_truth_m", false, 0.10},
    {"max_truth_m", false, 0.25},
    {"mean_heading_deg", false, 0.5},
    {"first_fix_s", false, 1.0},
    {"mean_tracking_m", true, 0.05},
    {"median_tracking_m", true, 0.05},
    {"p95_tracking_m", true, 0.10},
    {"max_tracking_m", true, 0.25},
    {"mean_heading_tracking_deg", true, 0.5},
    {"first_fix_frame", true, 1.0},
    {"calibration_95", true, 0.03},
};

std::vector<double> worse_is_larger(const std::string& metric, std::vector<double> v) {
  if (metric == "calibration_95")
    for (double& x : v) x = std::abs(x - 0.95);
  if (metric == "first_fix_s" || metric == "first_fix_frame")
    v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return x < 0; }), v.end());
  return v;
}

double mean_of(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}
double stderr_of(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean_of(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
}

std::vector<double> runs_of(const json& stats, const std::string& metric) {
  if (!stats.contains(metric)) return {};
  std::vector<double> v = stats.at(metric).at("runs").get<std::vector<double>>();
  for (std::size_t k = 0; k < stats.at(metric).value("never", std::size_t{0}); ++k)
    v.push_back(-1.0);
  return v;
}

}  // namespace

void validate_check(const fs::path& check_file) { validate_check_file(check_file); }
bool passes_check(const json& result, const fs::path& check_file) {
  return check_result(result, check_file);
}

json make_baseline(const json& result) {
  json variants = json::object();
  for (const auto& [name, v] : result.at("variants").items()) {
    if (!v.contains("stats")) continue;
    for (const auto& [metric, s] : v.at("stats").items())
      variants[name][metric] = runs_of(v.at("stats"), metric);
  }
  return {{"format", "ugvreg-baseline-1"},         {"scenario", result.at("scenario")},
          {"provenance", result.at("provenance")}, {"seeds", result.at("seeds")},
          {"semantics", result.at("semantics")},   {"variants", variants}};
}

json read_baseline(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  json b;
  try {
    b = json::parse(text.str());
  } catch (const json::exception& e) {
    throw ConfigError(file.string() + ": malformed JSON: " + e.what());
  }
  if (!b.is_object() || !b.contains("format") || b["format"] != "ugvreg-baseline-1" ||
      !b.contains("variants") || !b["variants"].is_object())
    throw ConfigError(
        file.string() +
        ": not a baseline (format 'ugvreg-baseline-1' with 'variants'; docs/SWEEPS.md)");
  for (const auto& [name, metrics] : b["variants"].items())
    for (const auto& [metric, runs] : metrics.items())
      if (!runs.is_array() ||
          std::any_of(runs.begin(), runs.end(), [](const json& x) { return !x.is_number(); }))
        throw ConfigError(file.string() + ": '" + name + "." + metric +
                          "' must be a list of per-run numbers");
  return b;
}

json GateReport::to_json() const {
  json lines_json = json::array();
  for (const GateLine& l : lines)
    lines_json.push_back({{"variant", l.variant},
                          {"metric", l.metric},
                          {"baseline", l.baseline},
                          {"value", l.value},
                          {"difference", l.difference},
                          {"allowed", l.allowed},
                          {"verdict", l.verdict}});
  return {{"pass", pass()}, {"worse", worse}, {"better", better}, {"lines", lines_json}};
}

GateReport gate(const json& result, const json& baseline) {
  GateReport report;
  for (const auto& [name, v] : result.at("variants").items()) {
    if (!v.contains("stats") || !baseline.at("variants").contains(name)) continue;
    const json& b = baseline.at("variants").at(name);
    for (const Gated& g : kGated) {
      if (!v.at("stats").contains(g.metric) || !b.contains(g.metric)) continue;
      const std::vector<double> now_all = runs_of(v.at("stats"), g.metric),
                                base_all = b.at(g.metric).get<std::vector<double>>();
      const std::vector<double> now = worse_is_larger(g.metric, now_all),
                                base = worse_is_larger(g.metric, base_all);
      GateLine line{name, g.metric, mean_of(base), mean_of(now), 0, 0, "same"};
      // A first fix that a baseline run had and this one never gets is worse whatever the times.
      const long never_now = static_cast<long>(now_all.size() - now.size()),
                 never_base = static_cast<long>(base_all.size() - base.size());
      const double share_now =
          now_all.empty() ? 0
                          : static_cast<double>(never_now) / static_cast<double>(now_all.size());
      const double share_base =
          base_all.empty() ? 0
                           : static_cast<double>(never_base) / static_cast<double>(base_all.size());
      if (share_now != share_base) {
        line.verdict = share_now > share_base ? "worse" : "better";
        line.metric += " (runs without a fix)";
        line.baseline = share_base;
        line.value = share_now;
        line.difference = share_now - share_base;
      } else if (!now.empty() && !base.empty()) {
        line.difference = line.value - line.baseline;
        line.allowed = std::max(3.0 * std::hypot(stderr_of(now), stderr_of(base)), g.tolerance);
        if (line.difference > line.allowed)
          line.verdict = "worse";
        else if (line.difference < -line.allowed)
          line.verdict = "better";
      }
      if (line.verdict == "worse") ++report.worse;
      if (line.verdict == "better") ++report.better;
      report.lines.push_back(line);
    }
  }
  return report;
}

void print_gate(const GateReport& r, const std::string& what) {
  for (const GateLine& l : r.lines) {
    if (l.verdict == "same") continue;
    std::printf("gate  %-26s %-40s %9.3f -> %9.3f (%+.3f, allowed %.3f)  %s\n", l.variant.c_str(),
                l.metric.c_str(), l.baseline, l.value, l.difference, l.allowed,
                l.verdict == "worse" ? "WORSE" : "better");
  }
  std::printf("gate %s: %s (%zu figures, %d worse, %d better than the baseline)%s\n", what.c_str(),
              r.pass() ? "pass" : "FAILED", r.lines.size(), r.worse, r.better,
              r.better > 0 && r.pass() ? "; refresh the baseline (docs/SWEEPS.md, \"Gates\")" : "");
}

}  // namespace ugvreg
