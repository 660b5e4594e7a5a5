#include "cmd_localize.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <nlohmann/json.hpp>

#include "cmd_segment.hpp"
#include "command.hpp"
#include "evaluate.hpp"
#include "live.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/localizer.hpp"
#include "output.hpp"
#include "pictures.hpp"
#include "provenance.hpp"
#include "scenario_yaml.hpp"
#include "semantics_option.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

fs::path cache_dir(const std::optional<fs::path>& option) {
  if (option) return *option;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg != nullptr && *xdg == '/')
    return fs::path(xdg) / "ugvreg";
  if (const char* home = std::getenv("HOME"); home != nullptr && *home == '/')
    return fs::path(home) / ".cache" / "ugvreg";
  return {};
}

namespace {

using Clock = std::chrono::steady_clock;

struct LocalizeArgs {
  fs::path dataset, out, scenario;
  std::string method = "range-semantic";
  Semantics semantics = Semantics::kLearned;
  std::string tracker = "grid";
  fs::path models;
  std::uint64_t seed = 1;
  std::vector<int> heatmaps;
  std::optional<fs::path> cache;
  bool overwrite = false;
  // Live mode (docs/DATASET.md, "Live mode").
  bool follow = false;
  double idle_timeout_s = 10.0;  // 0: wait for a signal
  bool no_skip = false;          // process every frame, however far behind
};

// summary.json's keys common to the batch command and --follow (docs/DATASET.md).
json summary_of(const LocalizeArgs& a, bool semantic, const localizer::Localizer& loc,
                std::size_t frames, std::size_t tracking, double seconds_startup,
                const std::vector<double>& ms_frame,
                const std::vector<localizer::StampedPose>& full, int full_inliers) {
  return {{"method", localizer::method_name(loc.config().method)},
          {"tracker", a.tracker},
          {"semantics", semantic ? semantics_name(a.semantics) : "none"},
          {"seed", a.seed},
          {"frames", frames},
          {"frames_tracking", tracking},
          {"traversable_pixels", loc.map().descriptors.size()},
          {"seconds_startup", seconds_startup},
          {"seconds_descriptors", loc.map().seconds},
          {"descriptors_from_cache", loc.map().descriptors_from_cache},
          {"ms_per_frame_median", error_stats(ms_frame).median_m},
          {"ms_per_frame_p95", error_stats(ms_frame).p95_m},
          {"full_converged", !full.empty()},
          {"full_inliers", full_inliers},
          {"provenance", provenance_json()}};
}

localizer::LocalizerConfig localizer_config(const LocalizeArgs& a) {
  localizer::LocalizerConfig config;
  if (!a.scenario.empty()) config = load_scenario(a.scenario).localizer;
  config.method =
      a.method == "range" ? localizer::Method::kRange : localizer::Method::kRangeSemantic;
  config.tracker =
      a.tracker == "paper" ? localizer::TrackerKind::kPaper : localizer::TrackerKind::kGrid;
  config.descriptor_cache_dir = cache_dir(a.cache);
  return config;
}

std::unique_ptr<localizer::SemanticSource> semantic_source(
    const LocalizeArgs& a, const localizer::LocalizerConfig& config) {
  std::unique_ptr<localizer::SemanticSource> semantics;
  if (config.method == localizer::Method::kRangeSemantic) {
    if (a.semantics == Semantics::kOracle) {
      semantics = std::make_unique<localizer::OracleSemantics>(a.dataset);
    } else {
      if (a.models.empty())
        throw std::invalid_argument(
            "--method range-semantic needs --models DIR (from `ugvreg train-segmenter`), "
            "or the ablation --semantics oracle");
      semantics = localizer::LearnedSemantics::load(a.models);
    }
  }
  return semantics;
}

// The pose of an estimate in online.txt: planar position and yaw.
localizer::StampedPose online_pose(double t_s, const localizer::Estimate& e) {
  return {t_s, localizer::pose_at(e.position_map, e.yaw_rad)};
}

int cmd_localize(const LocalizeArgs& a) {
  OutputFolder out(a.out, "localize", {a.dataset, a.models, a.scenario}, a.overwrite);
  const localizer::LocalizerConfig config = localizer_config(a);
  const localizer::Dataset dataset = localizer::Dataset::open(a.dataset);
  for (int frame : a.heatmaps) {
    if (frame < 0 || static_cast<std::size_t>(frame) >= dataset.frames().size())
      throw std::invalid_argument("--heatmaps: frame " + std::to_string(frame) +
                                  " is not in the dataset");
  }
  const std::unique_ptr<localizer::SemanticSource> semantics = semantic_source(a, config);
  const auto t_start = Clock::now();
  localizer::Localizer loc(dataset.aerial(), dataset.calibration(), config, semantics.get(),
                           a.seed);
  const double seconds_startup = std::chrono::duration<double>(Clock::now() - t_start).count();

  Progress progress;
  const std::size_t n = dataset.frames().size();
  std::vector<localizer::FrameObservation> observations;
  std::vector<localizer::FrameResult> results;
  std::vector<localizer::StampedPose> online;
  std::vector<double> ms_frame;
  std::string estimates = estimates_csv_header();
  for (std::size_t k = 0; k < n; ++k) {
    const auto t0 = Clock::now();
    const localizer::SensorFrame frame = dataset.load_frame(k, loc.needs_images());
    const bool heatmap =
        std::find(a.heatmaps.begin(), a.heatmaps.end(), static_cast<int>(k)) != a.heatmaps.end();
    results.push_back(loc.process(frame, heatmap));
    ms_frame.push_back(1e3 * std::chrono::duration<double>(Clock::now() - t0).count());
    observations.push_back(loc.last_observation());
    const localizer::Estimate& e = results.back().estimate;
    if (heatmap) {
      char name[64];
      std::snprintf(name, sizeof name, "heatmap_%06zu.png", k);
      write_heatmap(out.path(name), dataset, loc.map(), observations.back(), e.position_map);
    }
    observations.back().scores = {};  // only the heat maps need S
    observations.back().shifts = {};
    online.push_back(online_pose(frame.t_s, e));
    estimates += estimates_csv_row(frame.index, frame.t_s, e);
    progress("localize: frames", k + 1, n);
  }
  int full_inliers = 0;
  const std::vector<localizer::StampedPose> full = loc.full(&full_inliers);

  localizer::write_tum(out.path("online.txt"), online);
  localizer::write_tum(out.path("full.txt"), full.empty() ? online : full);
  sim::write_text(out.path("estimates.csv"), estimates);
  write_frames_csv(out.path("frames.csv"), observations, results);
  std::size_t tracking = 0;
  for (const auto& r : results) tracking += r.estimate.status == localizer::TrackStatus::kTracking;
  const json summary = summary_of(a, semantics != nullptr, loc, n, tracking, seconds_startup,
                                  ms_frame, full, full_inliers);
  sim::write_text(out.path("summary.json"), summary.dump(2) + "\n");
  out.commit();
  std::printf(
      "estimates: %s (estimates.csv, online.txt, full.txt, frames.csv; %zu frames, %zu tracking; "
      "start-up %.2f s%s, "
      "%.1f ms/frame median)\n",
      a.out.c_str(), n, tracking, seconds_startup,
      loc.map().descriptors_from_cache ? " (descriptors from cache)" : "",
      error_stats(ms_frame).median_m);
  return 0;
}

std::string seconds_text(double s) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", s);
  return text;
}

// Writes `file` through a hidden temporary sibling and a rename (live mode writes into the
// published --out, where a reader must never see half a file).
template <class Write>
void write_atomically(const fs::path& file, Write write) {
  const fs::path tmp =
      file.parent_path() / ("." + file.filename().string() + ".tmp-" + std::to_string(::getpid()));
  try {
    write(tmp);
    fs::rename(tmp, file);
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

// `localize --follow` (docs/DATASET.md, "Live mode"): frames are processed as they are appended
// to sensor/frames.csv. --out is put in place with the first estimate; after that each estimate
// is appended to estimates.csv as soon as it is made. When more than one frame is waiting, the
// older ones are skipped (unless --no-skip). On SIGINT/SIGTERM, after --idle-timeout seconds
// without a new frame, or on an error in a frame, online.txt, full.txt, frames.csv and last
// summary.json are written for the frames processed, each whole.
int cmd_localize_follow(const LocalizeArgs& a) {
  OutputFolder out(a.out, "localize", {a.dataset, a.models, a.scenario}, a.overwrite);
  const localizer::LocalizerConfig config = localizer_config(a);
  localizer::Dataset dataset = localizer::Dataset::open_growing(a.dataset);
  const std::unique_ptr<localizer::SemanticSource> semantics = semantic_source(a, config);
  const auto t_start = Clock::now();
  localizer::Localizer loc(dataset.aerial(), dataset.calibration(), config, semantics.get(),
                           a.seed);
  const double seconds_startup = std::chrono::duration<double>(Clock::now() - t_start).count();

  StopOnSignal stop;  // from here on, Ctrl-C / SIGTERM stop between frames
  constexpr auto kPoll = std::chrono::milliseconds(5);
  const auto idle = std::chrono::duration<double>(a.idle_timeout_s);
  const bool tty = ::isatty(2) != 0;
  std::vector<Clock::time_point> seen(dataset.frames().size(),
                                      Clock::now());  // when each frame's row was seen
  Clock::time_point last_arrival = Clock::now();
  std::vector<localizer::FrameObservation> observations;
  std::vector<localizer::FrameResult> results;
  std::vector<localizer::StampedPose> online;
  std::vector<double> ms_frame, ms_latency;
  std::vector<int> skipped;               // frame indices (frames.csv's index column)
  std::unique_ptr<AppendFile> estimates;  // once --out is in place
  std::string stopped_by, error;
  std::size_t next = 0;
  try {
    while (true) {
      if (stop.requested()) {
        stopped_by = stop.signal_name();
        break;
      }
      const std::size_t added = dataset.refresh();
      const auto now = Clock::now();
      if (added > 0) {
        seen.resize(dataset.frames().size(), now);
        last_arrival = now;
      }
      const std::optional<NextFrame> pick = next_frame(next, dataset.frames().size(), !a.no_skip);
      if (!pick) {
        if (a.idle_timeout_s > 0 && now - last_arrival >= idle) {
          stopped_by = "idle-timeout";
          break;
        }
        stop.sleep_until(now + kPoll);
        continue;
      }
      if (pick->skipped() > 0) {
        for (std::size_t k = pick->first_skipped; k < pick->frame; ++k)
          skipped.push_back(dataset.frames()[k].index);
        const int first = dataset.frames()[pick->first_skipped].index,
                  last = dataset.frames()[pick->frame - 1].index;
        const std::string which = first == last
                                      ? std::to_string(first)
                                      : std::to_string(first) + ".." + std::to_string(last);
        std::fprintf(stderr,
                     "%slocalize --follow: behind by %zu frames: skipped %zu (frame %s), "
                     "processing frame %d\n",
                     tty ? "\n" : "", pick->skipped() + 1, pick->skipped(), which.c_str(),
                     dataset.frames()[pick->frame].index);
      }
      next = pick->frame + 1;
      const std::size_t k = pick->frame;
      const auto t0 = Clock::now();
      const localizer::SensorFrame frame = dataset.load_frame(k, loc.needs_images());
      const localizer::FrameResult result = loc.process(frame);
      ms_frame.push_back(1e3 * std::chrono::duration<double>(Clock::now() - t0).count());
      const localizer::Estimate& e = result.estimate;
      const std::string row = estimates_csv_row(frame.index, frame.t_s, e);
      if (!estimates) {
        sim::write_text(out.path("estimates.csv"), estimates_csv_header() + row);
        out.commit();
        estimates = std::make_unique<AppendFile>(out.out() / "estimates.csv");
      } else {
        estimates->append(row);
      }
      ms_latency.push_back(1e3 * std::chrono::duration<double>(Clock::now() - seen[k]).count());
      results.push_back(result);
      observations.push_back(loc.last_observation());
      observations.back().scores = {};
      observations.back().shifts = {};
      online.push_back(online_pose(frame.t_s, e));
      if (tty)
        std::fprintf(stderr,
                     "\rframe %6d  %zu processed, %zu skipped  %-10s %6.1f ms, latency %6.1f ms",
                     frame.index, results.size(), skipped.size(), localizer::status_name(e.status),
                     ms_frame.back(), ms_latency.back());
      else if (results.size() % 10 == 0)
        std::fprintf(stderr, "frames %zu processed, %zu skipped, latency median %.1f ms\n",
                     results.size(), skipped.size(), error_stats(ms_latency).median_m);
    }
  } catch (const std::exception& e) {
    if (!estimates) throw;  // nothing written yet: no output, as the batch command
    error = e.what();
    stopped_by = "error";
  }
  if (tty) std::fprintf(stderr, "\n");
  if (results.empty()) {
    const fs::path csv = a.dataset / "sensor" / "frames.csv";
    if (stopped_by == "idle-timeout")
      throw localizer::DatasetError(
          csv, "no frame arrived within --idle-timeout " + seconds_text(a.idle_timeout_s) +
                   " s (a frame is there once its row and its slam.txt pose are); nothing written");
    throw std::runtime_error("stopped by " + stopped_by + " before any frame arrived in " +
                             csv.string() + "; nothing written");
  }

  int full_inliers = 0;
  const std::vector<localizer::StampedPose> full = loc.full(&full_inliers);
  const fs::path dir = out.out();
  write_atomically(dir / "online.txt", [&](const fs::path& f) { localizer::write_tum(f, online); });
  write_atomically(dir / "full.txt", [&](const fs::path& f) {
    localizer::write_tum(f, full.empty() ? online : full);
  });
  write_atomically(dir / "frames.csv",
                   [&](const fs::path& f) { write_frames_csv(f, observations, results); });
  std::size_t tracking = 0;
  for (const auto& r : results) tracking += r.estimate.status == localizer::TrackStatus::kTracking;
  json summary = summary_of(a, semantics != nullptr, loc, results.size(), tracking, seconds_startup,
                            ms_frame, full, full_inliers);
  summary.update(json{{"follow", true},
                      {"skip_when_behind", !a.no_skip},
                      {"frames_arrived", dataset.frames().size()},
                      {"frames_skipped", skipped.size()},
                      {"skipped", skipped},
                      {"latency_ms_median", error_stats(ms_latency).median_m},
                      {"latency_ms_p95", error_stats(ms_latency).p95_m},
                      {"latency_ms_max", error_stats(ms_latency).max_m},
                      {"stopped_by", stopped_by},
                      {"error", error.empty() ? json(nullptr) : json(error)}});
  write_file_atomically(dir / "summary.json", summary.dump(2) + "\n");
  if (!error.empty())
    throw std::runtime_error(error + " (localize --follow stopped there; " + dir.string() +
                             " holds the " + std::to_string(results.size()) + " frames before it)");
  std::printf(
      "estimates: %s (estimates.csv, online.txt, full.txt, frames.csv; %zu frames processed, %zu "
      "skipped, %zu tracking; "
      "latency median %.1f ms, p95 %.1f ms; stopped by %s)\n",
      dir.c_str(), results.size(), skipped.size(), tracking, error_stats(ms_latency).median_m,
      error_stats(ms_latency).p95_m, stopped_by.c_str());
  return 0;
}

}  // namespace

void add_localize_command(CLI::App& app) {
  auto la = std::make_shared<LocalizeArgs>();
  auto* localize = app.add_subcommand(
      "localize", "Localize the UGV in the aerial map of a dataset (reads sensor/ only)");
  localize->add_option("--dataset", la->dataset, "Dataset folder")
      ->required()
      ->check(CLI::ExistingDirectory);
  localize->add_option("--method", la->method, "range | range-semantic")
      ->check(CLI::IsMember({"range", "range-semantic"}));
  localize
      ->add_option("--tracker", la->tracker,
                   "grid (default: fix from the first frames, status, recovery) | paper (§III)")
      ->check(CLI::IsMember({"grid", "paper"}));
  localize
      ->add_option_function<std::string>(
          "--semantics", [la](const std::string& name) { la->semantics = *parse_semantics(name); },
          "learned (default, needs --models) | oracle (ablation reading truth/ labels)")
      ->check(CLI::IsMember({"learned", "oracle"}));
  localize->add_option("--models", la->models, "Folder of `ugvreg train-segmenter`")
      ->check(CLI::ExistingDirectory);
  localize->add_option("--out", la->out, "Output folder")->required();
  localize->add_option("--seed", la->seed,
                       "Seed of the paper tracker's RANSAC and particle filter");
  localize->add_option("--scenario", la->scenario,
                       "Take the localizer settings from this scenario's localizer: section");
  localize->add_option("--heatmaps", la->heatmaps, "Frames whose score heat map to draw")
      ->delimiter(',');
  localize->add_option("--cache", la->cache,
                       "Descriptor cache folder (default $XDG_CACHE_HOME/ugvreg; '' for none)");
  localize->add_flag("--overwrite", la->overwrite,
                     "Replace a non-empty --out that ugvreg localize did not write");
  auto* follow = localize->add_flag(
      "--follow", la->follow,
      "Live mode: process frames as they are appended to sensor/frames.csv (docs/DATASET.md)");
  localize
      ->add_option("--idle-timeout", la->idle_timeout_s,
                   "--follow: stop after this many seconds without a new frame (0: never)")
      ->check(CLI::NonNegativeNumber)
      ->needs(follow);
  localize
      ->add_flag("--no-skip", la->no_skip,
                 "--follow: process every frame, even when behind (default: skip to the newest)")
      ->needs(follow);
  localize->get_option("--heatmaps")->excludes(follow);
  localize->callback([la] {
    run_command([&] { return la->follow ? cmd_localize_follow(*la) : cmd_localize(*la); });
  });
}

}  // namespace ugvreg
