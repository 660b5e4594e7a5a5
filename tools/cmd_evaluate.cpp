// `ugvreg evaluate` (cmd_evaluate.hpp).
#include "cmd_evaluate.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "command.hpp"
#include "evaluate.hpp"
#include "localizer/dataset.hpp"
#include "output.hpp"
#include "pictures.hpp"
#include "provenance.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

struct EvaluateArgs {
  fs::path dataset, estimates;
  bool overwrite = false;
};

json stats_json(const ErrorStats& s) {
  return {{"mean_m", s.mean_m},
          {"median_m", s.median_m},
          {"p95_m", s.p95_m},
          {"max_m", s.max_m},
          {"count", s.count}};
}

// evaluate adds its files to the estimates folder: everything is computed first, then each
// file is written atomically, so a failure writes nothing. Files of the same names that neither
// localize nor evaluate wrote are replaced only with --overwrite.
int cmd_evaluate(const EvaluateArgs& a) {
  const fs::path &dataset_dir = a.dataset, &estimates = a.estimates;
  const bool overwrite = a.overwrite;
  const char* const outputs[] = {"errors_online.csv", "errors_full.csv", "evaluation.json",
                                 "trajectory.png"};
  const std::string writer = manifest_command(estimates);
  if (writer != "localize" && !overwrite) {
    for (const char* name : outputs)
      if (fs::exists(fs::symlink_status(estimates / name)))
        throw OutputError("--estimates '" + estimates.string() + "': " + name +
                          " exists and the folder is not an output of `ugvreg localize`; "
                          "pass --overwrite to replace it");
  }
  const auto truth = localizer::read_tum(dataset_dir / "truth/poses.txt");
  const auto gps = localizer::read_tum(dataset_dir / "truth/gps.txt");
  json report;
  std::vector<std::pair<fs::path, TrajectoryErrors>> errors;
  std::vector<std::vector<localizer::StampedPose>> estimated;
  for (const char* name : {"online", "full"}) {
    const fs::path file = estimates / (std::string(name) + ".txt");
    estimated.push_back(localizer::read_tum(file));
    if (estimated.back().empty())
      throw localizer::DatasetError(file, "holds no poses: nothing to evaluate");
    const TrajectoryErrors e = evaluate_trajectory(estimated.back(), truth, gps, file);
    report[name] = {{"vs_truth", stats_json(e.vs_truth)},
                    {"vs_gps", stats_json(e.vs_gps)},
                    {"mean_heading_error_deg", e.mean_heading_error_deg},
                    {"time_to_first_fix_s", e.time_to_first_fix_s}};
    errors.emplace_back(estimates / (std::string("errors_") + name + ".csv"), e);
    std::printf(
        "%-6s vs truth: mean %.2f m, median %.2f m, p95 %.2f m, max %.2f m | vs GPS: mean %.2f m | "
        "heading %.1f deg | first fix %.0f s\n",
        name, e.vs_truth.mean_m, e.vs_truth.median_m, e.vs_truth.p95_m, e.vs_truth.max_m,
        e.vs_gps.mean_m, e.mean_heading_error_deg, e.time_to_first_fix_s);
  }
  // Every file is written to a temporary sibling first (the picture keeps its extension for the
  // encoder), then all are renamed into place.
  std::vector<std::pair<fs::path, fs::path>> staged;  // temporary -> final
  auto temporary = [&staged, &estimates](const std::string& name) {
    const fs::path final_file = estimates / name,
                   tmp = estimates / ("." + name + ".tmp-" + std::to_string(::getpid()) +
                                      fs::path(name).extension().string());
    staged.emplace_back(tmp, final_file);
    return tmp;
  };
  try {
    write_trajectory_picture(temporary("trajectory.png"), localizer::Dataset::open(dataset_dir),
                             estimated[0], estimated[1], truth, gps);
    for (const auto& [file, e] : errors) write_errors_csv(temporary(file.filename().string()), e);
    report["provenance"] = provenance_json();
    sim::write_text(temporary("evaluation.json"), report.dump(2) + "\n");
    for (const auto& [tmp, final_file] : staged) fs::rename(tmp, final_file);
  } catch (...) {
    std::error_code ignored;
    for (const auto& [tmp, final_file] : staged) fs::remove(tmp, ignored);
    throw;
  }
  std::printf("report: %s (evaluation.json, errors_*.csv, trajectory.png)\n", estimates.c_str());
  return 0;
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto ea = std::make_shared<EvaluateArgs>();
  auto* evaluate = app.add_subcommand(
      "evaluate", "Errors of estimates against the dataset's truth/ poses and GPS");
  evaluate->add_option("--dataset", ea->dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  evaluate->add_option("--estimates", ea->estimates, "Output folder of `ugvreg localize`")
      ->required()
      ->check(CLI::ExistingDirectory);
  evaluate->add_flag("--overwrite", ea->overwrite,
                     "Replace evaluation files in a folder ugvreg localize did not write");
  evaluate->callback([ea] { run_command([&] { return cmd_evaluate(*ea); }); });
}

}  // namespace ugvreg
