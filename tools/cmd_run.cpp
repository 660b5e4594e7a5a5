// `ugvreg run` (cmd_run.hpp): the options of run_scenario (run_command.hpp).
#include "cmd_run.hpp"

#include <memory>

#include "cmd_localize.hpp"
#include "command.hpp"
#include "run_command.hpp"

namespace ugvreg {

void add_run_command(CLI::App& app) {
  auto ro = std::make_shared<RunOptions>();
  auto* run =
      app.add_subcommand("run",
                         "Simulate a scenario once, run the eight variants over seeds 1..K (a "
                         "one-scenario sweep), write metrics, per-run files and a report");
  run->add_option("--scenario", ro->scenario, "Scenario YAML")
      ->required()
      ->check(CLI::ExistingFile);
  run->add_option("--out", ro->out, "Output folder (dataset/ and results/)")->required();
  run->add_option("--runs", ro->runs, "Seeds per variant (the paper: 20)");
  run->add_option_function<std::string>(
         "--semantics", [ro](const std::string& name) { ro->semantics = *parse_semantics(name); },
         "Label source of the semantic variants: learned (default) | oracle")
      ->check(CLI::IsMember({"learned", "oracle"}));
  run->add_option("--models", ro->models, "Segmenter models (default: train them into OUT/models)")
      ->check(CLI::ExistingDirectory);
  run->add_flag("--reuse-dataset", ro->reuse_dataset,
                "Keep OUT/dataset if it was simulated before");
  run->add_option("--cache", ro->cache_option,
                  "Descriptor cache folder (default $XDG_CACHE_HOME/ugvreg; '' for none)");
  run->add_flag("--overwrite", ro->overwrite,
                "Replace a non-empty --out that ugvreg run did not write");
  run->add_option(
         "--check", ro->check,
         "Bounds on the mean errors, and variants that must beat others (exit 3 if one fails)")
      ->check(CLI::ExistingFile);
  run->add_option("--baseline", ro->baseline,
                  "Gate against a recorded baseline (docs/SWEEPS.md; exit 3 if worse)")
      ->check(CLI::ExistingFile);
  run->add_option(
      "--set", ro->set,
      "Override a scenario key, KEY=VALUE (e.g. localizer.range_threshold_m=6; repeatable)");
  run->callback([ro] {
    run_command([&] {
      ro->cache = cache_dir(ro->cache_option);
      return run_scenario(*ro);
    });
  });
}

}  // namespace ugvreg
