// `ugvreg make-scene` and `ugvreg simulate` (cmd_simulate.hpp).
#include "cmd_simulate.hpp"

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "command.hpp"
#include "output.hpp"
#include "provenance.hpp"
#include "scenario_yaml.hpp"
#include "sim/scene_generator.hpp"
#include "sim/scene_io.hpp"
#include "sim/simulate.hpp"

namespace ugvreg {
namespace {

namespace fs = std::filesystem;

struct MakeSceneArgs {
  std::uint64_t seed = 1;
  float size_m = 200.0f;
  std::string layout = "grid";
  float max_grade = 0.0f;
  fs::path out;
  bool overwrite = false;
};

struct SimulateArgs {
  fs::path scenario, out;
  std::optional<std::uint64_t> seed;
  bool overwrite = false;
};

int cmd_make_scene(const MakeSceneArgs& a) {
  sim::SceneGeneratorConfig config;
  config.seed = a.seed;
  config.size_m = a.size_m;
  config.layout = a.layout == "organic" ? sim::SiteLayout::kOrganic : sim::SiteLayout::kGrid;
  config.max_grade = a.max_grade;
  const fs::path& out_dir = a.out;
  OutputFolder out(out_dir, "make-scene", {}, a.overwrite);
  const sim::GeneratedSite site = sim::generate_scene(config);
  sim::save_scene(site.scene, &site.streets, out.staging());
  out.commit();
  std::printf("scene: %s/scene.yaml (%zu static triangles, %zu objects)\n", out_dir.c_str(),
              site.scene.static_mesh.triangles.size(), site.scene.objects.size());
  return 0;
}

int cmd_simulate(const SimulateArgs& a) {
  Scenario scenario = load_scenario(a.scenario);
  if (a.seed) scenario.simulation.seed = *a.seed;
  const fs::path& out = a.out;
  // The inputs: the scenario, and the scene folder it names (empty for a generated scene).
  OutputFolder folder(out, "simulate", {a.scenario, scenario.simulation.scene_file.parent_path()},
                      a.overwrite);
  Progress progress;
  const sim::SimulationSummary s = sim::simulate(
      scenario.simulation, folder.staging(),
      [&progress](const sim::SimulationProgress& p) { progress(p.stage, p.done, p.total); });
  stamp_dataset_yaml(folder.staging());
  folder.commit();
  std::printf(
      "dataset: %s (%zu frames, %.0f m route, %zu points, %zu triangles, %zu changes, %.1f s)\n"
      "overview: %s\n",
      out.c_str(), s.num_frames, s.route_length_m, s.num_points, s.num_triangles, s.num_changes,
      s.seconds_total, (out / "truth/aerial/overview.png").c_str());
  return 0;
}

}  // namespace

void add_simulate_commands(CLI::App& app) {
  auto ma = std::make_shared<MakeSceneArgs>();
  auto* make_scene =
      app.add_subcommand("make-scene", "Generate a procedural urban site (scene.yaml + OBJ/MTL)");
  make_scene->add_option("--seed", ma->seed, "Generator seed");
  make_scene->add_option("--size-m", ma->size_m, "Site size (m)");
  make_scene->add_option("--layout", ma->layout, "Street layout: grid or organic (docs/SCENES.md)")
      ->check(CLI::IsMember({"grid", "organic"}));
  make_scene
      ->add_option("--max-grade", ma->max_grade,
                   "Terrain relief: the steepest grade, 0 (flat) to 0.3")
      ->check(CLI::Range(0.0f, 0.3f));
  make_scene->add_option("--out", ma->out, "Output folder")->required();
  make_scene->add_flag("--overwrite", ma->overwrite,
                       "Replace a non-empty --out that ugvreg make-scene did not write");
  make_scene->callback([ma] { run_command([&] { return cmd_make_scene(*ma); }); });

  auto sa = std::make_shared<SimulateArgs>();
  auto* simulate =
      app.add_subcommand("simulate", "Simulate a scenario into a dataset folder (docs/DATASET.md)");
  simulate->add_option("--scenario", sa->scenario, "Scenario YAML")
      ->required()
      ->check(CLI::ExistingFile);
  simulate->add_option("--out", sa->out, "Dataset folder to write")->required();
  simulate->add_option("--seed", sa->seed, "Override the scenario's seed");
  simulate->add_flag("--overwrite", sa->overwrite,
                     "Replace a non-empty --out that ugvreg simulate did not write");
  simulate->callback([sa] { run_command([&] { return cmd_simulate(*sa); }); });
}

}  // namespace ugvreg
