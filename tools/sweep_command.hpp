#pragma once
// `ugvreg sweep plan|prepare|list|run|aggregate|baseline` (docs/SWEEPS.md).

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_sweep_commands(CLI::App& app);

}  // namespace ugvreg
