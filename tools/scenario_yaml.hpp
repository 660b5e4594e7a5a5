#pragma once
// Scenario files (scenarios/*.yaml, documented in docs/SCENARIOS.md) -> library configs.
// Strict: unknown keys, wrong types and out-of-range values are errors (ugvreg::ConfigError, the
// libraries' own type) naming the file and key.

#include <filesystem>
#include <stdexcept>
#include <string>

#include "localizer/pipeline.hpp"
#include "sim/simulate.hpp"
#include "ugvreg/check.hpp"  // ugvreg::ConfigError, the one exception type for a bad config

namespace ugvreg {

struct Scenario {
  sim::SimulationConfig simulation;
  localizer::LocalizerConfig localizer;  // the scenario's `localizer:` section over the defaults
};

Scenario load_scenario(const std::filesystem::path& file);

}  // namespace ugvreg
