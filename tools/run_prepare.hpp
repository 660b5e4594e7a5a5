#pragma once
// What runs of the localizer need before them (`ugvreg run`, `ugvreg sweep prepare`): a
// simulated dataset, trained segmenters, the segmentation figures of a dataset.

#include <filesystem>
#include <nlohmann/json.hpp>

#include "scenario_yaml.hpp"

namespace ugvreg {

// Simulates `scenario` into `dir` (written whole, output.hpp) and records the provenance in its
// dataset.yaml. `scenario_file` is the input the output policy protects.
void simulate_dataset(const Scenario& scenario, const std::filesystem::path& scenario_file,
                      const std::filesystem::path& dir);

// True when `dir` holds both segmenter models.
bool has_models(const std::filesystem::path& dir);
// Exports training data of sites other than the scenarios' (the generator's default seeds) into
// `training` and trains the segmenters into `models`.
void train_models(const std::filesystem::path& training, const std::filesystem::path& models);

// segment-eval on every 4th camera frame of `dataset` into `out_json`; returns its figures.
nlohmann::json segmentation_figures(const std::filesystem::path& dataset,
                                    const std::filesystem::path& models,
                                    const std::filesystem::path& out_json);

}  // namespace ugvreg
