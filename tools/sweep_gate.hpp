#pragma once
// Regression checks of a result (one scenario at one grid point; docs/SWEEPS.md, "Gates"):
//   - check files (scenarios/checks/*.yaml, docs/SCENARIOS.md): fixed bounds, `below` orderings
//     and fault figures;
//   - baselines (scenarios/baselines/*.json): the per-run values of every variant and metric
//     from an earlier run and the commit that made them. The gate fails when a variant's mean is
//     worse than the baseline's by more than max(3 standard errors of the difference, the
//     metric's absolute tolerance), and reports improvements beyond the same margin, so that
//     baselines are refreshed in the commit that earned them.

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ugvreg {

// Throws ConfigError naming the file and the problem (before any work is done).
void validate_check(const std::filesystem::path& check_file);
// Compares a result with the bounds of a check file; prints every comparison.
bool passes_check(const nlohmann::json& result, const std::filesystem::path& check_file);

// The baseline of a result: {"format", "scenario", "provenance" (commit), "seeds", "semantics",
// "variants": {variant: {metric: [per-run values]}}}.
nlohmann::json make_baseline(const nlohmann::json& result);
nlohmann::json read_baseline(
    const std::filesystem::path& file);  // checked; ConfigError naming the file

struct GateLine {
  std::string variant, metric;
  double baseline = 0, value = 0, difference = 0, allowed = 0;  // allowed: max(3 SE, tolerance)
  std::string verdict;                                          // "worse", "better" or "same"
};
struct GateReport {
  std::vector<GateLine> lines;
  int worse = 0, better = 0;
  bool pass() const { return worse == 0; }
  nlohmann::json to_json() const;
};

// The gated metrics, in "worse is larger" form (calibration_95 as its distance from 0.95), and
// their absolute tolerances.
GateReport gate(const nlohmann::json& result, const nlohmann::json& baseline);
// Prints the lines that are not "same" and a one-line verdict, naming `what` (the result).
void print_gate(const GateReport& report, const std::string& what);

}  // namespace ugvreg
