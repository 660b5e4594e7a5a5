#pragma once
// Provenance and resources of every ugvreg command: the version and git commit this program was
// built from (recorded in every summary the tools write), and the thread count (--threads).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace ugvreg {

// "0.1.0" (CMake's PROJECT_VERSION).
const char* version();
// The commit the program was built from (12 hex digits, "unknown" when built outside git), and
// whether tracked files differed from it at build time.
const char* git_commit();
bool git_modified();
// "ugvreg 0.1.0 (commit 0123456789ab)" or "... (commit 0123456789ab, modified)": --version.
std::string version_line();
// {"ugvreg_version": ..., "git_commit": ..., "git_modified": ...}: the `provenance` block of
// metrics.json, summary.json and every other summary the tools write.
nlohmann::json provenance_json();

// Adds the `generated_by` block (provenance_json()) to the dataset.yaml of a dataset folder the
// simulator has just written (the simulator itself knows nothing of the tools' build).
void stamp_dataset_yaml(const std::filesystem::path& dataset_dir);

// --threads N: at most N worker threads in TBB (the localizer's and simulator's parallel loops;
// Embree uses TBB too), in OpenCV, and in Mesa's llvmpipe (LP_NUM_THREADS, unless set). 0: the
// libraries' defaults (every core). Call once, before any work; holds for the process.
void set_threads(int threads);

}  // namespace ugvreg
