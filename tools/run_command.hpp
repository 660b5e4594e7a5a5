#pragma once
// `ugvreg run`: a sweep of one scenario at one grid point, in one process (docs/SWEEPS.md):
// simulate the scenario once, run the eight variants over seeds 1..K as one shard, merge it
// into metrics.json and the HTML report, and check the result against a check file's bounds and
// a recorded baseline.

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "report.hpp"
#include "semantics_option.hpp"

namespace ugvreg {

struct RunOptions {
  std::filesystem::path scenario;
  std::filesystem::path out;
  int runs = 20;                              // seeds 1..runs (the paper: 20)
  Semantics semantics = Semantics::kLearned;  // the label source of the RANGE-SEMANTIC variants
  std::filesystem::path models;  // segmenter models; empty: export training data of other
                                 // sites and train them into out/models (kept for reuse)
  std::vector<std::string> set;  // --set KEY=VALUE overrides of scenario keys (a grid point)
  bool reuse_dataset = false;    // keep out/dataset if it exists
  bool overwrite = false;        // replace a non-empty --out that ugvreg run did not write
  std::optional<std::filesystem::path> cache_option;  // --cache as given
  std::filesystem::path cache;                        // the descriptor cache folder (empty: none)
  // Regression checks (docs/SCENARIOS.md, docs/SWEEPS.md): a YAML file of bounds, e.g.
  // `RANGE: {mean_truth_m: 6.0}`, and a baseline (scenarios/baselines/*.json); run_scenario
  // returns 3 if a bound is exceeded or the gate fails.
  std::filesystem::path check;
  std::filesystem::path baseline;
};

int run_scenario(const RunOptions& options);

// The report of one result: its metrics, and the record and pictures (in `folder`) of the shard
// that holds its first seed.
ReportInputs report_inputs(const nlohmann::json& metrics, const nlohmann::json& first_shard,
                           const std::filesystem::path& folder,
                           const std::filesystem::path& dataset_dir);

}  // namespace ugvreg
