#pragma once
// `ugvreg localize`: the streaming Localizer (localizer/localizer.hpp) driven over a dataset's
// frames; writes the estimates (docs/DATASET.md, "Localizer output").

#include <CLI/CLI.hpp>
#include <filesystem>
#include <optional>

namespace ugvreg {

// The descriptor cache (docs/DATASET.md): --cache DIR, else $XDG_CACHE_HOME/ugvreg, else
// ~/.cache/ugvreg; '' turns it off. Never inside a dataset.
std::filesystem::path cache_dir(const std::optional<std::filesystem::path>& option);

void add_localize_command(CLI::App& app);

}  // namespace ugvreg
