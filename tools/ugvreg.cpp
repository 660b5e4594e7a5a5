// ugvreg <command>: the one command-line program. Each command parses its options, builds a
// library config, calls the library, and turns results and errors into files and messages.

#include <malloc.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <new>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cmd_localize.hpp"
#include "cmd_mcap.hpp"
#include "cmd_replay.hpp"
#include "cmd_segment.hpp"
#include "evaluate.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/pipeline.hpp"
#include "localizer/velodyne_pcap.hpp"
#include "output.hpp"
#include "pictures.hpp"
#include "provenance.hpp"
#include "run_command.hpp"
#include "scenario_yaml.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/scene_io.hpp"
#include "sim/simulate.hpp"
#include "sweep_command.hpp"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// Progress on stderr: a rewritten line on a terminal, a line every 10 % otherwise.
class Progress {
 public:
  void operator()(const std::string& stage, std::size_t done, std::size_t total) {
    if (total == 0) return;
    const int percent = static_cast<int>(100 * done / total);
    if (tty_) {
      std::fprintf(stderr, "\r%-8s %5zu/%zu (%3d%%)%s", stage.c_str(), done, total, percent,
                   done == total ? "\n" : "");
    } else if (stage != stage_ || percent >= next_ || done == total) {
      if (stage != stage_) next_ = 0;
      std::fprintf(stderr, "%s %zu/%zu (%d%%)\n", stage.c_str(), done, total, percent);
      next_ = percent + 10;
    }
    stage_ = stage;
  }

 private:
  bool tty_ = ::isatty(2) != 0;
  std::string stage_;
  int next_ = 0;
};

// ---------------------------------------------------------------------------------------------
int cmd_make_scene(std::uint64_t seed, float size_m, const std::string& layout, float max_grade,
                   const fs::path& out_dir, bool overwrite) {
  sim::SceneGeneratorConfig config;
  config.seed = seed;
  config.size_m = size_m;
  config.layout = layout == "organic" ? sim::SiteLayout::kOrganic : sim::SiteLayout::kGrid;
  config.max_grade = max_grade;
  ugvreg::OutputFolder out(out_dir, "make-scene", {}, overwrite);
  const sim::GeneratedSite site = sim::generate_scene(config);
  sim::save_scene(site.scene, &site.streets, out.staging());
  out.commit();
  std::printf("scene: %s/scene.yaml (%zu static triangles, %zu objects)\n", out_dir.c_str(),
              site.scene.static_mesh.triangles.size(), site.scene.objects.size());
  return 0;
}

int cmd_simulate(const fs::path& scenario_file, const fs::path& out,
                 std::optional<std::uint64_t> seed, bool overwrite) {
  ugvreg::Scenario scenario = ugvreg::load_scenario(scenario_file);
  if (seed) scenario.simulation.seed = *seed;
  // The inputs: the scenario, and the scene folder it names (empty for a generated scene).
  ugvreg::OutputFolder folder(
      out, "simulate", {scenario_file, scenario.simulation.scene_file.parent_path()}, overwrite);
  Progress progress;
  const sim::SimulationSummary s = sim::simulate(
      scenario.simulation, folder.staging(),
      [&progress](const sim::SimulationProgress& p) { progress(p.stage, p.done, p.total); });
  ugvreg::stamp_dataset_yaml(folder.staging());
  folder.commit();
  std::printf(
      "dataset: %s (%zu frames, %.0f m route, %zu points, %zu triangles, %zu changes, %.1f s)\n"
      "overview: %s\n",
      out.c_str(), s.num_frames, s.route_length_m, s.num_points, s.num_triangles, s.num_changes,
      s.seconds_total, (out / "truth/aerial/overview.png").c_str());
  return 0;
}

json stats_json(const ugvreg::ErrorStats& s) {
  return {{"mean_m", s.mean_m},
          {"median_m", s.median_m},
          {"p95_m", s.p95_m},
          {"max_m", s.max_m},
          {"count", s.count}};
}

// evaluate adds its files to the estimates folder: everything is computed first, then each
// file is written atomically, so a failure writes nothing. Files of the same names that neither
// localize nor evaluate wrote are replaced only with --overwrite.
int cmd_evaluate(const fs::path& dataset_dir, const fs::path& estimates, bool overwrite) {
  const char* const outputs[] = {"errors_online.csv", "errors_full.csv", "evaluation.json",
                                 "trajectory.png"};
  const std::string writer = ugvreg::manifest_command(estimates);
  if (writer != "localize" && !overwrite) {
    for (const char* name : outputs)
      if (fs::exists(fs::symlink_status(estimates / name)))
        throw ugvreg::OutputError("--estimates '" + estimates.string() + "': " + name +
                                  " exists and the folder is not an output of `ugvreg localize`; "
                                  "pass --overwrite to replace it");
  }
  const auto truth = localizer::read_tum(dataset_dir / "truth/poses.txt");
  const auto gps = localizer::read_tum(dataset_dir / "truth/gps.txt");
  json report;
  std::vector<std::pair<fs::path, ugvreg::TrajectoryErrors>> errors;
  std::vector<std::vector<localizer::StampedPose>> estimated;
  for (const char* name : {"online", "full"}) {
    const fs::path file = estimates / (std::string(name) + ".txt");
    estimated.push_back(localizer::read_tum(file));
    if (estimated.back().empty())
      throw localizer::DatasetError(file, "holds no poses: nothing to evaluate");
    const ugvreg::TrajectoryErrors e =
        ugvreg::evaluate_trajectory(estimated.back(), truth, gps, file);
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
    ugvreg::write_trajectory_picture(temporary("trajectory.png"),
                                     localizer::Dataset::open(dataset_dir), estimated[0],
                                     estimated[1], truth, gps);
    for (const auto& [file, e] : errors)
      ugvreg::write_errors_csv(temporary(file.filename().string()), e);
    report["provenance"] = ugvreg::provenance_json();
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

// A real robot's Velodyne capture -> the dataset's scans/ and frames.csv (docs/INTEROP.md).
// --out may be an existing folder such as a dataset's sensor/: only scans/ and frames.csv are
// written there (scans/ staged and put in place whole, then frames.csv), nothing else touched.
int cmd_pcap_to_scans(const fs::path& pcap, const fs::path& out_dir, int every, bool overwrite) {
  if (every < 1) throw std::invalid_argument("--every must be >= 1");
  if (out_dir.empty())
    throw ugvreg::OutputError(
        "--out is empty: name the folder to write scans/ and frames.csv into");
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw ugvreg::OutputError("--out '" + out_dir.string() + "': exists and is not a folder");
  const fs::path frames_file = out_dir / "frames.csv";
  const bool ours = ugvreg::manifest_command(out_dir / "scans") == "pcap-to-scans";
  if (fs::exists(fs::symlink_status(frames_file)) && !ours && !overwrite)
    throw ugvreg::OutputError("--out '" + out_dir.string() +
                              "': frames.csv exists and was not written by `ugvreg pcap-to-scans`; "
                              "pass --overwrite to replace it");
  ugvreg::OutputFolder scans(out_dir / "scans", "pcap-to-scans", {pcap}, overwrite);
  const std::vector<localizer::VelodyneRevolution> revolutions =
      localizer::read_velodyne_pcap(pcap);
  if (revolutions.empty()) throw localizer::DatasetError(pcap, "no complete revolution");
  // A capture starts and ends mid-revolution: partial revolutions (fewer firings than 95 % of
  // the fullest one) are not scans.
  int full_firings = 0;
  for (const auto& r : revolutions) full_firings = std::max(full_firings, r.num_firings);
  std::vector<const localizer::VelodyneRevolution*> complete;
  for (const auto& r : revolutions)
    if (r.num_firings >= 0.95 * full_firings) complete.push_back(&r);
  std::string frames = "index,t_s,scan,image\n";
  int index = 0;
  for (std::size_t k = 0; k < complete.size(); k += static_cast<std::size_t>(every), ++index) {
    char name[64], row[128];
    std::snprintf(name, sizeof name, "%06d.pcd", index);
    localizer::write_revolution_pcd(scans.path(name), *complete[k]);
    std::snprintf(row, sizeof row, "%d,%.6f,scans/%s,\n", index,
                  complete[k]->t_start_s - complete.front()->t_start_s, name);
    frames += row;
  }
  scans.commit();
  ugvreg::write_file_atomically(frames_file, frames);
  std::printf(
      "scans: %s (%d of %zu complete revolutions, %zu partial ones skipped; t_s counts from the "
      "first, at "
      "capture time %.6f s since the Unix epoch)\n",
      out_dir.c_str(), index, complete.size(), revolutions.size() - complete.size(),
      complete.front()->t_start_s);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // The per-frame path allocates and frees ~20 MB of image temporaries (segmentation features):
  // with glibc's defaults each is a fresh mmap whose pages fault in again, which cost more than
  // the arithmetic (docs/BENCHMARKS.md). Keep such blocks on the heap and the heap untrimmed.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"ugvreg: UGV registration in UAV maps without GPS, and its simulation testbed"};
  app.require_subcommand(1);
  app.set_version_flag("--version", ugvreg::version_line());
  // --threads N anywhere on the line (fallthrough), applied as soon as it is parsed: before any
  // command runs, including those run by their CLI11 callback.
  app.fallthrough();
  app.add_option_function<int>(
         "--threads", [](const int& n) { ugvreg::set_threads(n); },
         "Worker threads of every command (TBB, OpenCV, Mesa llvmpipe); 0: every core")
      ->check(CLI::Range(0, 4096))
      ->trigger_on_parse();

  std::uint64_t scene_seed = 1;
  float size_m = 200.0f;
  fs::path scene_out;
  auto* make_scene =
      app.add_subcommand("make-scene", "Generate a procedural urban site (scene.yaml + OBJ/MTL)");
  make_scene->add_option("--seed", scene_seed, "Generator seed");
  make_scene->add_option("--size-m", size_m, "Site size (m)");
  std::string scene_layout = "grid";
  float scene_max_grade = 0.0f;
  make_scene
      ->add_option("--layout", scene_layout, "Street layout: grid or organic (docs/SCENES.md)")
      ->check(CLI::IsMember({"grid", "organic"}));
  make_scene
      ->add_option("--max-grade", scene_max_grade,
                   "Terrain relief: the steepest grade, 0 (flat) to 0.3")
      ->check(CLI::Range(0.0f, 0.3f));
  make_scene->add_option("--out", scene_out, "Output folder")->required();
  bool scene_overwrite = false;
  make_scene->add_flag("--overwrite", scene_overwrite,
                       "Replace a non-empty --out that ugvreg make-scene did not write");

  fs::path scenario, sim_out;
  std::optional<std::uint64_t> sim_seed;
  auto* simulate =
      app.add_subcommand("simulate", "Simulate a scenario into a dataset folder (docs/DATASET.md)");
  simulate->add_option("--scenario", scenario, "Scenario YAML")
      ->required()
      ->check(CLI::ExistingFile);
  simulate->add_option("--out", sim_out, "Dataset folder to write")->required();
  simulate->add_option("--seed", sim_seed, "Override the scenario's seed");
  bool sim_overwrite = false;
  simulate->add_flag("--overwrite", sim_overwrite,
                     "Replace a non-empty --out that ugvreg simulate did not write");

  ugvreg::add_localize_command(app);
  ugvreg::add_replay_command(app);

  fs::path eval_dataset, eval_estimates;
  auto* evaluate = app.add_subcommand(
      "evaluate", "Errors of estimates against the dataset's truth/ poses and GPS");
  evaluate->add_option("--dataset", eval_dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  evaluate->add_option("--estimates", eval_estimates, "Output folder of `ugvreg localize`")
      ->required()
      ->check(CLI::ExistingDirectory);
  bool eval_overwrite = false;
  evaluate->add_flag("--overwrite", eval_overwrite,
                     "Replace evaluation files in a folder ugvreg localize did not write");

  fs::path pcap_file, pcap_out;
  int pcap_every = 1;
  auto* pcap = app.add_subcommand(
      "pcap-to-scans", "Split an HDL-32E capture into revolutions: scans/*.pcd + frames.csv");
  pcap->add_option("--pcap", pcap_file, "Capture (classic pcap, UDP port 2368)")
      ->required()
      ->check(CLI::ExistingFile);
  pcap->add_option("--out", pcap_out, "Output folder (merge into a dataset's sensor/)")->required();
  pcap->add_option("--every", pcap_every, "Keep every n-th revolution (10 Hz -> 1 Hz: 10)");
  bool pcap_overwrite = false;
  pcap->add_flag("--overwrite", pcap_overwrite,
                 "Replace scans/ and frames.csv that ugvreg pcap-to-scans did not write");

  ugvreg::add_segment_commands(app);
  ugvreg::add_mcap_commands(app);

  ugvreg::RunOptions ro;
  auto* run =
      app.add_subcommand("run",
                         "Simulate a scenario once, run the eight variants over seeds 1..K (a "
                         "one-scenario sweep), write metrics, per-run files and a report");
  run->add_option("--scenario", ro.scenario, "Scenario YAML")->required()->check(CLI::ExistingFile);
  run->add_option("--out", ro.out, "Output folder (dataset/ and results/)")->required();
  run->add_option("--runs", ro.runs, "Seeds per variant (the paper: 20)");
  run->add_option("--semantics", ro.semantics,
                  "Label source of the semantic variants: learned (default) | oracle")
      ->check(CLI::IsMember({"learned", "oracle"}));
  run->add_option("--models", ro.models, "Segmenter models (default: train them into OUT/models)")
      ->check(CLI::ExistingDirectory);
  run->add_flag("--reuse-dataset", ro.reuse_dataset, "Keep OUT/dataset if it was simulated before");
  run->add_option("--cache", ro.cache_option,
                  "Descriptor cache folder (default $XDG_CACHE_HOME/ugvreg; '' for none)");
  run->add_flag("--overwrite", ro.overwrite,
                "Replace a non-empty --out that ugvreg run did not write");
  run->add_option(
         "--check", ro.check,
         "Bounds on the mean errors, and variants that must beat others (exit 3 if one fails)")
      ->check(CLI::ExistingFile);
  run->add_option("--baseline", ro.baseline,
                  "Gate against a recorded baseline (docs/SWEEPS.md; exit 3 if worse)")
      ->check(CLI::ExistingFile);
  run->add_option(
      "--set", ro.set,
      "Override a scenario key, KEY=VALUE (e.g. localizer.range_threshold_m=6; repeatable)");
  ugvreg::add_sweep_commands(app);

  // Exit codes: 0 done, 1 bad input or a failure (the message names the file and the problem),
  // 2 a bad command line, 3 a regression check or gate that does not hold (run --check/--baseline,
  // sweep aggregate --baselines).
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::RuntimeError&
               e) {  // a command run by its CLI11 callback (cmd_segment.cpp) has said why
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "ugvreg: error: %s (see ugvreg %s--help)\n", e.what(),
                 app.get_subcommands().empty()
                     ? ""
                     : (app.get_subcommands().front()->get_name() + " ").c_str());
    return 2;
  }
  try {
    if (*make_scene)
      return cmd_make_scene(scene_seed, size_m, scene_layout, scene_max_grade, scene_out,
                            scene_overwrite);
    if (*simulate) return cmd_simulate(scenario, sim_out, sim_seed, sim_overwrite);
    if (*evaluate) return cmd_evaluate(eval_dataset, eval_estimates, eval_overwrite);
    if (*run) {
      ro.cache = ugvreg::cache_dir(ro.cache_option);
      return ugvreg::run_scenario(ro);
    }
    if (*pcap) return cmd_pcap_to_scans(pcap_file, pcap_out, pcap_every, pcap_overwrite);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "ugvreg: error: out of memory (an input asks for more than this machine has)\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ugvreg: error: %s\n", e.what());
    return 1;
  }
  return 1;
}
