#pragma once
// `ugvreg evaluate`: the errors of a localize output against the dataset's truth/ poses and GPS
// (docs/DATASET.md, "Evaluation").

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_evaluate_command(CLI::App& app);

}  // namespace ugvreg
