#include "cmd_segment.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "localizer/dataset.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/obstacles.hpp"
#include "localizer/pipeline.hpp"
#include "localizer/semantics.hpp"
#include "output.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/training_export.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const char* const kClassNames[7] = {"",         "road",       "ground", "grass",
                                    "building", "vegetation", "object"};

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

cv::Mat dataset_to_match(const cv::Mat& dataset_labels) {
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i)
    lut.at<std::uint8_t>(i) = localizer::match_class(static_cast<std::uint8_t>(i));
  cv::Mat out;
  cv::LUT(dataset_labels, lut, out);
  return out;
}

json iou_json(const IouTable& t) {
  json classes = json::object();
  for (int c = 1; c <= 6; ++c)
    if (t.iou(c) >= 0.0) classes[kClassNames[c]] = t.iou(c);
  return {{"iou", classes}, {"miou", t.miou()}, {"pixel_accuracy", t.accuracy()}};
}

void print_iou(const char* title, const IouTable& t) {
  std::printf("%-24s", title);
  for (int c = 1; c <= 6; ++c) {
    if (t.iou(c) >= 0.0)
      std::printf(" %s %.3f", kClassNames[c], t.iou(c));
    else
      std::printf(" %s -", kClassNames[c]);
  }
  std::printf(" | mIoU %.3f | acc %.3f\n", t.miou(), t.accuracy());
}

}  // namespace

void IouTable::add(const cv::Mat& predicted, const cv::Mat& truth) {
  CV_Assert(predicted.type() == CV_8U && truth.type() == CV_8U && predicted.size() == truth.size());
  for (int r = 0; r < truth.rows; ++r) {
    for (int c = 0; c < truth.cols; ++c) {
      const int t = truth.at<std::uint8_t>(r, c), p = predicted.at<std::uint8_t>(r, c);
      if (t < 1 || t > 6) continue;
      if (p == t) {
        ++tp[static_cast<std::size_t>(t)];
      } else {
        ++fn[static_cast<std::size_t>(t)];
        if (p >= 1 && p <= 6) ++fp[static_cast<std::size_t>(p)];
      }
    }
  }
}

double IouTable::iou(int c) const {
  const std::uint64_t d = tp[static_cast<std::size_t>(c)] + fp[static_cast<std::size_t>(c)] +
                          fn[static_cast<std::size_t>(c)];
  return d == 0 ? -1.0
                : static_cast<double>(tp[static_cast<std::size_t>(c)]) / static_cast<double>(d);
}

double IouTable::miou() const {
  double sum = 0.0;
  int n = 0;
  for (int c = 1; c <= 6; ++c)
    if (tp[static_cast<std::size_t>(c)] + fn[static_cast<std::size_t>(c)] > 0) sum += iou(c), ++n;
  return n == 0 ? 0.0 : sum / n;
}

double IouTable::accuracy() const {
  std::uint64_t right = 0, all = 0;
  for (int c = 1; c <= 6; ++c)
    right += tp[static_cast<std::size_t>(c)],
        all += tp[static_cast<std::size_t>(c)] + fn[static_cast<std::size_t>(c)];
  return all == 0 ? 0.0 : static_cast<double>(right) / static_cast<double>(all);
}

int cmd_export_training(const ExportTrainingArgs& a) {
  sim::TrainingExportConfig config;
  config.scene_seeds = a.seeds;
  config.size_m = a.size_m;
  config.aerial_tiles_per_scene = a.tiles;
  config.ground_images_per_scene = a.images;
  config.shadow_class = a.shadow;
  config.seed = a.seed;
  OutputFolder out(a.out, "export-training", {}, a.overwrite);
  const sim::TrainingExportSummary s =
      sim::export_training(config, out.staging(), [](const sim::TrainingExportProgress& p) {
        if (p.stage != "write")
          std::fprintf(stderr, "%s %zu/%zu\n", p.stage.c_str(), p.done, p.total);
      });
  out.commit();
  std::printf("training data: %s (%zu aerial tiles, %zu ground images, %zu shadow px, %.1f s)\n",
              a.out.c_str(), s.aerial_tiles, s.ground_images, s.shadow_pixels, s.seconds_total);
  return 0;
}

int cmd_train_segmenter(const TrainSegmenterArgs& a) {
  using localizer::SegmentationDomain;
  // Both models are trained before anything is written, into a staging folder put in place
  // whole: a failure leaves an earlier models folder as it was, never one new and one old model.
  OutputFolder out(a.out, "train-segmenter", {a.data}, a.overwrite);
  for (SegmentationDomain d : {SegmentationDomain::kAerial, SegmentationDomain::kGround}) {
    const char* name = d == SegmentationDomain::kAerial ? "aerial" : "ground";
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<localizer::LabelledImage> images = localizer::read_training_set(a.data, d);
    const double t_read = seconds_since(t0);
    const localizer::SegmenterModel model = localizer::SegmenterModel::train(images, d, a.config);
    const double t_train = seconds_since(t0) - t_read;
    model.save(out.path(std::string(name) + ".yml"));
    std::printf("%s model: %s (%zu images, read %.1f s, train %.1f s)\n", name,
                (a.out / (std::string(name) + ".yml")).c_str(), images.size(), t_read, t_train);
  }
  out.commit();
  return 0;
}

int cmd_segment_eval(const SegmentEvalArgs& a) {
  if (a.every < 1) throw std::invalid_argument("--every must be >= 1");
  if (!a.out_json.empty()) check_output_file(a.out_json, {a.dataset, a.models}, a.overwrite);
  const localizer::Dataset dataset = localizer::Dataset::open(a.dataset);
  const std::unique_ptr<localizer::LearnedSemantics> learned =
      localizer::LearnedSemantics::load(a.models);
  const localizer::SegmenterModel aerial_model =
      localizer::SegmenterModel::load(a.models / "aerial.yml");

  // Aerial map: before (no DEM) and after the DEM refinement (§IV-B).
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat truth_aerial = dataset_to_match(
      localizer::read_image(a.dataset / "truth/aerial/labels.png", cv::IMREAD_GRAYSCALE));
  const localizer::AerialMap& map = dataset.aerial();
  const cv::Mat segmented = aerial_model.segment(map.orthophoto);
  const double t_aerial = seconds_since(t0);
  const cv::Mat ground = localizer::dem_ground_region(map.dem_m);
  // The pipeline passes every source's map labels through correct_aerial_labels(), the oracle's
  // too: `oracle` is what perfect labels become there, the fair reference for refined labels.
  const double halo_px = localizer::LocalizerConfig{}.label_halo_px;
  const cv::Mat oracle = localizer::correct_aerial_labels(truth_aerial, ground, halo_px);
  const cv::Mat refined = localizer::refine_aerial_labels(segmented, ground, halo_px);
  IouTable before, after, after_vs_oracle, oracle_vs_truth;
  before.add(localizer::segmenter_to_match(segmented), truth_aerial);
  after.add(refined, truth_aerial);
  after_vs_oracle.add(refined, oracle);
  oracle_vs_truth.add(oracle, truth_aerial);

  // Camera images of the mission.
  IouTable images;
  std::size_t n_images = 0;
  const auto t1 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < dataset.frames().size(); k += static_cast<std::size_t>(a.every)) {
    const cv::Mat predicted = learned->image_labels(dataset.load_image(k));
    if (predicted.empty()) continue;
    const fs::path truth_file =
        a.dataset / "truth/images" / (dataset.frames()[k].image.stem().string() + "_label.png");
    images.add(predicted,
               dataset_to_match(localizer::read_image(truth_file, cv::IMREAD_GRAYSCALE)));
    ++n_images;
  }
  const double t_images = seconds_since(t1);
  print_iou("aerial segmented", before);
  print_iou("aerial refined", after);
  print_iou("aerial refined/oracle", after_vs_oracle);
  print_iou("oracle refined", oracle_vs_truth);
  print_iou("ground images", images);
  std::printf("aerial segmentation %.1f s; %zu camera images, %.2f s each\n", t_aerial, n_images,
              n_images ? t_images / static_cast<double>(n_images) : 0.0);
  if (!a.out_json.empty()) {
    const json report = {
        {"aerial_before_refinement", iou_json(before)},
        {"aerial_after_refinement", iou_json(after)},
        {"aerial_after_refinement_vs_refined_truth", iou_json(after_vs_oracle)},
        {"refined_truth_vs_truth", iou_json(oracle_vs_truth)},
        {"ground_images", iou_json(images)},
        {"num_images", n_images},
        {"seconds_aerial", t_aerial},
        {"seconds_per_image", n_images ? t_images / static_cast<double>(n_images) : 0.0}};
    write_file_atomically(a.out_json, report.dump(2) + "\n");
  }
  return 0;
}

void add_segment_commands(CLI::App& app) {
  auto ex = std::make_shared<ExportTrainingArgs>();
  auto* e = app.add_subcommand("export-training",
                               "Render annotated aerial tiles and ground images of other sites");
  e->add_option("--out", ex->out, "Output folder")->required();
  e->add_option("--seeds", ex->seeds, "Generator seeds of the training sites")->delimiter(',');
  e->add_option("--size-m", ex->size_m, "Site size (m)");
  e->add_option("--tiles", ex->tiles, "Aerial tiles per site");
  e->add_option("--images", ex->images, "Ground images per site");
  e->add_option("--seed", ex->seed, "Seed of tile positions, camera poses and DEM noise");
  e->add_flag("--shadow", ex->shadow, "Label shadowed ground in aerial tiles as class 10 'shadow'");
  e->add_flag("--overwrite", ex->overwrite,
              "Replace a non-empty --out that ugvreg export-training did not write");
  e->callback([ex] { run_command([&] { return cmd_export_training(*ex); }); });

  auto tr = std::make_shared<TrainSegmenterArgs>();
  auto* t = app.add_subcommand(
      "train-segmenter",
      "Train the aerial and ground random forests (MODEL_DIR/aerial.yml, ground.yml)");
  t->add_option("--data", tr->data, "Folder of `ugvreg export-training`")
      ->required()
      ->check(CLI::ExistingDirectory);
  t->add_option("--out", tr->out, "Model folder")->required();
  t->add_option("--seed", tr->config.seed, "Sampling and forest seed");
  t->add_option("--samples", tr->config.samples, "Training pixels per domain");
  t->add_option("--trees", tr->config.num_trees, "Trees per forest");
  t->add_option("--depth", tr->config.max_depth, "Maximum tree depth");
  t->add_flag("--overwrite", tr->overwrite,
              "Replace a non-empty --out that ugvreg train-segmenter did not write");
  t->callback([tr] { run_command([&] { return cmd_train_segmenter(*tr); }); });

  auto ev = std::make_shared<SegmentEvalArgs>();
  auto* v = app.add_subcommand(
      "segment-eval", "Per-class IoU of the learned segmentation against a dataset's truth/");
  v->add_option("--dataset", ev->dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  v->add_option("--models", ev->models, "Folder of `ugvreg train-segmenter`")
      ->required()
      ->check(CLI::ExistingDirectory);
  v->add_option("--out", ev->out_json, "Also write the figures to this JSON file");
  v->add_option("--every", ev->every, "Evaluate every n-th camera frame");
  v->add_flag("--overwrite", ev->overwrite, "Replace an existing --out file");
  v->callback([ev] { run_command([&] { return cmd_segment_eval(*ev); }); });
}

}  // namespace ugvreg
