#pragma once
// The segmentation commands of `ugvreg` (docs/SEGMENTATION.md): export-training,
// train-segmenter, segment-eval. Each command is a function that throws on error; the CLI11
// callbacks registered by add_segment_commands() run it and end the parse with CLI::Success,
// or print `ugvreg: error: ...` and end it with exit code 1 (run_command, command.hpp).

#include <CLI/CLI.hpp>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "command.hpp"
#include "localizer/segmentation.hpp"

namespace ugvreg {

struct ExportTrainingArgs {
  std::filesystem::path out;
  std::vector<std::uint64_t> seeds{101, 102, 103};
  float size_m = 120.0f;
  int tiles = 8, images = 12;
  bool shadow = false;
  std::uint64_t seed = 1;
  bool overwrite = false;  // replace a non-empty --out that is not an earlier export (output.hpp)
};
struct TrainSegmenterArgs {
  std::filesystem::path data, out;
  localizer::SegmenterConfig config;
  bool overwrite = false;
};
struct SegmentEvalArgs {
  std::filesystem::path dataset, models, out_json;
  int every = 1;           // evaluate every n-th camera frame
  bool overwrite = false;  // replace an existing --out file
};

int cmd_export_training(const ExportTrainingArgs& args);
int cmd_train_segmenter(const TrainSegmenterArgs& args);
int cmd_segment_eval(const SegmentEvalArgs& args);

// Per-class IoU of predicted vs true MatchClass labels (kUnknownClass truth pixels are skipped).
struct IouTable {
  std::vector<std::uint64_t> tp, fp, fn;  // indexed by MatchClass value, 0..6
  IouTable() : tp(7, 0), fp(7, 0), fn(7, 0) {}
  void add(const cv::Mat& predicted, const cv::Mat& truth);
  double iou(int c) const;  // -1 when the class is absent from truth and prediction
  double miou() const;      // over classes present in the truth
  double accuracy() const;
};

void add_segment_commands(CLI::App& app);

}  // namespace ugvreg
