#pragma once
// `ugvreg replay` (docs/DATASET.md, "Live mode"): writes a dataset's frames into a new folder at
// their real times, as a robot's logger would, for `ugvreg localize --follow` to read.

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_replay_command(CLI::App& app);

}  // namespace ugvreg
