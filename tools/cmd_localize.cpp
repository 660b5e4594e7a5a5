#include "cmd_localize.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "cmd_segment.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/localizer.hpp"
#include "output.hpp"
#include "pictures.hpp"
#include "scenario_yaml.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

fs::path cache_dir(const std::optional<fs::path>& option) {
  if (option) return *option;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg == '/') return fs::path(xdg) / "ugvreg";
  if (const char* home = std::getenv("HOME"); home != nullptr && *home == '/') return fs::path(home) / ".cache" / "ugvreg";
  return {};
}

namespace {

using Clock = std::chrono::steady_clock;

struct LocalizeArgs {
  fs::path dataset, out, scenario;
  std::string method = "range-semantic";
  std::string semantics = "learned";
  std::string tracker = "grid";
  fs::path models;
  std::uint64_t seed = 1;
  std::vector<int> heatmaps;
  std::optional<fs::path> cache;
  bool overwrite = false;
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5))];
}

int cmd_localize(const LocalizeArgs& a) {
  OutputFolder out(a.out, "localize", {a.dataset, a.models, a.scenario}, a.overwrite);
  localizer::LocalizerConfig config;
  if (!a.scenario.empty()) config = load_scenario(a.scenario).localizer;
  config.method = a.method == "range" ? localizer::Method::kRange : localizer::Method::kRangeSemantic;
  config.tracker = a.tracker == "paper" ? localizer::TrackerKind::kPaper : localizer::TrackerKind::kGrid;
  config.descriptor_cache_dir = cache_dir(a.cache);
  const localizer::Dataset dataset = localizer::Dataset::open(a.dataset);
  for (int frame : a.heatmaps) {
    if (frame < 0 || static_cast<std::size_t>(frame) >= dataset.frames().size())
      throw std::invalid_argument("--heatmaps: frame " + std::to_string(frame) + " is not in the dataset");
  }
  std::unique_ptr<localizer::SemanticSource> semantics;
  if (config.method == localizer::Method::kRangeSemantic) {
    if (a.semantics == "oracle") {
      semantics = std::make_unique<localizer::OracleSemantics>(a.dataset);
    } else {
      if (a.models.empty())
        throw std::invalid_argument("--method range-semantic needs --models DIR (from `ugvreg train-segmenter`), "
                                    "or the ablation --semantics oracle");
      semantics = localizer::LearnedSemantics::load(a.models);
    }
  }
  const auto t_start = Clock::now();
  localizer::Localizer loc(dataset.aerial(), dataset.calibration(), config, semantics.get(), a.seed);
  const double seconds_startup = std::chrono::duration<double>(Clock::now() - t_start).count();

  const bool tty = ::isatty(2) != 0;
  const std::size_t n = dataset.frames().size();
  std::vector<localizer::FrameObservation> observations;
  std::vector<localizer::FrameResult> results;
  std::vector<localizer::StampedPose> online;
  std::vector<double> ms_frame;
  std::string estimates = estimates_csv_header();
  for (std::size_t k = 0; k < n; ++k) {
    const auto t0 = Clock::now();
    const localizer::SensorFrame frame = dataset.load_frame(k);
    results.push_back(loc.process(frame));
    ms_frame.push_back(1e3 * std::chrono::duration<double>(Clock::now() - t0).count());
    observations.push_back(loc.last_observation());
    const localizer::Estimate& e = results.back().estimate;
    if (std::find(a.heatmaps.begin(), a.heatmaps.end(), static_cast<int>(k)) != a.heatmaps.end()) {
      char name[64];
      std::snprintf(name, sizeof name, "heatmap_%06zu.png", k);
      write_heatmap(out.path(name), dataset, loc.map(), observations.back(), e.position_map);
    }
    observations.back().scores = {};  // only the heat maps need S
    observations.back().shifts = {};
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(e.yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation().head<2>() = e.position_map;
    online.push_back({frame.t_s, T});
    estimates += estimates_csv_row(frame.index, frame.t_s, e);
    if (tty) std::fprintf(stderr, "\rframes %5zu/%zu  %-10s %6.1f ms", k + 1, n, localizer::status_name(e.status), ms_frame.back());
    else if ((k + 1) % std::max<std::size_t>(1, n / 10) == 0 || k + 1 == n) std::fprintf(stderr, "frames %zu/%zu\n", k + 1, n);
  }
  if (tty) std::fprintf(stderr, "\n");
  int full_inliers = 0;
  const std::vector<localizer::StampedPose> full = loc.full(&full_inliers);

  localizer::write_tum(out.path("online.txt"), online);
  localizer::write_tum(out.path("full.txt"), full.empty() ? online : full);
  sim::write_text(out.path("estimates.csv"), estimates);
  write_frames_csv(out.path("frames.csv"), observations, results);
  std::size_t tracking = 0;
  for (const auto& r : results) tracking += r.estimate.status == localizer::TrackStatus::kTracking;
  const json summary = {{"method", localizer::method_name(config.method)},
                        {"tracker", a.tracker},
                        {"semantics", semantics ? a.semantics : "none"},
                        {"seed", a.seed},
                        {"frames", n},
                        {"frames_tracking", tracking},
                        {"traversable_pixels", loc.map().descriptors.size()},
                        {"seconds_startup", seconds_startup},
                        {"seconds_descriptors", loc.map().seconds},
                        {"descriptors_from_cache", loc.map().descriptors_from_cache},
                        {"ms_per_frame_median", percentile(ms_frame, 0.5)},
                        {"ms_per_frame_p95", percentile(ms_frame, 0.95)},
                        {"full_converged", !full.empty()},
                        {"full_inliers", full_inliers}};
  sim::write_text(out.path("summary.json"), summary.dump(2) + "\n");
  out.commit();
  std::printf("estimates: %s (estimates.csv, online.txt, full.txt, frames.csv; %zu frames, %zu tracking; start-up %.2f s%s, "
              "%.1f ms/frame median)\n",
              a.out.c_str(), n, tracking, seconds_startup, loc.map().descriptors_from_cache ? " (descriptors from cache)" : "",
              percentile(ms_frame, 0.5));
  return 0;
}

}  // namespace

void add_localize_command(CLI::App& app) {
  auto la = std::make_shared<LocalizeArgs>();
  auto* localize = app.add_subcommand("localize", "Localize the UGV in the aerial map of a dataset (reads sensor/ only)");
  localize->add_option("--dataset", la->dataset, "Dataset folder")->required()->check(CLI::ExistingDirectory);
  localize->add_option("--method", la->method, "range | range-semantic")->check(CLI::IsMember({"range", "range-semantic"}));
  localize->add_option("--tracker", la->tracker, "grid (default: fix from the first frames, status, recovery) | paper (§III)")
      ->check(CLI::IsMember({"grid", "paper"}));
  localize->add_option("--semantics", la->semantics, "learned (default, needs --models) | oracle (ablation reading truth/ labels)")
      ->check(CLI::IsMember({"learned", "oracle"}));
  localize->add_option("--models", la->models, "Folder of `ugvreg train-segmenter`")->check(CLI::ExistingDirectory);
  localize->add_option("--out", la->out, "Output folder")->required();
  localize->add_option("--seed", la->seed, "Seed of the paper tracker's RANSAC and particle filter");
  localize->add_option("--scenario", la->scenario, "Take the localizer settings from this scenario's localizer: section");
  localize->add_option("--heatmaps", la->heatmaps, "Frames whose score heat map to draw")->delimiter(',');
  localize->add_option("--cache", la->cache, "Descriptor cache folder (default $XDG_CACHE_HOME/ugvreg; '' for none)");
  localize->add_flag("--overwrite", la->overwrite, "Replace a non-empty --out that ugvreg localize did not write");
  localize->callback([la] { run_command([&] { return cmd_localize(*la); }); });
}

}  // namespace ugvreg
