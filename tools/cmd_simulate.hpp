#pragma once
// `ugvreg make-scene` (a procedural site, docs/SCENES.md) and `ugvreg simulate` (a scenario into
// a dataset folder, docs/DATASET.md): the simulator's two commands.

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_simulate_commands(CLI::App& app);

}  // namespace ugvreg
