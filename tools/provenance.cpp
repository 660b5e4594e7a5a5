#include "provenance.hpp"

#include <tbb/global_control.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <memory>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

#include "output.hpp"
#include "ugvreg_git_commit.inc"  // UGVREG_GIT_COMMIT, UGVREG_GIT_MODIFIED: written at build time (tools/git_commit.cmake)

namespace ugvreg {

const char* version() { return UGVREG_VERSION; }
const char* git_commit() { return UGVREG_GIT_COMMIT; }
bool git_modified() { return UGVREG_GIT_MODIFIED != 0; }

std::string version_line() {
  return std::string("ugvreg ") + version() + " (commit " + git_commit() +
         (git_modified() ? ", modified)" : ")");
}

nlohmann::json provenance_json() {
  return {{"ugvreg_version", version()},
          {"git_commit", git_commit()},
          {"git_modified", git_modified()}};
}

void stamp_dataset_yaml(const std::filesystem::path& dataset_dir) {
  const std::filesystem::path file = dataset_dir / "dataset.yaml";
  YAML::Node doc;
  try {
    doc = YAML::LoadFile(file.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(file.string() +
                             ": cannot be read to record the provenance: " + e.what());
  }
  YAML::Node by;
  by["ugvreg_version"] = version();
  by["git_commit"] = git_commit();
  by["git_modified"] = git_modified();
  doc["generated_by"] = by;
  YAML::Emitter y;
  y << doc;
  write_file_atomically(file, std::string(y.c_str()) + "\n");
}

void set_threads(int threads) {
  if (threads < 0 || threads > 4096)
    throw std::invalid_argument("--threads must be in [0, 4096] (0: every core)");
  if (threads == 0) return;
  // Held for the whole process: TBB's limit lasts as long as the object.
  static std::unique_ptr<tbb::global_control> limit;
  limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                static_cast<std::size_t>(threads));
  cv::setNumThreads(threads);
  ::setenv("LP_NUM_THREADS", std::to_string(threads).c_str(),
           0);  // read by Mesa when a context is made
}

}  // namespace ugvreg
