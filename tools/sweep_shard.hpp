#pragma once
// One shard of a sweep (docs/SWEEPS.md): the eight variants of one scenario at one grid point
// over some seeds, on a dataset simulated before. `ugvreg run` is one shard holding all seeds.
// Observation (the seed-independent part) runs once per method; the paper's tracker once per
// seed; the grid tracker, which does not use the seed, once, in the shard that holds the point's
// first seed.

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "output.hpp"
#include "scenario_yaml.hpp"
#include "semantics_option.hpp"

namespace ugvreg {

struct ShardJob {
  std::filesystem::path scenario_file;  // for messages and the record
  Scenario scenario;
  std::string result;             // "<scenario>@<point>" (sweep) or the scenario's name (run)
  std::filesystem::path dataset;  // simulated dataset folder
  Semantics semantics = Semantics::kLearned;
  std::filesystem::path models;  // segmenter models (learned)
  std::filesystem::path cache;   // descriptor cache (empty: none)
  std::vector<std::uint64_t> seeds;
  bool first = true;  // holds the point's first seed: grid tracker and pictures
};

// Runs the shard, writing into `out`'s staging folder:
//   runs/<TRACKER-RUN>/seed-<k>/ (paper tracker) or runs/<TRACKER-RUN>/ (grid tracker), each with
//     online.txt and full.txt (TUM, docs/DATASET.md), frames.csv and estimates.csv; TRACKER-RUN is
//     RANGE, RANGE-SEMANTIC, RANGE-GRID or RANGE-SEMANTIC-GRID (the -FULL variants are full.txt);
//   with `first`: the pictures of the first seed (trajectories, heat maps, map labels) and the
//     variants' <name>_estimates.csv;
//   shard.json: the returned record (per variant, one entry per run with its seed and metrics;
//     the first seed's error over time; figures; timing).
nlohmann::json run_shard(const ShardJob& job, const OutputFolder& out);

}  // namespace ugvreg
