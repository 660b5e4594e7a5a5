#pragma once
// `ugvreg run`: its command line; the work is run_scenario() (run_command.hpp).

#include <CLI/CLI.hpp>

namespace ugvreg {

void add_run_command(CLI::App& app);

}  // namespace ugvreg
