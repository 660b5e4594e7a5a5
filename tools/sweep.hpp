#pragma once
// Sweeps (docs/SWEEPS.md): a sweep file names scenarios, a grid of overrides and seeds; `sweep
// plan` expands it into a plan folder of shards and their shared prerequisites (each dataset
// simulated once, the segmenters trained once). Shards are independent: any engine (a loop,
// GNU parallel, a Slurm job array) runs them, each idempotently, and `sweep aggregate` merges
// them. The expansion is deterministic: the same sweep file gives the same shards, in order.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "semantics_option.hpp"

namespace ugvreg {

// A grid point: overrides of scenario keys, as dotted paths into the scenario file
// ("localizer.range_threshold_m", "route.streets.length_m") with YAML values.
struct GridPoint {
  std::string id;  // "p0", "p1", ... in expansion order
  std::vector<std::pair<std::string, YAML::Node>>
      overrides;              // the sweep's `overrides` first, then the grid's
  std::string label() const;  // "range_threshold_m=6" ("defaults" if none)
};

struct Sweep {
  std::string name;
  std::vector<std::filesystem::path> scenarios;  // absolute
  std::vector<GridPoint> points;  // the grid's Cartesian product (keys in file order)
  std::vector<std::uint64_t> seeds;
  int seeds_per_shard = 0;  // 0: all seeds of a point in one shard
  Semantics semantics = Semantics::kLearned;
};

// Reads and checks a sweep file; errors (ConfigError) name the file and the key.
Sweep load_sweep(const std::filesystem::path& file);

// `scenario` (a YAML mapping) with the point's overrides applied; a relative scene.file is made
// absolute against `scenario_file`'s folder so the result can live anywhere.
YAML::Node apply_overrides(const YAML::Node& scenario, const std::filesystem::path& scenario_file,
                           const GridPoint& point);

// Parses `--set KEY=VALUE` (VALUE is YAML: 6, [1, 2], {a: 1}) into an override.
std::pair<std::string, YAML::Node> parse_override(const std::string& text);

// The plan folder's plan.json (docs/SWEEPS.md, "Plan folder"): everything `sweep prepare`,
// `sweep run` and `sweep aggregate` need, paths relative to the plan folder except the inputs.
struct PlanShard {
  int index = 0;
  std::string result;                   // "<scenario>@<point>": what aggregate groups by
  std::string scenario, point;          // scenario name, point id
  std::filesystem::path scenario_file;  // the materialized scenario (plan-relative)
  std::string dataset;                  // dataset id (datasets/<id>)
  std::vector<std::uint64_t> seeds;
  bool first = false;  // holds the point's first seed: grid tracker, pictures
};

struct Plan {
  std::filesystem::path dir;
  nlohmann::json json;  // plan.json as written
  std::vector<PlanShard> shards;
  std::vector<std::string> datasets;  // ids, in order of first use
  std::filesystem::path models;       // absolute; plan/models when the plan trains them
  bool train_models = false;
  std::filesystem::path cache;  // descriptor cache (empty: none)
  Semantics semantics = Semantics::kLearned;
};

struct PlanOptions {
  std::filesystem::path
      models;                   // given segmenter models (empty: prepare trains them into the plan)
  std::filesystem::path cache;  // descriptor cache folder (empty: none)
  bool overwrite = false;
};

// Writes the plan folder: plan.json, scenarios/*.yaml (materialized and checked). Rerunning it
// on the same sweep keeps the folder and everything done in it; a different sweep needs
// `overwrite` (then the old plan's shards are removed).
Plan write_plan(const Sweep& sweep, const std::filesystem::path& sweep_file,
                const std::filesystem::path& dir, const PlanOptions& options);
Plan read_plan(const std::filesystem::path& dir);

// FNV-1a 64 of `text` as 16 hex digits: stable names for datasets.
std::string stable_hash(const std::string& text);

}  // namespace ugvreg
