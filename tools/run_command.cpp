#include "run_command.hpp"
#include "output.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include "cmd_segment.hpp"
#include "evaluate.hpp"
#include "localizer/learned_semantics.hpp"
#include "localizer/pipeline.hpp"
#include "pictures.hpp"
#include "report.hpp"
#include "scenario_yaml.hpp"
#include "sim/dataset_writer.hpp"
#include "sim/aerial.hpp"
#include "sim/simulate.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

void progress_line(const char* stage, std::size_t done, std::size_t total) {
  static const bool tty = ::isatty(2) != 0;
  if (tty) {
    std::fprintf(stderr, "\r%-26s %4zu/%zu%s", stage, done, total, done == total ? "\n" : "");
  } else if (done == total || done % std::max<std::size_t>(1, total / 5) == 0) {
    std::fprintf(stderr, "%s %zu/%zu\n", stage, done, total);
  }
}

double mean(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size()); }
double standard_error(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1)) / std::sqrt(static_cast<double>(v.size()));
}

struct Variant {
  std::string name;
  std::vector<double> mean_truth_m, mean_gps_m;  // one per run: the run's mean over all frames
  std::vector<double> errors_seed1_m;            // per frame, first run (error over time)
  json tracking;                                 // online variants: tracking_metrics() of the first run
  double seconds_tracking = 0.0;
};

// What a robot's user asks of an online estimate, per status (docs/SCENARIOS.md, "Metrics"):
// errors over the frames reported `tracking`, the first fix (first frame reported tracking
// within 5 m of the truth), the worst tracking error, and calibration: the share of tracking
// frames whose true position lies inside the estimate's 95 % covariance ellipse
// (NEES = dᵀ Σ⁻¹ d ≤ 5.991, χ² with 2 degrees of freedom; 0.95 for an honest filter).
json tracking_metrics(const std::vector<localizer::FrameResult>& frames, const TrajectoryErrors& e) {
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
  return {{"frames_localizing", counts[0]},
          {"frames_tracking", counts[1]},
          {"frames_lost", counts[2]},
          {"mean_tracking_m", st.mean_m},
          {"median_tracking_m", st.median_m},
          {"p95_tracking_m", st.p95_m},
          {"max_tracking_m", st.max_m},
          {"mean_heading_tracking_deg", heading_errors.empty() ? 0.0 : mean(heading_errors)},
          {"first_fix_frame", first_fix},
          {"calibration_95", tracking_errors.empty() ? 0.0 : static_cast<double>(inside) / static_cast<double>(tracking_errors.size())}};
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
        throw localizer::DatasetError(file, "a fault's first_frame must be >= 0 and its last_frame not before it");
      out.push_back(span);
    }
  } catch (const YAML::Exception& ex) {
    throw localizer::DatasetError(file, std::string("malformed: ") + ex.what());
  }
  return out;
}

json faults_json(const std::vector<FaultSpan>& faults) {
  json out = json::array();
  for (const FaultSpan& f : faults) out.push_back({{"type", f.type}, {"first_frame", f.first_frame}, {"last_frame", f.last_frame}});
  return out;
}

// The faults as the tracker lived them: for each, how many frames after its first frame the
// status left `tracking` (kidnap, slam_reset, slam_jump: a robot that does not notice is
// confidently wrong), and how many frames after its first frame the robot was tracked again
// within 2 m of the truth (after the fault's last frame for blackouts and occlusions). -1: never.
json fault_metrics(const std::vector<localizer::FrameResult>& frames, const TrajectoryErrors& e, const std::vector<FaultSpan>& faults) {
  json out = faults_json(faults);
  for (std::size_t n = 0; n < faults.size(); ++n) {
    const FaultSpan& f = faults[n];
    const bool needs_lost = f.type == "kidnap" || f.type == "slam_reset" || f.type == "slam_jump";
    int lost = -1, recovered = -1;
    for (int k = f.first_frame; k < static_cast<int>(frames.size()); ++k) {
      const bool tracking = frames[static_cast<std::size_t>(k)].estimate.status == localizer::TrackStatus::kTracking;
      if (lost < 0 && !tracking) lost = k - f.first_frame;
      const bool after = needs_lost ? lost >= 0 : k > f.last_frame;
      if (after && recovered < 0 && tracking && e.error_truth_m[static_cast<std::size_t>(k)] <= 2.0) recovered = k - f.first_frame;
    }
    out[n]["lost_after_frames"] = needs_lost ? json(lost) : json();
    out[n]["recovered_after_frames"] = recovered;
  }
  return out;
}

void write_estimates(const fs::path& file, const localizer::Observations& obs, const localizer::LocalizationResult& r) {
  std::string text = estimates_csv_header();
  for (std::size_t k = 0; k < r.frames.size(); ++k) text += estimates_csv_row(obs.frames[k].index, obs.frames[k].t_s, r.frames[k].estimate);
  sim::write_text(file, text);
}

// The check file (docs/SCENARIOS.md): variants, each with bounds. On every variant: mean_truth_m,
// mean_gps_m (<=) and below (a variant whose mean error vs truth must be larger). On the online
// variants (RANGE, RANGE-SEMANTIC and their -GRID twins) also the tracking metrics:
// mean_tracking_m, p95_tracking_m, max_tracking_m, mean_heading_tracking_deg, first_fix_frame
// (<=), calibration_min (>=), calibration_max (<=), and for the faults of truth/faults.yaml
// lost_within_frames and recovered_within_frames (<=, every fault that has the figure; never is
// a failure).
const char* const kVariants[] = {"RANGE", "RANGE-FULL", "RANGE-SEMANTIC", "RANGE-SEMANTIC-FULL",
                                 "RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC-GRID", "RANGE-SEMANTIC-GRID-FULL"};
const char* const kOnlineUpper[] = {"mean_tracking_m", "p95_tracking_m", "max_tracking_m", "mean_heading_tracking_deg",
                                    "first_fix_frame"};

bool online_variant(const std::string& name) { return name.size() < 5 || name.compare(name.size() - 5, 5, "-FULL") != 0; }

YAML::Node load_check(const fs::path& check_file) {
  try {
    return YAML::LoadFile(check_file.string());
  } catch (const YAML::Exception& e) {
    throw ConfigError(check_file.string() + ": malformed YAML: " + e.what());
  }
}

void validate_check(const fs::path& check_file) {
  const YAML::Node bounds = load_check(check_file);
  if (!bounds.IsMap()) throw ConfigError(check_file.string() + ": must map variants to their bounds");
  for (const auto& variant : bounds) {
    const std::string name = variant.first.Scalar();
    if (std::find(std::begin(kVariants), std::end(kVariants), name) == std::end(kVariants))
      throw ConfigError(check_file.string() + ": unknown variant '" + name + "'");
    if (!variant.second.IsMap()) throw ConfigError(check_file.string() + ": '" + name + "' must map bounds to values");
    for (const auto& bound : variant.second) {
      const std::string key = bound.first.Scalar();
      const bool common = key == "below" || key == "mean_truth_m" || key == "mean_gps_m";
      const bool online = std::find(std::begin(kOnlineUpper), std::end(kOnlineUpper), key) != std::end(kOnlineUpper) ||
                          key == "calibration_min" || key == "calibration_max" || key == "lost_within_frames" ||
                          key == "recovered_within_frames";
      if (!common && !(online && online_variant(name)))
        throw ConfigError(check_file.string() + ": '" + name + "." + key + "' is not a bound of this variant (docs/SCENARIOS.md)");
      if (key == "below") {
        if (!bound.second.IsScalar() || std::find(std::begin(kVariants), std::end(kVariants), bound.second.Scalar()) == std::end(kVariants))
          throw ConfigError(check_file.string() + ": '" + name + ".below' names unknown variant '" + bound.second.Scalar() + "'");
        continue;
      }
      try {
        (void)bound.second.as<double>();
      } catch (const YAML::Exception&) {
        throw ConfigError(check_file.string() + ": '" + name + "." + key + "' must be a number");
      }
    }
  }
}

// Compares the metrics with the bounds of a check file; prints every comparison.
bool passes_check(const json& metrics, const fs::path& check_file) {
  const YAML::Node bounds = load_check(check_file);
  bool ok = true;
  auto report = [&ok](const std::string& name, const std::string& what, double value, const char* op, double limit, bool pass) {
    std::printf("check %-26s %-26s %8.3f %s %8.3f  %s\n", name.c_str(), what.c_str(), value, op, limit, pass ? "ok" : "FAILED");
    ok = ok && pass;
  };
  for (const auto& variant : bounds) {
    const std::string name = variant.first.as<std::string>();
    const json& v = metrics["variants"][name];
    for (const auto& bound : variant.second) {
      const std::string key = bound.first.as<std::string>();
      if (key == "below") {  // this variant's error vs truth is smaller than another's
        const std::string other = bound.second.as<std::string>();
        report(name, "below " + other, v["mean_truth_m"].get<double>(), "< ", metrics["variants"][other]["mean_truth_m"].get<double>(),
               v["mean_truth_m"].get<double>() < metrics["variants"][other]["mean_truth_m"].get<double>());
        continue;
      }
      const double limit = bound.second.as<double>();
      if (key == "mean_truth_m" || key == "mean_gps_m") {
        report(name, key, v[key].get<double>(), "<=", limit, v[key].get<double>() <= limit);
      } else if (key == "calibration_min" || key == "calibration_max") {
        const double c = v["online"]["calibration_95"].get<double>();
        report(name, key == "calibration_min" ? "calibration_95 >=" : "calibration_95 <=", c, key == "calibration_min" ? ">=" : "<=", limit,
               key == "calibration_min" ? c >= limit : c <= limit);
      } else if (key == "lost_within_frames" || key == "recovered_within_frames") {
        const std::string figure = key == "lost_within_frames" ? "lost_after_frames" : "recovered_after_frames";
        for (const json& f : v["online"]["faults"]) {
          if (f[figure].is_null()) continue;
          const int n = f[figure].get<int>();
          report(name, f["type"].get<std::string>() + "@" + std::to_string(f["first_frame"].get<int>()) + " " + figure, n, "<=", limit,
                 n >= 0 && n <= limit);
        }
      } else {
        const double value = v["online"][key].get<double>();
        report(name, key, value, "<=", limit, value <= limit && !(key == "first_fix_frame" && value < 0));
      }
    }
  }
  // The paper's finding on every scenario without faults: the FULL fit is no worse than online
  // (a kidnapping or a SLAM reset breaks the one similarity FULL fits).
  if (metrics["faults"].empty()) {
    for (const char* v : {"RANGE", "RANGE-SEMANTIC"}) {
      const double online = metrics["variants"][v]["mean_truth_m"].get<double>();
      const double full = metrics["variants"][std::string(v) + "-FULL"]["mean_truth_m"].get<double>();
      report(v, "FULL <= online", full, "<=", online, full <= online);
    }
  }
  return ok;
}

}  // namespace

int run_scenario(const RunOptions& o) {
  const auto t0 = Clock::now();
  if (o.runs < 1 || o.runs > 1000) throw std::invalid_argument("--runs must be in [1, 1000]");
  if (o.semantics != "oracle" && o.semantics != "learned") throw std::invalid_argument("--semantics must be learned or oracle");
  // --out holds dataset/, training/, models/ and results/, each written whole by its own step
  // (output.hpp); the folder is marked as run's output before the first of them.
  check_output(o.out, "run", {o.scenario, o.models, o.check}, o.overwrite);
  const Scenario scenario = load_scenario(o.scenario);
  if (!o.check.empty()) validate_check(o.check);  // a malformed check file fails before any work
  fs::create_directories(o.out);
  if (manifest_command(o.out) != "run")
    write_file_atomically(o.out / kManifestName, json{{"command", "run"}, {"scenario", o.scenario.string()}}.dump(2) + "\n");
  const fs::path dataset_dir = o.out / "dataset";
  if (!(o.reuse_dataset && fs::exists(dataset_dir / "dataset.yaml"))) {
    OutputFolder dataset_out(dataset_dir, "simulate", {o.scenario}, true);
    sim::simulate(scenario.simulation, dataset_out.staging(),
                  [](const sim::SimulationProgress& p) { progress_line(("simulate: " + p.stage).c_str(), p.done, p.total); });
    dataset_out.commit();
  }
  const localizer::Dataset dataset = localizer::Dataset::open(dataset_dir);
  const auto truth = localizer::read_tum(dataset_dir / "truth/poses.txt");
  const auto gps = localizer::read_tum(dataset_dir / "truth/gps.txt");
  const std::vector<FaultSpan> faults = read_faults(dataset_dir / "truth/faults.yaml");
  const localizer::OracleSemantics oracle(dataset_dir);
  std::unique_ptr<localizer::LearnedSemantics> learned;
  fs::path models = o.models;
  if (o.semantics == "learned") {
    if (models.empty()) {
      models = o.out / "models";
      if (!fs::exists(models / "aerial.yml") || !fs::exists(models / "ground.yml")) {
        ExportTrainingArgs ex;  // sites other than the scenario's: the generator's default seeds
        ex.out = o.out / "training";
        ex.overwrite = true;    // inside run's own folder
        cmd_export_training(ex);
        TrainSegmenterArgs tr;
        tr.data = ex.out;
        tr.out = models;
        tr.overwrite = true;
        cmd_train_segmenter(tr);
      }
    }
    learned = localizer::LearnedSemantics::load(models);
  }
  const localizer::SemanticSource* semantics =
      o.semantics == "learned" ? static_cast<const localizer::SemanticSource*>(learned.get()) : &oracle;

  OutputFolder out(o.out / "results", "run", {}, true);
  std::vector<Variant> variants;
  json timing, predictions;
  std::vector<double> t_s;
  std::vector<ReportFigure> figures;
  const auto read_picture = [](const fs::path& file) { return cv::imread(file.string(), cv::IMREAD_COLOR); };
  for (const localizer::Method method : {localizer::Method::kRange, localizer::Method::kRangeSemantic}) {
    localizer::LocalizerConfig config = scenario.localizer;
    config.method = method;
    config.descriptor_cache_dir = o.cache;
    const std::string name = method == localizer::Method::kRange ? "RANGE" : "RANGE-SEMANTIC";
    const localizer::Observations obs = localizer::observe(
        dataset, config, method == localizer::Method::kRange ? nullptr : semantics,
        [&name](std::size_t d, std::size_t t) { progress_line(("observe " + name).c_str(), d, t); });
    if (method == localizer::Method::kRangeSemantic)
      figures.push_back({std::string("Aerial labels RANGE-SEMANTIC matches against: the ") +
                             (o.semantics == "learned" ? "learned segmentation" : "true labels (oracle)") +
                             " after the DEM refinement (left) beside the true labels (right)",
                         map_labels_picture(obs.map.labels, dataset_dir / "truth/aerial/labels.png")});
    Variant online{name, {}, {}, {}, {}, 0.0}, full{name + "-FULL", {}, {}, {}, {}, 0.0};
    double seconds_tracking = 0.0;
    localizer::LocalizationResult first;
    config.tracker = localizer::TrackerKind::kPaper;
    for (int run = 1; run <= o.runs; ++run) {
      const localizer::LocalizationResult r = localizer::track(obs, dataset.slam(), config, static_cast<std::uint64_t>(run));
      seconds_tracking += r.seconds;
      const fs::path label = o.out / (name + " run " + std::to_string(run));
      const TrajectoryErrors e_online = evaluate_trajectory(r.online, truth, gps, label);
      const TrajectoryErrors e_full = evaluate_trajectory(r.full.empty() ? r.online : r.full, truth, gps, label);
      online.mean_truth_m.push_back(e_online.vs_truth.mean_m);
      online.mean_gps_m.push_back(e_online.vs_gps.mean_m);
      full.mean_truth_m.push_back(e_full.vs_truth.mean_m);
      full.mean_gps_m.push_back(e_full.vs_gps.mean_m);
      if (run == 1) {
        online.errors_seed1_m = e_online.error_truth_m;
        full.errors_seed1_m = e_full.error_truth_m;
        t_s = e_online.t_s;
        first = r;
        online.tracking = tracking_metrics(r.frames, e_online);
        online.tracking["faults"] = fault_metrics(r.frames, e_online, faults);
      }
      progress_line(("track " + name).c_str(), static_cast<std::size_t>(run), static_cast<std::size_t>(o.runs));
    }
    // The grid tracker is deterministic: one run stands for all seeds.
    config.tracker = localizer::TrackerKind::kGrid;
    const localizer::LocalizationResult g = localizer::track(obs, dataset.slam(), config, 1);
    const TrajectoryErrors e_grid = evaluate_trajectory(g.online, truth, gps, o.out / (name + "-GRID"));
    const TrajectoryErrors e_grid_full = evaluate_trajectory(g.full.empty() ? g.online : g.full, truth, gps, o.out / (name + "-GRID"));
    Variant grid{name + "-GRID", {e_grid.vs_truth.mean_m}, {e_grid.vs_gps.mean_m}, e_grid.error_truth_m, {}, 0.0};
    Variant grid_full{name + "-GRID-FULL", {e_grid_full.vs_truth.mean_m}, {e_grid_full.vs_gps.mean_m}, e_grid_full.error_truth_m, {}, 0.0};
    grid.tracking = tracking_metrics(g.frames, e_grid);
    grid.tracking["faults"] = fault_metrics(g.frames, e_grid, faults);
    grid.seconds_tracking = g.seconds;
    write_trajectory_picture(out.path(name + "-GRID_trajectory.png"), dataset, g.online, g.full.empty() ? g.online : g.full, truth,
                             gps, &g.frames);
    write_estimates(out.path(name + "-GRID_estimates.csv"), obs, g);
    write_estimates(out.path(name + "_estimates.csv"), obs, first);
    double scoring = 0.0;
    for (const auto& f : obs.frames) scoring += f.seconds_scoring;
    timing[name] = {{"descriptors_s", obs.seconds_descriptors},
                    {"descriptors_from_cache", obs.descriptors_from_cache},
                    {"scoring_ms_per_frame", 1e3 * scoring / static_cast<double>(obs.frames.size())},
                    {"tracking_s_per_run", seconds_tracking / o.runs},
                    {"traversable_pixels", obs.map.descriptors.size()}};
    // Pictures of the first run: trajectories, and heat maps (Fig. 2) at the most ambiguous frame
    // (the independent prediction farthest from the truth) and at an intersection (the middle of
    // the route's sharpest turn; routes turn at intersections).
    write_trajectory_picture(out.path(name + "_trajectory.png"), dataset, first.online,
                             first.full.empty() ? first.online : first.full, truth, gps, &first.frames);
    figures.push_back({name + " and " + name + "-FULL (paper tracker, first run) over the orthophoto: truth green, GPS blue, "
                       "online red where tracking, grey while localizing, magenta when lost, full yellow, 95 % ellipses white (Fig. 5)",
                       read_picture(out.path(name + "_trajectory.png"))});
    figures.push_back({name + "-GRID and " + name + "-GRID-FULL (grid tracker), colours as above",
                       read_picture(out.path(name + "-GRID_trajectory.png"))});
    std::size_t worst = 0;
    std::vector<double> prediction_error;
    for (std::size_t k = 0; k < obs.frames.size(); ++k)
      prediction_error.push_back((obs.frames[k].prediction_map - truth[k].T.translation().head<2>()).norm());
    // The independent predictions x̂_t themselves (seed-independent): how often argmax S lands
    // near the truth says how informative a descriptor is, before RANSAC and the filter.
    const auto within = [&prediction_error](double m) {
      return static_cast<double>(std::count_if(prediction_error.begin(), prediction_error.end(),
                                               [m](double e) { return e < m; })) /
             static_cast<double>(prediction_error.size());
    };
    for (std::size_t k = 0; k < obs.frames.size(); ++k)
      if (prediction_error[k] > prediction_error[worst]) worst = k;
    const std::size_t turn = sharpest_turn(truth);
    predictions[name] = {{"share_within_2m", within(2.0)}, {"share_within_5m", within(5.0)},
                         {"median_m", error_stats(prediction_error).median_m},
                         {"heatmap_frames", {{"ambiguous", worst}, {"intersection", turn}}}};
    for (const auto& [k, what] : std::vector<std::pair<std::size_t, std::string>>{{worst, "ambiguous"}, {turn, "intersection"}}) {
      const Eigen::Vector2d truth_xy = truth[k].T.translation().head<2>();
      const std::string file = name + "_heatmap_" + what + ".png";
      write_heatmap(out.path(file), dataset, obs.map, obs.frames[k], first.frames[k].estimate_map, &truth_xy);
      char caption[256];
      std::snprintf(caption, sizeof caption,
                    "%s score heat map S at frame %zu, %s (prediction error %.1f m): truth green circle, "
                    "argmax white cross, particle estimate magenta (Fig. 2)",
                    name.c_str(), k,
                    what == "ambiguous" ? "the most ambiguous frame" : "at an intersection (the route's sharpest turn)",
                    prediction_error[k]);
      figures.push_back({caption, read_picture(out.path(file))});
    }
    variants.push_back(std::move(online));
    variants.push_back(std::move(full));
    variants.push_back(std::move(grid));
    variants.push_back(std::move(grid_full));
  }

  json metrics;
  metrics["scenario"] = scenario.simulation.name;
  metrics["runs"] = o.runs;
  metrics["frames"] = static_cast<int>(t_s.size());
  metrics["semantics"] = o.semantics;
  for (const Variant& v : variants) {
    metrics["variants"][v.name] = {{"mean_truth_m", mean(v.mean_truth_m)}, {"stderr_truth_m", standard_error(v.mean_truth_m)},
                                   {"mean_gps_m", mean(v.mean_gps_m)},     {"stderr_gps_m", standard_error(v.mean_gps_m)},
                                   {"runs_truth_m", v.mean_truth_m},       {"runs_gps_m", v.mean_gps_m}};
    if (!v.tracking.is_null()) metrics["variants"][v.name]["online"] = v.tracking;
  }
  if (learned) {
    SegmentEvalArgs ev;
    ev.dataset = dataset_dir;
    ev.models = models;
    ev.every = 4;
    ev.out_json = out.path("segmentation.json");
    cmd_segment_eval(ev);
    std::ifstream in(ev.out_json);
    metrics["segmentation"] = json::parse(in);
  }
  metrics["independent_predictions"] = predictions;
  metrics["faults"] = faults_json(faults);  // what happened (the figures are per variant)
  timing["total_s"] = seconds_since(t0);
  metrics["timing"] = timing;
  sim::write_text(out.path("metrics.json"), metrics.dump(2) + "\n");
  ReportInputs report{metrics, dataset_dir, std::move(figures), t_s, {}};
  for (const Variant& v : variants) report.errors.push_back({v.name, v.errors_seed1_m});
  write_report(report, out.path("report"));
  out.commit();

  std::printf("%-22s %18s %18s\n", "variant", "vs truth (m)", "vs GPS (m)");
  for (const Variant& v : variants)
    std::printf("%-22s %9.3f ± %-6.3f %9.3f ± %-6.3f\n", v.name.c_str(), mean(v.mean_truth_m), standard_error(v.mean_truth_m),
                mean(v.mean_gps_m), standard_error(v.mean_gps_m));
  std::printf("metrics: %s\nreport:  %s\n", (o.out / "results/metrics.json").c_str(), (o.out / "results/report/index.html").c_str());
  if (!o.check.empty() && !passes_check(metrics, o.check)) {
    std::fprintf(stderr, "ugvreg: regression check %s failed\n", o.check.c_str());
    return 3;
  }
  return 0;
}

}  // namespace ugvreg
