#include "sweep_command.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "cmd_localize.hpp"
#include "cmd_segment.hpp"
#include "output.hpp"
#include "provenance.hpp"
#include "report.hpp"
#include "run_command.hpp"
#include "run_prepare.hpp"
#include "scenario_yaml.hpp"
#include "sweep.hpp"
#include "sweep_gate.hpp"
#include "sweep_shard.hpp"
#include "sweep_stats.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

json read_json(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot be read");
  std::stringstream s;
  s << in.rdbuf();
  try {
    return json::parse(s.str());
  } catch (const json::exception& e) {
    throw ConfigError(file.string() + ": malformed JSON: " + e.what());
  }
}

fs::path shard_dir(const Plan& plan, int index) {
  char name[16];
  std::snprintf(name, sizeof name, "%04d", index);
  return plan.dir / "shards" / name;
}
fs::path dataset_dir(const Plan& plan, const std::string& id) { return plan.dir / "datasets" / id; }
fs::path segmentation_file(const Plan& plan, const std::string& id) {
  return plan.dir / "segmentation" / (id + ".json");
}
bool shard_done(const Plan& plan, int index) {
  return fs::exists(shard_dir(plan, index) / "shard.json");
}

// ---------------------------------------------------------------------------------------------
struct PlanArgs {
  fs::path sweep, out, models;
  std::optional<fs::path> cache;
  bool overwrite = false;
};

int cmd_plan(const PlanArgs& a) {
  const Sweep sweep = load_sweep(a.sweep);
  const Plan plan = write_plan(sweep, a.sweep, a.out, {a.models, cache_dir(a.cache), a.overwrite});
  std::size_t done = 0;
  for (const PlanShard& s : plan.shards) done += shard_done(plan, s.index) ? 1 : 0;
  std::printf(
      "plan: %s (%zu shards, %zu done; %zu datasets%s)\nnext: ugvreg sweep prepare --plan %s\n",
      a.out.c_str(), plan.shards.size(), done, plan.datasets.size(),
      plan.train_models ? ", segmenters to train" : "", a.out.c_str());
  return 0;
}

// Prerequisites, each skipped when done: datasets (simulated once each), the segmenters, the
// segmentation figures of each dataset; then prepared.json, which `sweep run` waits for.
int cmd_prepare(const fs::path& dir) {
  const Plan plan = read_plan(dir);
  for (const json& d : plan.json.at("datasets")) {
    const std::string id = d.at("id").get<std::string>();
    const fs::path out = dataset_dir(plan, id);
    if (fs::exists(out / "dataset.yaml") && manifest_command(out) == "simulate") {
      std::printf("dataset %s: done\n", id.c_str());
      continue;
    }
    const fs::path scenario_file = dir / d.at("scenario_file").get<std::string>();
    std::printf("dataset %s: simulating %s\n", id.c_str(), scenario_file.c_str());
    std::fflush(stdout);
    simulate_dataset(load_scenario(scenario_file), scenario_file, out);
  }
  if (plan.train_models && !has_models(plan.models)) train_models(dir / "training", plan.models);
  if (plan.semantics == Semantics::kLearned) {
    for (const std::string& id : plan.datasets) {
      const fs::path file = segmentation_file(plan, id);
      if (fs::exists(file)) continue;
      fs::create_directories(file.parent_path());
      segmentation_figures(dataset_dir(plan, id), plan.models, file);
    }
  }
  write_file_atomically(
      dir / "prepared.json",
      json{{"datasets", plan.datasets}, {"provenance", provenance_json()}}.dump(2) + "\n");
  std::printf(
      "prepared: %s (%zu datasets)\nnext: ugvreg sweep run --plan %s --shard I, for I in `ugvreg "
      "sweep list --plan %s`\n",
      dir.c_str(), plan.datasets.size(), dir.c_str(), dir.c_str());
  return 0;
}

int cmd_list(const fs::path& dir, bool pending) {
  const Plan plan = read_plan(dir);
  for (const PlanShard& s : plan.shards)
    if (!pending || !shard_done(plan, s.index)) std::printf("%d\n", s.index);
  return 0;
}

// One shard, idempotently: a finished shard (shard.json in place) is skipped; a killed one left
// only its staging folder, which OutputFolder removes before the shard is run again.
int run_one(const Plan& plan, const PlanShard& s) {
  const fs::path out_dir = shard_dir(plan, s.index);
  if (shard_done(plan, s.index)) {
    std::printf("shard %d (%s, seeds %zu): done, skipped\n", s.index, s.result.c_str(),
                s.seeds.size());
    return 0;
  }
  const auto t0 = std::chrono::steady_clock::now();
  fs::create_directories(out_dir.parent_path());
  OutputFolder out(out_dir, "sweep run", {}, true);
  ShardJob job{plan.dir / s.scenario_file,
               load_scenario(plan.dir / s.scenario_file),
               s.result,
               dataset_dir(plan, s.dataset),
               plan.semantics,
               plan.models,
               plan.cache,
               s.seeds,
               s.first};
  run_shard(job, out);
  out.commit();
  std::printf("shard %d (%s, seeds %zu): ran in %.1f s\n", s.index, s.result.c_str(),
              s.seeds.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  std::fflush(stdout);
  return 0;
}

int cmd_run(const fs::path& dir, const std::vector<int>& shards) {
  const Plan plan = read_plan(dir);
  if (!fs::exists(dir / "prepared.json"))
    throw ConfigError(dir.string() +
                      ": the prerequisites are not ready; run `ugvreg sweep prepare --plan " +
                      dir.string() + "` first");
  for (int i : shards)
    if (i < 0 || i >= static_cast<int>(plan.shards.size()))
      throw ConfigError("--shard " + std::to_string(i) + ": the plan has shards 0.." +
                        std::to_string(plan.shards.size() - 1));
  if (shards.empty())
    for (const PlanShard& s : plan.shards) run_one(plan, s);
  for (int i : shards) run_one(plan, plan.shards[static_cast<std::size_t>(i)]);
  return 0;
}

struct AggregateArgs {
  fs::path plan, compare, baselines;
};

int cmd_aggregate(const AggregateArgs& a) {
  const Plan plan = read_plan(a.plan);
  std::vector<int> missing;
  std::map<std::string, std::vector<json>> records;
  std::vector<std::string> order;  // results in plan order
  json timing = json::object();
  for (const PlanShard& s : plan.shards) {
    if (!shard_done(plan, s.index)) {
      missing.push_back(s.index);
      continue;
    }
    json r = read_json(shard_dir(plan, s.index) / "shard.json");
    timing[std::to_string(s.index)] = r.at("timing");
    if (!records.count(s.result)) order.push_back(s.result);
    records[s.result].push_back(std::move(r));
  }
  if (!missing.empty()) {
    std::string list;
    for (int i : missing) list += (list.empty() ? "" : " ") + std::to_string(i);
    throw ConfigError(a.plan.string() + ": " + std::to_string(missing.size()) +
                      " shards not done: " + list + " (run them with `ugvreg sweep run --plan " +
                      a.plan.string() + " --shard I`)");
  }
  // Shards of different builds do not mix: a plan belongs to one build (plan anew after a change).
  for (const auto& [key, list] : records)
    for (const json& r : list)
      if (r.at("provenance") != records.begin()->second.front().at("provenance"))
        throw ConfigError(a.plan.string() + ": shards of different builds (" +
                          r.at("provenance").dump() + " and " +
                          records.begin()->second.front().at("provenance").dump() +
                          "); plan the sweep into a new folder");
  const json older = a.compare.empty() ? json() : read_json(a.compare);
  OutputFolder out(a.plan / "aggregate", "sweep aggregate", {}, true);
  json results = json::object(), gates = json::object();
  bool pass = true;
  std::map<std::string, json> point_of;
  for (const json& p : plan.json.at("points")) point_of[p.at("id").get<std::string>()] = p;
  for (const std::string& key : order) {
    const PlanShard* first = nullptr;
    for (const PlanShard& s : plan.shards)
      if (s.result == key && s.first) first = &s;
    const json seg = plan.semantics == Semantics::kLearned
                         ? read_json(segmentation_file(plan, first->dataset))
                         : json();
    json r = merge_result(records[key], seg);
    const json& point = point_of.at(first->point);
    r["point"] = first->point;
    r["label"] = point.at("label");
    r["overrides"] = point.at("overrides");
    const fs::path baseline_file =
        a.baselines.empty() ? fs::path() : a.baselines / (first->scenario + ".json");
    if (!baseline_file.empty() && fs::exists(baseline_file)) {
      const GateReport g = gate(r, read_baseline(baseline_file));
      print_gate(g, key + " vs " + baseline_file.string());
      gates[key] = g.to_json();
      pass = pass && g.pass();
    }
    // The report of each result, from the pictures of the shard holding its first seed.
    json first_record;
    for (const json& rec : records[key])
      if (rec.at("first").get<bool>()) first_record = rec;
    write_report(report_inputs(r, first_record, shard_dir(plan, first->index),
                               dataset_dir(plan, first->dataset)),
                 out.path(fs::path("reports") / key));
    results[key] = std::move(r);
  }
  const json metrics{
      {"format", "ugvreg-sweep-metrics-1"}, {"sweep", plan.json.at("sweep")},
      {"seeds", plan.json.at("seeds")},     {"semantics", semantics_name(plan.semantics)},
      {"provenance", provenance_json()},    {"results", results}};
  write_file_atomically(out.path("metrics.json"), metrics.dump(2) + "\n");
  write_file_atomically(out.path("timing.json"), timing.dump(2) + "\n");
  json comparison;
  if (!older.is_null()) {
    comparison = compare_metrics(older, metrics);
    write_file_atomically(out.path("comparison.json"), comparison.dump(2) + "\n");
  }
  if (!gates.empty()) write_file_atomically(out.path("gate.json"), gates.dump(2) + "\n");
  write_file_atomically(out.path("index.html"),
                        sweep_page(metrics, comparison, gates.empty() ? json() : gates));
  out.commit();
  std::printf("%-34s %-28s %9s %9s %9s %9s\n", "result", "grid point", "RANGE", "R-SEM", "R-GRID",
              "R-SEM-GRID");
  for (const std::string& key : order) {
    const json& v = results[key]["variants"];
    const auto m = [&v](const char* name) {
      return v.contains(name) ? v[name]["mean_truth_m"].get<double>() : -1.0;
    };
    std::printf("%-34s %-28s %9.3f %9.3f %9.3f %9.3f\n", key.c_str(),
                results[key]["label"].get<std::string>().c_str(), m("RANGE"), m("RANGE-SEMANTIC"),
                m("RANGE-GRID"), m("RANGE-SEMANTIC-GRID"));
  }
  std::printf("metrics: %s\npage:    %s\n", (a.plan / "aggregate/metrics.json").c_str(),
              (a.plan / "aggregate/index.html").c_str());
  if (!pass) {
    std::fprintf(
        stderr,
        "ugvreg: regression gate failed (a result is worse than its baseline beyond its spread)\n");
    return 3;
  }
  return 0;
}

struct BaselineArgs {
  fs::path metrics, out;
  std::string result;
};

int cmd_baseline(const BaselineArgs& a) {
  const json m = read_json(a.metrics);
  json result = m;
  if (m.contains("results")) {
    if (a.result.empty() || !m["results"].contains(a.result))
      throw ConfigError(
          a.metrics.string() +
          ": a sweep's metrics: name one of its results with --result (scenario@point)");
    result = m["results"][a.result];
  }
  if (!result.contains("variants") || !result.contains("provenance"))
    throw ConfigError(a.metrics.string() +
                      ": not the metrics.json of `ugvreg run` or `ugvreg sweep aggregate`");
  check_output_file(a.out, {a.metrics}, true);
  write_file_atomically(a.out, make_baseline(result).dump(1) + "\n");
  std::printf("baseline: %s (%s, %zu runs, commit %s)\n", a.out.c_str(),
              result["scenario"].get<std::string>().c_str(), result["seeds"].size(),
              result["provenance"]["git_commit"].get<std::string>().c_str());
  return 0;
}

}  // namespace

void add_sweep_commands(CLI::App& app) {
  auto* sweep = app.add_subcommand(
      "sweep", "Sweeps over scenarios, grids of overrides and seeds, in shards (docs/SWEEPS.md)");
  sweep->require_subcommand(1);

  auto pa = std::make_shared<PlanArgs>();
  auto* plan = sweep->add_subcommand(
      "plan", "Expand a sweep file into a plan folder of shards and prerequisites");
  plan->add_option("--sweep", pa->sweep, "Sweep file (docs/SWEEPS.md)")
      ->required()
      ->check(CLI::ExistingFile);
  plan->add_option("--out", pa->out, "Plan folder")->required();
  plan->add_option("--models", pa->models,
                   "Segmenter models (default: prepare trains them into the plan)")
      ->check(CLI::ExistingDirectory);
  plan->add_option("--cache", pa->cache,
                   "Descriptor cache folder (default $XDG_CACHE_HOME/ugvreg; '' for none)");
  plan->add_flag("--overwrite", pa->overwrite,
                 "Replace a plan folder of another sweep, with its results");
  plan->callback([pa] { run_command([&] { return cmd_plan(*pa); }); });

  auto dir = std::make_shared<fs::path>();
  auto* prepare = sweep->add_subcommand(
      "prepare", "Simulate each dataset once and train the segmenters once (skips what is done)");
  prepare->add_option("--plan", *dir, "Plan folder")->required()->check(CLI::ExistingDirectory);
  prepare->callback([dir] { run_command([&] { return cmd_prepare(*dir); }); });

  auto pending = std::make_shared<bool>(false);
  auto* list = sweep->add_subcommand("list", "Print the plan's shard indices, one a line");
  list->add_option("--plan", *dir, "Plan folder")->required()->check(CLI::ExistingDirectory);
  list->add_flag("--pending", *pending, "Only the shards not done");
  list->callback([dir, pending] { run_command([&] { return cmd_list(*dir, *pending); }); });

  auto shards = std::make_shared<std::vector<int>>();
  auto* run = sweep->add_subcommand(
      "run", "Run shards (all, in order, without --shard); a finished shard is skipped");
  run->add_option("--plan", *dir, "Plan folder")->required()->check(CLI::ExistingDirectory);
  run->add_option("--shard", *shards, "Shard index (repeatable)");
  run->callback([dir, shards] { run_command([&] { return cmd_run(*dir, *shards); }); });

  auto aa = std::make_shared<AggregateArgs>();
  auto* aggregate = sweep->add_subcommand(
      "aggregate", "Merge the shards into aggregate/metrics.json, the sweep page and reports");
  aggregate->add_option("--plan", aa->plan, "Plan folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  aggregate
      ->add_option(
          "--compare", aa->compare,
          "An earlier sweep's aggregate/metrics.json (or run's): differences ± standard errors")
      ->check(CLI::ExistingFile);
  aggregate
      ->add_option("--baselines", aa->baselines,
                   "Gate each result against BASELINES/<scenario>.json (exit 3 if worse)")
      ->check(CLI::ExistingDirectory);
  aggregate->callback([aa] { run_command([&] { return cmd_aggregate(*aa); }); });

  auto ba = std::make_shared<BaselineArgs>();
  auto* baseline = sweep->add_subcommand(
      "baseline", "Write a gate baseline from a metrics.json (run's, or one result of a sweep's)");
  baseline
      ->add_option("--metrics", ba->metrics,
                   "metrics.json of `ugvreg run` or `ugvreg sweep aggregate`")
      ->required()
      ->check(CLI::ExistingFile);
  baseline->add_option("--result", ba->result, "The sweep's result (scenario@point)");
  baseline
      ->add_option("--out", ba->out, "Baseline file to write (scenarios/baselines/<scenario>.json)")
      ->required();
  baseline->callback([ba] { run_command([&] { return cmd_baseline(*ba); }); });
}

}  // namespace ugvreg
