#include "run_prepare.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <string>

#include "cmd_segment.hpp"
#include "command.hpp"
#include "output.hpp"
#include "provenance.hpp"
#include "sim/simulate.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

void simulate_dataset(const Scenario& scenario, const fs::path& scenario_file,
                      const fs::path& dir) {
  OutputFolder out(dir, "simulate", {scenario_file, scenario.simulation.scene_file.parent_path()},
                   true);
  Progress progress;
  sim::simulate(scenario.simulation, out.staging(), [&progress](const sim::SimulationProgress& p) {
    progress("simulate: " + p.stage, p.done, p.total);
  });
  stamp_dataset_yaml(out.staging());
  out.commit();
}

bool has_models(const fs::path& dir) {
  return fs::exists(dir / "aerial.yml") && fs::exists(dir / "ground.yml");
}

void train_models(const fs::path& training, const fs::path& models) {
  ExportTrainingArgs ex;  // sites other than the scenario's: the generator's default seeds
  ex.out = training;
  ex.overwrite = true;  // inside the caller's own folder
  cmd_export_training(ex);
  TrainSegmenterArgs tr;
  tr.data = ex.out;
  tr.out = models;
  tr.overwrite = true;
  cmd_train_segmenter(tr);
}

json segmentation_figures(const fs::path& dataset, const fs::path& models,
                          const fs::path& out_json) {
  SegmentEvalArgs ev;
  ev.dataset = dataset;
  ev.models = models;
  ev.every = 4;
  ev.out_json = out_json;
  ev.overwrite = true;
  cmd_segment_eval(ev);
  std::ifstream in(out_json);
  return json::parse(in);
}

}  // namespace ugvreg
