#include "sweep_shard.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <numeric>
#include <opencv2/imgcodecs.hpp>

#include "command.hpp"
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

// What a shard reads once, before any variant runs: the dataset, the truth it is scored against,
// its faults, and the label source of the semantic variants.
struct ShardInputs {
  explicit ShardInputs(const ShardJob& job)
      : dataset(localizer::Dataset::open(job.dataset)),
        truth(localizer::read_tum(job.dataset / "truth/poses.txt")),
        gps(localizer::read_tum(job.dataset / "truth/gps.txt")),
        faults(read_faults(job.dataset / "truth/faults.yaml")),
        oracle(job.dataset) {
    if (job.semantics == Semantics::kLearned)
      learned = localizer::LearnedSemantics::load(job.models);
  }
  const localizer::SemanticSource* semantics(localizer::Method method) const {
    if (method == localizer::Method::kRange) return nullptr;
    return learned ? static_cast<const localizer::SemanticSource*>(learned.get()) : &oracle;
  }

  localizer::Dataset dataset;
  std::vector<localizer::StampedPose> truth, gps;
  std::vector<FaultSpan> faults;
  localizer::OracleSemantics oracle;
  std::unique_ptr<localizer::LearnedSemantics> learned;
};

// What the shard's record gathers over the methods (shard.json).
struct ShardRecord {
  json variants = json::object(), timing = json::object(), predictions = json::object(),
       errors = json::object(), figures = json::array();
  std::vector<double> t_s;  // the frames' times, from the first seed's evaluation

  void figure(const std::string& file, const std::string& caption) {
    figures.push_back({{"file", file}, {"caption", caption}});
  }
};

// A tracker run's metrics entry: the run's figures, its online behaviour and its faults.
json tracked_run_metrics(std::uint64_t seed, const localizer::LocalizationResult& r,
                         const TrajectoryErrors& e_online, const ShardInputs& in) {
  json metrics = run_metrics(seed, e_online);
  metrics["online"] = tracking_metrics(r.frames, e_online);
  metrics["online"]["faults"] = fault_metrics(r.frames, e_online, in.faults);
  return metrics;
}

// The paper's tracker over every seed of the shard (<name> and <name>-FULL); returns the first
// seed's result, which the pictures show.
localizer::LocalizationResult track_seeds(const ShardJob& job, const ShardInputs& in,
                                          const localizer::Observations& obs,
                                          localizer::LocalizerConfig config,
                                          const std::string& name, const OutputFolder& out,
                                          Progress& progress, ShardRecord& rec) {
  json online = json::array(), full = json::array();
  double seconds_tracking = 0.0;
  localizer::LocalizationResult first;
  config.tracker = localizer::TrackerKind::kPaper;
  for (std::size_t i = 0; i < job.seeds.size(); ++i) {
    const std::uint64_t seed = job.seeds[i];
    const localizer::LocalizationResult r = localizer::track(obs, in.dataset.slam(), config, seed);
    seconds_tracking += r.seconds;
    const fs::path rel = fs::path("runs") / name / ("seed-" + std::to_string(seed));
    write_run_files(out, rel, obs, r);
    const TrajectoryErrors e_online =
        evaluate_trajectory(r.online, in.truth, in.gps, out.out() / rel / "online.txt");
    const TrajectoryErrors e_full = evaluate_trajectory(
        r.full.empty() ? r.online : r.full, in.truth, in.gps, out.out() / rel / "full.txt");
    online.push_back(tracked_run_metrics(seed, r, e_online, in));
    full.push_back(run_metrics(seed, e_full));
    if (i == 0) {
      rec.t_s = e_online.t_s;
      rec.errors[name] = e_online.error_truth_m;
      rec.errors[name + "-FULL"] = e_full.error_truth_m;
      first = r;
    }
    progress(job.result + ": track " + name, i + 1, job.seeds.size());
  }
  rec.variants[name] = online;
  rec.variants[name + "-FULL"] = full;
  double scoring = 0.0;
  for (const auto& f : obs.frames) scoring += f.seconds_scoring;
  rec.timing[name] = {
      {"descriptors_s", obs.seconds_descriptors},
      {"descriptors_from_cache", obs.descriptors_from_cache},
      {"scoring_ms_per_frame",
       1e3 * scoring / static_cast<double>(std::max<std::size_t>(1, obs.frames.size()))},
      {"tracking_s_per_run", seconds_tracking / static_cast<double>(job.seeds.size())},
      {"traversable_pixels", obs.map.descriptors.size()}};
  return first;
}

// The independent predictions x̂_t themselves (seed-independent): how often argmax S lands near
// the truth says how informative a descriptor is, before RANSAC and the filter. Returns each
// frame's prediction error.
std::vector<double> prediction_errors(const localizer::Observations& obs, const ShardInputs& in) {
  std::vector<double> prediction_error;
  for (std::size_t k = 0; k < obs.frames.size(); ++k)
    prediction_error.push_back(
        (obs.frames[k].prediction_map - in.truth[k].T.translation().head<2>()).norm());
  return prediction_error;
}

// The frames the heat maps show (Fig. 2): the most ambiguous one (the independent prediction
// farthest from the truth) and an intersection (the middle of the route's sharpest turn; routes
// turn at intersections).
struct HeatmapFrames {
  std::size_t ambiguous = 0, intersection = 0;
};

json prediction_json(const std::vector<double>& prediction_error, const HeatmapFrames& shown) {
  const auto within = [&prediction_error](double m) {
    return static_cast<double>(std::count_if(prediction_error.begin(), prediction_error.end(),
                                             [m](double e) { return e < m; })) /
           static_cast<double>(prediction_error.size());
  };
  return {
      {"share_within_2m", within(2.0)},
      {"share_within_5m", within(5.0)},
      {"median_m", error_stats(prediction_error).median_m},
      {"heatmap_frames", {{"ambiguous", shown.ambiguous}, {"intersection", shown.intersection}}}};
}

// The grid tracker (<name>-GRID, <name>-GRID-FULL), which does not use the seed: one run stands
// for all seeds.
localizer::LocalizationResult track_grid(const ShardJob& job, const ShardInputs& in,
                                         const localizer::Observations& obs,
                                         localizer::LocalizerConfig config, const std::string& name,
                                         const OutputFolder& out, ShardRecord& rec) {
  config.tracker = localizer::TrackerKind::kGrid;
  const localizer::LocalizationResult g =
      localizer::track(obs, in.dataset.slam(), config, job.seeds.front());
  const fs::path grid_rel = fs::path("runs") / (name + "-GRID");
  write_run_files(out, grid_rel, obs, g);
  const TrajectoryErrors e_grid =
      evaluate_trajectory(g.online, in.truth, in.gps, out.out() / grid_rel / "online.txt");
  const TrajectoryErrors e_grid_full = evaluate_trajectory(
      g.full.empty() ? g.online : g.full, in.truth, in.gps, out.out() / grid_rel / "full.txt");
  rec.variants[name + "-GRID"] =
      json::array({tracked_run_metrics(job.seeds.front(), g, e_grid, in)});
  rec.variants[name + "-GRID-FULL"] = json::array({run_metrics(job.seeds.front(), e_grid_full)});
  rec.errors[name + "-GRID"] = e_grid.error_truth_m;
  rec.errors[name + "-GRID-FULL"] = e_grid_full.error_truth_m;
  rec.timing[name]["grid_tracking_s"] = g.seconds;
  return g;
}

// The pictures of the first seed: trajectories of both trackers, and the heat maps.
void write_pictures(const ShardInputs& in, const localizer::Observations& obs,
                    const std::string& name, const localizer::LocalizationResult& first,
                    const localizer::LocalizationResult& g,
                    const std::vector<double>& prediction_error, const HeatmapFrames& shown,
                    const OutputFolder& out, ShardRecord& rec) {
  write_estimates(out.path(name + "_estimates.csv"), obs, first);
  write_estimates(out.path(name + "-GRID_estimates.csv"), obs, g);
  write_trajectory_picture(out.path(name + "_trajectory.png"), in.dataset, first.online,
                           first.full.empty() ? first.online : first.full, in.truth, in.gps,
                           &first.frames);
  write_trajectory_picture(out.path(name + "-GRID_trajectory.png"), in.dataset, g.online,
                           g.full.empty() ? g.online : g.full, in.truth, in.gps, &g.frames);
  rec.figure(name + "_trajectory.png",
             name + " and " + name +
                 "-FULL (paper tracker, first run) over the orthophoto: truth green, GPS blue, "
                 "online red where tracking, grey while localizing, magenta when lost, full "
                 "yellow, 95 % ellipses white (Fig. 5)");
  rec.figure(name + "-GRID_trajectory.png",
             name + "-GRID and " + name + "-GRID-FULL (grid tracker), colours as above");
  for (const auto& [k, what] : std::vector<std::pair<std::size_t, std::string>>{
           {shown.ambiguous, "ambiguous"}, {shown.intersection, "intersection"}}) {
    const Eigen::Vector2d truth_xy = in.truth[k].T.translation().head<2>();
    const std::string file = name + "_heatmap_" + what + ".png";
    write_heatmap(out.path(file), in.dataset, obs.map, obs.frames[k], first.frames[k].estimate_map,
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
    rec.figure(file, caption);
  }
}

// One method's variants: observe once, the paper's tracker per seed, the predictions, and in the
// point's first shard the grid tracker and the pictures.
void run_method(const ShardJob& job, const ShardInputs& in, localizer::Method method,
                const OutputFolder& out, Progress& progress, ShardRecord& rec) {
  localizer::LocalizerConfig config = job.scenario.localizer;
  config.method = method;
  config.descriptor_cache_dir = job.cache;
  const std::string name = method == localizer::Method::kRange ? "RANGE" : "RANGE-SEMANTIC";
  const localizer::Observations obs = localizer::observe(
      in.dataset, config, in.semantics(method),
      [&](std::size_t d, std::size_t t) { progress(job.result + ": observe " + name, d, t); });
  if (job.first && method == localizer::Method::kRangeSemantic) {
    cv::imwrite(out.path("RANGE-SEMANTIC_map_labels.png").string(),
                map_labels_picture(obs.map.labels, job.dataset / "truth/aerial/labels.png"));
    rec.figure("RANGE-SEMANTIC_map_labels.png",
               std::string("Aerial labels RANGE-SEMANTIC matches against: the ") +
                   (job.semantics == Semantics::kLearned ? "learned segmentation"
                                                         : "true labels (oracle)") +
                   " after the DEM refinement (left) beside the true labels (right)");
  }
  const localizer::LocalizationResult first =
      track_seeds(job, in, obs, config, name, out, progress, rec);
  const std::vector<double> prediction_error = prediction_errors(obs, in);
  HeatmapFrames shown;
  for (std::size_t k = 0; k < obs.frames.size(); ++k)
    if (prediction_error[k] > prediction_error[shown.ambiguous]) shown.ambiguous = k;
  shown.intersection = sharpest_turn(in.truth);
  rec.predictions[name] = prediction_json(prediction_error, shown);
  if (!job.first) return;
  const localizer::LocalizationResult g = track_grid(job, in, obs, config, name, out, rec);
  write_pictures(in, obs, name, first, g, prediction_error, shown, out, rec);
}

}  // namespace

json run_shard(const ShardJob& job, const OutputFolder& out) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const ShardInputs in(job);
  json record{{"format", "ugvreg-shard-1"},
              {"result", job.result},
              {"scenario", job.scenario.simulation.name},
              {"scenario_file", job.scenario_file.string()},
              {"seeds", job.seeds},
              {"first", job.first},
              {"semantics", semantics_name(job.semantics)},
              {"provenance", provenance_json()},
              {"faults", faults_json(in.faults)}};
  ShardRecord rec;
  Progress progress;
  for (const localizer::Method method :
       {localizer::Method::kRange, localizer::Method::kRangeSemantic})
    run_method(job, in, method, out, progress, rec);
  record["frames"] = rec.t_s.size();
  record["variants"] = rec.variants;
  record["independent_predictions"] = rec.predictions;
  if (job.first) {
    record["t_s"] = rec.t_s;
    record["errors_first_seed_m"] = rec.errors;
    record["figures"] = rec.figures;
  }
  rec.timing["shard_s"] = std::chrono::duration<double>(Clock::now() - t0).count();
  record["timing"] = rec.timing;
  sim::write_text(out.path("shard.json"), record.dump(1) + "\n");
  return record;
}

}  // namespace ugvreg
