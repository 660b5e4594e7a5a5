#include "run_command.hpp"

#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "output.hpp"
#include "provenance.hpp"
#include "report.hpp"
#include "run_prepare.hpp"
#include "scenario_yaml.hpp"
#include "sweep.hpp"
#include "sweep_gate.hpp"
#include "sweep_shard.hpp"
#include "sweep_stats.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

// The report of one result from its first shard's record and pictures (`folder`).
ReportInputs report_inputs(const json& metrics, const json& first_shard, const fs::path& folder,
                           const fs::path& dataset_dir) {
  ReportInputs report{
      metrics, dataset_dir, {}, first_shard.value("t_s", std::vector<double>{}), {}};
  for (const json& f : first_shard.value("figures", json::array()))
    report.figures.push_back(
        {f.at("caption").get<std::string>(),
         cv::imread((folder / f.at("file").get<std::string>()).string(), cv::IMREAD_COLOR)});
  // The variants in the order of Table I, then the grid tracker's.
  for (const char* v : {"RANGE", "RANGE-FULL", "RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC",
                        "RANGE-SEMANTIC-FULL", "RANGE-SEMANTIC-GRID", "RANGE-SEMANTIC-GRID-FULL"})
    if (first_shard.contains("errors_first_seed_m") &&
        first_shard["errors_first_seed_m"].contains(v))
      report.errors.push_back(
          {v, first_shard["errors_first_seed_m"][v].get<std::vector<double>>()});
  return report;
}

int run_scenario(const RunOptions& o) {
  if (o.runs < 1 || o.runs > 1000) throw std::invalid_argument("--runs must be in [1, 1000]");
  // --out holds dataset/, training/, models/ and results/, each written whole by its own step
  // (output.hpp); the folder is marked as run's output before the first of them.
  check_output(o.out, "run", {o.scenario, o.models, o.check, o.baseline}, o.overwrite);
  GridPoint point{"p0", {}};
  for (const std::string& s : o.set) point.overrides.push_back(parse_override(s));
  Scenario scenario = load_scenario(o.scenario);
  // Checks that fail before any work: the check file, the baseline, the overrides.
  if (!o.check.empty()) validate_check(o.check);
  const json baseline = o.baseline.empty() ? json() : read_baseline(o.baseline);
  std::string materialized;
  if (!point.overrides.empty()) {
    YAML::Emitter y;
    y << apply_overrides(YAML::LoadFile(o.scenario.string()), o.scenario, point);
    materialized = "# " + o.scenario.string() + " with " + point.label() + " (ugvreg run --set)\n" +
                   y.c_str() + "\n";
  }
  fs::create_directories(o.out);
  if (manifest_command(o.out) != "run")
    write_file_atomically(
        o.out / kManifestName,
        json{{"command", "run"}, {"scenario", o.scenario.string()}}.dump(2) + "\n");
  fs::path scenario_file = o.scenario;
  if (!materialized.empty()) {
    scenario_file = o.out / "scenario.yaml";
    write_file_atomically(scenario_file, materialized);
    scenario = load_scenario(scenario_file);
  }
  const fs::path dataset_dir = o.out / "dataset";
  if (!(o.reuse_dataset && fs::exists(dataset_dir / "dataset.yaml")))
    simulate_dataset(scenario, scenario_file, dataset_dir);
  fs::path models = o.models;
  if (o.semantics == Semantics::kLearned && models.empty()) {
    models = o.out / "models";
    if (!has_models(models)) train_models(o.out / "training", models);
  }

  OutputFolder out(o.out / "results", "run", {}, true);
  ShardJob job{scenario_file, scenario,    scenario.simulation.name,
               dataset_dir,   o.semantics, models,
               o.cache,       {},          true};
  for (int k = 1; k <= o.runs; ++k) job.seeds.push_back(static_cast<std::uint64_t>(k));
  const json shard = run_shard(job, out);
  const json segmentation =
      o.semantics == Semantics::kLearned
          ? segmentation_figures(dataset_dir, models, out.path("segmentation.json"))
          : json();
  json metrics = merge_result({shard}, segmentation);
  if (!point.overrides.empty()) metrics["label"] = point.label();
  write_file_atomically(out.path("metrics.json"), metrics.dump(2) + "\n");
  write_file_atomically(
      out.path("timing.json"),
      json{{metrics["scenario"].get<std::string>(), shard.at("timing")}}.dump(2) + "\n");
  write_report(report_inputs(metrics, shard, out.staging(), dataset_dir), out.path("report"));
  GateReport gated;
  if (!baseline.is_null()) {
    gated = gate(metrics, baseline);
    write_file_atomically(out.path("gate.json"), gated.to_json().dump(2) + "\n");
  }
  out.commit();

  std::printf("%-26s %18s %18s\n", "variant", "vs truth (m)", "vs GPS (m)");
  for (const auto& [name, v] : metrics["variants"].items())
    std::printf("%-26s %9.3f ± %-6.3f %9.3f ± %-6.3f\n", name.c_str(),
                v["mean_truth_m"].get<double>(), v["stderr_truth_m"].get<double>(),
                v["mean_gps_m"].get<double>(), v["stderr_gps_m"].get<double>());
  std::printf("metrics: %s\nreport:  %s\nruns:    %s\n", (o.out / "results/metrics.json").c_str(),
              (o.out / "results/report/index.html").c_str(), (o.out / "results/runs").c_str());
  bool ok = true;
  if (!o.check.empty() && !passes_check(metrics, o.check)) {
    std::fprintf(stderr, "ugvreg: regression check %s failed\n", o.check.c_str());
    ok = false;
  }
  if (!baseline.is_null()) {
    print_gate(gated, metrics["scenario"].get<std::string>() + " vs " + o.baseline.string());
    if (!gated.pass()) {
      std::fprintf(
          stderr, "ugvreg: regression gate %s failed (worse than the baseline beyond its spread)\n",
          o.baseline.c_str());
      ok = false;
    }
  }
  return ok ? 0 : 3;
}

}  // namespace ugvreg
