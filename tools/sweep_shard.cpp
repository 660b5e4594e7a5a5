#include "sweep_shard.hpp"

#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <numeric>
#include <opencv2/imgcodecs.hpp>

#include "evaluate.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/pipeline.hpp"
#include "pictures.hpp"
#include "provenance.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

void progress_line(const std::string& stage, std::size_t done, std::size_t total) {
  static const bool tty = ::isatty(2) != 0;
  if (tty) {
    std::fprintf(stderr, "\r%-26s %4zu/%zu%s", stage.c_str(), done, total,
                 done == total ? "\n" : "");
  } else if (done == total || done % std::max<std::size_t>(1, total / 5) == 0) {
    std::fprintf(stderr, "%s %zu/%zu\n", stage.c_str(), done, total);
  }
}

// What a robot's user asks of an online estimate, per status (docs/SCENARIOS.md, "Metrics"):
// errors over the frames reported `tracking`, the first fix (first frame reported tracking
// within 5 m of the truth), the worst tracking error, and calibration: the share of tracking
// frames whose true position lies inside the estimate's 95 % covariance ellipse
// (NEES = dᵀ Σ⁻¹ d ≤ 5.991, χ² with 2 degrees of freedom; 0.95 for an honest filter).
json tracking_metrics(const std::vector<localizer::FrameResult>& frames,
                      const TrajectoryErrors& e) {
  std::vector<double> tracking_errors, heading_errors;
  std::size_t inside = 0, counts[3] = {0, 0, 0};
  int first_fix = -1;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const localizer::Estimate& est = frames[k].estimate;
    ++counts[static_cast<int>(est.status)];
    if (est.status != localizer::TrackStatus::kTracking) continue;
    tracking_errors.push_back(e.error_truth_m[k]);
    heading_errors.push_back(e.heading_error_deg[k]);
    if (first_fix < 0 && e.error_truth_m[k] <= 5.0) first_fix = static_cast<int>(k);
    const Eigen::Vector2d d = e.error_vector_m[k];
    const Eigen::Matrix2d cov = est.covariance_m2;
    if (std::abs(cov.determinant()) > 0 && d.dot(cov.inverse() * d) <= 5.991) ++inside;
  }
  const ErrorStats st = error_stats(tracking_errors);
  return {
      {"frames_localizing", counts[0]},
      {"frames_tracking", counts[1]},
      {"frames_lost", counts[2]},
      {"mean_tracking_m", st.mean_m},
      {"median_tracking_m", st.median_m},
      {"p95_tracking_m", st.p95_m},
      {"max_tracking_m", st.max_m},
      {"mean_heading_tracking_deg",
       heading_errors.empty() ? 0.0
                              : std::accumulate(heading_errors.begin(), heading_errors.end(), 0.0) /
                                    static_cast<double>(heading_errors.size())},
      {"first_fix_frame", first_fix},
      {"calibration_95",
       tracking_errors.empty()
           ? 0.0
           : static_cast<double>(inside) / static_cast<double>(tracking_errors.size())}};
}

// What happened, from truth/faults.yaml (docs/DATASET.md): type and the frames it spans.
struct FaultSpan {
  std::string type;
  int first_frame = 0, last_frame = 0;
};

std::vector<FaultSpan> read_faults(const fs::path& file) {
  std::vector<FaultSpan> out;
  if (!fs::exists(file)) return out;
  try {
    const YAML::Node doc = YAML::LoadFile(file.string());
    for (const YAML::Node& f : doc["faults"]) {
      FaultSpan span{f["type"].as<std::string>(), f["first_frame"].as<int>(), 0};
      span.last_frame = f["last_frame"] ? f["last_frame"].as<int>() : span.first_frame;
      if (span.first_frame < 0 || span.last_frame < span.first_frame)
        throw localizer::DatasetError(
            file, "a fault's first_frame must be >= 0 and its last_frame not before it");
      out.push_back(span);
    }
  } catch (const YAML::Exception& ex) {
    throw localizer::DatasetError(file, std::string("malformed: ") + ex.what());
  }
  return out;
}

json faults_json(const std::vector<FaultSpan>& faults) {
  json out = json::array();
  for (const FaultSpan& f : faults)
    out.push_back({{"type", f.type}, {"first_frame", f.first_frame}, {"last_frame", f.last_frame}});
  return out;
}

// The faults as the tracker lived them: for each, how many frames after its first frame the
// status left `tracking` (kidnap, slam_reset, slam_jump: a robot that does not notice is
// confidently wrong), and how many frames after its first frame the robot was tracked again
// within 2 m of the truth (after the fault's last frame for blackouts and occlusions). -1: never.
json fault_metrics(const std::vector<localizer::FrameResult>& frames, const TrajectoryErrors& e,
                   const std::vector<FaultSpan>& faults) {
  json out = faults_json(faults);
  for (std::size_t n = 0; n < faults.size(); ++n) {
    const FaultSpan& f = faults[n];
    const bool needs_lost = f.type == "kidnap" || f.type == "slam_reset" || f.type == "slam_jump";
    int lost = -1, recovered = -1;
    for (int k = f.first_frame; k < static_cast<int>(frames.size()); ++k) {
      const bool tracking =
          frames[static_cast<std::size_t>(k)].estimate.status == localizer::TrackStatus::kTracking;
      if (lost < 0 && !tracking) lost = k - f.first_frame;
      const bool after = needs_lost ? lost >= 0 : k > f.last_frame;
      if (after && recovered < 0 && tracking && e.error_truth_m[static_cast<std::size_t>(k)] <= 2.0)
        recovered = k - f.first_frame;
    }
    out[n]["lost_after_frames"] = needs_lost ? json(lost) : json();
    out[n]["recovered_after_frames"] = recovered;
  }
  return out;
}

// One run of one variant: the figures `evaluate` computes for an estimate file.
json run_metrics(std::uint64_t seed, const TrajectoryErrors& e) {
  return {{"seed", seed},
          {"mean_truth_m", e.vs_truth.mean_m},
          {"median_truth_m", e.vs_truth.median_m},
          {"p95_truth_m", e.vs_truth.p95_m},
          {"max_truth_m", e.vs_truth.max_m},
          {"mean_gps_m", e.vs_gps.mean_m},
          {"mean_heading_deg", e.mean_heading_error_deg},
          {"first_fix_s", e.time_to_first_fix_s}};
}

void write_estimates(const fs::path& file, const localizer::Observations& obs,
                     const localizer::LocalizationResult& r) {
  std::string text = estimates_csv_header();
  for (std::size_t k = 0; k < r.frames.size(); ++k)
    text += estimates_csv_row(obs.frames[k].index, obs.frames[k].t_s, r.frames[k].estimate);
  sim::write_text(file, text);
}

// A tracker run's files (docs/SWEEPS.md, "Per-run outputs"): what `ugvreg localize` writes, so
// evo or `ugvreg evaluate` can look at any run again.
void write_run_files(const OutputFolder& out, const fs::path& rel,
                     const localizer::Observations& obs, const localizer::LocalizationResult& r) {
  localizer::write_tum(out.path(rel / "online.txt"), r.online);
  localizer::write_tum(out.path(rel / "full.txt"), r.full.empty() ? r.online : r.full);
  write_frames_csv(out.path(rel / "frames.csv"), obs.frames, r.frames);
  write_estimates(out.path(rel / "estimates.csv"), obs, r);
}

}  // namespace

json run_shard(const ShardJob& job, const OutputFolder& out) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const localizer::Dataset dataset = localizer::Dataset::open(job.dataset);
  const auto truth = localizer::read_tum(job.dataset / "truth/poses.txt");
  const auto gps = localizer::read_tum(job.dataset / "truth/gps.txt");
  const std::vector<FaultSpan> faults = read_faults(job.dataset / "truth/faults.yaml");
  const localizer::OracleSemantics oracle(job.dataset);
  std::unique_ptr<localizer::LearnedSemantics> learned;
  if (job.semantics == "learned") learned = localizer::LearnedSemantics::load(job.models);
  const localizer::SemanticSource* semantics =
      learned ? static_cast<const localizer::SemanticSource*>(learned.get()) : &oracle;

  json record{{"format", "ugvreg-shard-1"},
              {"result", job.result},
              {"scenario", job.scenario.simulation.name},
              {"scenario_file", job.scenario_file.string()},
              {"seeds", job.seeds},
              {"first", job.first},
              {"semantics", job.semantics},
              {"provenance", provenance_json()},
              {"faults", faults_json(faults)}};
  json variants = json::object(), timing = json::object(), predictions = json::object(),
       errors = json::object(), figures = json::array();
  const auto figure = [&figures](const std::string& file, const std::string& caption) {
    figures.push_back({{"file", file}, {"caption", caption}});
  };
  std::vector<double> t_s;
  for (const localizer::Method method :
       {localizer::Method::kRange, localizer::Method::kRangeSemantic}) {
    localizer::LocalizerConfig config = job.scenario.localizer;
    config.method = method;
    config.descriptor_cache_dir = job.cache;
    const std::string name = method == localizer::Method::kRange ? "RANGE" : "RANGE-SEMANTIC";
    const localizer::Observations obs = localizer::observe(
        dataset, config, method == localizer::Method::kRange ? nullptr : semantics,
        [&](std::size_t d, std::size_t t) {
          progress_line(job.result + ": observe " + name, d, t);
        });
    if (job.first && method == localizer::Method::kRangeSemantic) {
      cv::imwrite(out.path("RANGE-SEMANTIC_map_labels.png").string(),
                  map_labels_picture(obs.map.labels, job.dataset / "truth/aerial/labels.png"));
      figure("RANGE-SEMANTIC_map_labels.png",
             std::string("Aerial labels RANGE-SEMANTIC matches against: the ") +
                 (job.semantics == "learned" ? "learned segmentation" : "true labels (oracle)") +
                 " after the DEM refinement (left) beside the true labels (right)");
    }
    json online = json::array(), full = json::array();
    double seconds_tracking = 0.0;
    localizer::LocalizationResult first;
    config.tracker = localizer::TrackerKind::kPaper;
    for (std::size_t i = 0; i < job.seeds.size(); ++i) {
      const std::uint64_t seed = job.seeds[i];
      const localizer::LocalizationResult r = localizer::track(obs, dataset.slam(), config, seed);
      seconds_tracking += r.seconds;
      const fs::path rel = fs::path("runs") / name / ("seed-" + std::to_string(seed));
      write_run_files(out, rel, obs, r);
      const TrajectoryErrors e_online =
          evaluate_trajectory(r.online, truth, gps, out.out() / rel / "online.txt");
      const TrajectoryErrors e_full = evaluate_trajectory(r.full.empty() ? r.online : r.full, truth,
                                                          gps, out.out() / rel / "full.txt");
      online.push_back(run_metrics(seed, e_online));
      online.back()["online"] = tracking_metrics(r.frames, e_online);
      online.back()["online"]["faults"] = fault_metrics(r.frames, e_online, faults);
      full.push_back(run_metrics(seed, e_full));
      if (i == 0) {
        t_s = e_online.t_s;
        errors[name] = e_online.error_truth_m;
        errors[name + "-FULL"] = e_full.error_truth_m;
        first = r;
      }
      progress_line(job.result + ": track " + name, i + 1, job.seeds.size());
    }
    variants[name] = online;
    variants[name + "-FULL"] = full;
    double scoring = 0.0;
    for (const auto& f : obs.frames) scoring += f.seconds_scoring;
    timing[name] = {
        {"descriptors_s", obs.seconds_descriptors},
        {"descriptors_from_cache", obs.descriptors_from_cache},
        {"scoring_ms_per_frame",
         1e3 * scoring / static_cast<double>(std::max<std::size_t>(1, obs.frames.size()))},
        {"tracking_s_per_run", seconds_tracking / static_cast<double>(job.seeds.size())},
        {"traversable_pixels", obs.map.descriptors.size()}};
    // The independent predictions x̂_t themselves (seed-independent): how often argmax S lands
    // near the truth says how informative a descriptor is, before RANSAC and the filter.
    std::vector<double> prediction_error;
    for (std::size_t k = 0; k < obs.frames.size(); ++k)
      prediction_error.push_back(
          (obs.frames[k].prediction_map - truth[k].T.translation().head<2>()).norm());
    const auto within = [&prediction_error](double m) {
      return static_cast<double>(std::count_if(prediction_error.begin(), prediction_error.end(),
                                               [m](double e) { return e < m; })) /
             static_cast<double>(prediction_error.size());
    };
    std::size_t worst = 0;
    for (std::size_t k = 0; k < obs.frames.size(); ++k)
      if (prediction_error[k] > prediction_error[worst]) worst = k;
    const std::size_t turn = sharpest_turn(truth);
    predictions[name] = {{"share_within_2m", within(2.0)},
                         {"share_within_5m", within(5.0)},
                         {"median_m", error_stats(prediction_error).median_m},
                         {"heatmap_frames", {{"ambiguous", worst}, {"intersection", turn}}}};
    if (!job.first) continue;
    // The grid tracker does not use the seed: one run stands for all seeds.
    config.tracker = localizer::TrackerKind::kGrid;
    const localizer::LocalizationResult g =
        localizer::track(obs, dataset.slam(), config, job.seeds.front());
    const fs::path grid_rel = fs::path("runs") / (name + "-GRID");
    write_run_files(out, grid_rel, obs, g);
    const TrajectoryErrors e_grid =
        evaluate_trajectory(g.online, truth, gps, out.out() / grid_rel / "online.txt");
    const TrajectoryErrors e_grid_full = evaluate_trajectory(
        g.full.empty() ? g.online : g.full, truth, gps, out.out() / grid_rel / "full.txt");
    json grid = run_metrics(job.seeds.front(), e_grid);
    grid["online"] = tracking_metrics(g.frames, e_grid);
    grid["online"]["faults"] = fault_metrics(g.frames, e_grid, faults);
    variants[name + "-GRID"] = json::array({grid});
    variants[name + "-GRID-FULL"] = json::array({run_metrics(job.seeds.front(), e_grid_full)});
    errors[name + "-GRID"] = e_grid.error_truth_m;
    errors[name + "-GRID-FULL"] = e_grid_full.error_truth_m;
    timing[name]["grid_tracking_s"] = g.seconds;
    // Pictures of the first seed: trajectories, and heat maps (Fig. 2) at the most ambiguous frame
    // (the independent prediction farthest from the truth) and at an intersection (the middle of
    // the route's sharpest turn; routes turn at intersections).
    write_estimates(out.path(name + "_estimates.csv"), obs, first);
    write_estimates(out.path(name + "-GRID_estimates.csv"), obs, g);
    write_trajectory_picture(out.path(name + "_trajectory.png"), dataset, first.online,
                             first.full.empty() ? first.online : first.full, truth, gps,
                             &first.frames);
    write_trajectory_picture(out.path(name + "-GRID_trajectory.png"), dataset, g.online,
                             g.full.empty() ? g.online : g.full, truth, gps, &g.frames);
    figure(name + "_trajectory.png",
           name + " and " + name +
               "-FULL (paper tracker, first run) over the orthophoto: truth green, GPS blue, "
               "online red where tracking, grey while localizing, magenta when lost, full yellow, "
               "95 % ellipses white (Fig. 5)");
    figure(name + "-GRID_trajectory.png",
           name + "-GRID and " + name + "-GRID-FULL (grid tracker), colours as above");
    for (const auto& [k, what] : std::vector<std::pair<std::size_t, std::string>>{
             {worst, "ambiguous"}, {turn, "intersection"}}) {
      const Eigen::Vector2d truth_xy = truth[k].T.translation().head<2>();
      const std::string file = name + "_heatmap_" + what + ".png";
      write_heatmap(out.path(file), dataset, obs.map, obs.frames[k], first.frames[k].estimate_map,
                    &truth_xy);
      char caption[256];
      std::snprintf(
          caption, sizeof caption,
          "%s score heat map S at frame %zu, %s (prediction error %.1f m): truth green circle, "
          "argmax white cross, particle estimate magenta (Fig. 2)",
          name.c_str(), k,
          what == "ambiguous" ? "the most ambiguous frame"
                              : "at an intersection (the route's sharpest turn)",
          prediction_error[k]);
      figure(file, caption);
    }
  }
  record["frames"] = t_s.size();
  record["variants"] = variants;
  record["independent_predictions"] = predictions;
  if (job.first) {
    record["t_s"] = t_s;
    record["errors_first_seed_m"] = errors;
    record["figures"] = figures;
  }
  timing["shard_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
  record["timing"] = timing;
  sim::write_text(out.path("shard.json"), record.dump(1) + "\n");
  return record;
}

}  // namespace ugvreg
