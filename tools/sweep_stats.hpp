#pragma once
// Merging shards (docs/SWEEPS.md, "Metrics"): per-run values → per variant and metric the mean,
// median, p95, max, standard error and n; comparisons between two sweeps (difference ± combined
// standard error); the sweep page (one row per scenario × grid point, sortable).

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ugvreg {

struct Summary {
  std::size_t n = 0;
  double mean = 0, median = 0, p95 = 0, max = 0,
         stderr_mean = 0;  // stderr_mean: sd / sqrt(n), 0 for n < 2
};
Summary summarize(const std::vector<double>& values);

// A shard record's per-run metrics that merge_result summarises (docs/SWEEPS.md, "Metrics").
const std::vector<std::string>& run_metric_names();  // every variant
const std::vector<std::string>&
online_metric_names();  // online variants, from the run's `online` block

// The shard records (shard.json) of one result (one scenario at one grid point) → its metrics,
// in the layout of `ugvreg run`'s metrics.json (docs/SCENARIOS.md) with a `stats` block per
// variant: {metric: {mean, median, p95, max, stderr, n, runs}}. Runs are ordered by seed, so the
// figures do not depend on how the seeds were split into shards. `segmentation`: the dataset's
// segment-eval figures, or null.
nlohmann::json merge_result(std::vector<nlohmann::json> shards, const nlohmann::json& segmentation);

// For every result, variant and metric present in both `older` and `newer` (sweep metrics or one
// result of `ugvreg run`): {older, newer, difference, stderr, z}; stderr combines both sides.
nlohmann::json compare_metrics(const nlohmann::json& older, const nlohmann::json& newer);

// A self-contained HTML page (inline CSS and JS, no network): one row per result, the mean error
// vs truth ± standard error of each variant, the scenario linking to reports/<result>/index.html;
// click a header to sort. With `comparison`, each cell
// also shows its difference to the earlier sweep, marked beyond 3 standard errors; with `gate`
// (result → {"pass", "worse", "better"}), a gate column.
std::string sweep_page(const nlohmann::json& sweep_metrics, const nlohmann::json& comparison,
                       const nlohmann::json& gate);

}  // namespace ugvreg
