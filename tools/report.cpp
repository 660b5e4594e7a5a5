#include "report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>

#include "html.hpp"
#include "sim/dataset_writer.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

const char* const kStyle =
    "body{font-family:sans-serif;max-width:1300px;margin:auto;padding:1em;color:#222}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #aaa;padding:4px "
    "10px;text-align:center}td{white-space:nowrap}"
    "th.row{text-align:left}td.best{font-weight:bold}img{max-width:100%;height:auto;border:1px "
    "solid #ccc}"
    "figure{margin:1.5em "
    "0}figcaption{max-width:1100px}p.note{font-size:90%;max-width:1100px;color:#444}";

// Paper tracker (seeded, K runs) and grid tracker (deterministic, one run), the paper's order.
const char* const kPaperVariants[] = {"RANGE", "RANGE-FULL", "RANGE-SEMANTIC",
                                      "RANGE-SEMANTIC-FULL"};
const char* const kGridVariants[] = {"RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC-GRID",
                                     "RANGE-SEMANTIC-GRID-FULL"};

std::string number(double value, int decimals = 3) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);
  return text;
}

std::vector<std::string> present(const json& variants, const char* const (&names)[4]) {
  std::vector<std::string> out;
  for (const char* n : names)
    if (variants.contains(n)) out.push_back(n);
  return out;
}

// One cell of Table I: mean ± standard error over the runs, marked † for a single run and * for
// runs that all gave the same value (the note below the table says why).
std::string table_one_cell(const json& v, const std::string& key, bool best) {
  const std::vector<double> runs = v.value("runs_" + key + "_m", std::vector<double>{});
  std::string cell = number(v["mean_" + key + "_m"].get<double>());
  if (runs.size() == 1)
    cell += "&nbsp;&dagger;";
  else if (std::adjacent_find(runs.begin(), runs.end(), std::not_equal_to<>()) == runs.end())
    cell += " &plusmn; 0.000&nbsp;*";
  else
    cell += " &plusmn; " + number(v["stderr_" + key + "_m"].get<double>());
  return std::string(best ? "<td class=\"best\">" : "<td>") + cell + "</td>";
}

// "seeds 1..N": the seeds of a result's N runs (run and sweep use seeds 1 to N).
std::string seeds_up_to(int runs) { return "seeds 1.." + std::to_string(runs); }

std::string table_one(const json& metrics) {
  const json& variants = metrics["variants"];
  const std::vector<std::string> paper = present(variants, kPaperVariants),
                                 grid = present(variants, kGridVariants);
  std::vector<std::string> all = paper;
  all.insert(all.end(), grid.begin(), grid.end());
  std::string h = "<table><tr><th></th>";
  if (!paper.empty())
    h += "<th colspan=\"" + std::to_string(paper.size()) + "\">paper tracker (particle filter), " +
         seeds_up_to(metrics["runs"].get<int>()) + "</th>";
  if (!grid.empty())
    h += "<th colspan=\"" + std::to_string(grid.size()) +
         "\">grid tracker (deterministic, one run)</th>";
  h += "</tr><tr><th></th>";
  for (const std::string& v : all) h += "<th>" + v + "</th>";
  h += "</tr>";
  for (const auto& [key, label] : std::vector<std::pair<std::string, std::string>>{
           {"gps", "difference to GPS (m)"}, {"truth", "error vs truth (m)"}}) {
    double lowest = INFINITY;
    for (const std::string& v : all)
      lowest = std::min(lowest, variants[v]["mean_" + key + "_m"].get<double>());
    h += "<tr><th class=\"row\">" + label + "</th>";
    for (const std::string& v : all)
      h += table_one_cell(variants[v], key,
                          variants[v]["mean_" + key + "_m"].get<double>() == lowest);
    h += "</tr>";
  }
  return h + "</table>";
}

std::string table_one_notes(const json& metrics) {
  const std::string table = table_one(metrics);
  std::string h =
      "<p class=\"note\">Each run's mean error over all frames, then the mean over the runs "
      "&plusmn; its standard error "
      "(the paper's Table I gives standard errors; the per-run values are <code>runs_gps_m</code> "
      "and "
      "<code>runs_truth_m</code> in metrics.json). Bold: the lowest of a row. The difference to "
      "GPS includes "
      "the GPS's own error; the error vs truth does not.";
  if (table.find("0.000&nbsp;*") != std::string::npos)
    h += "</p><p class=\"note\">* The same value in every run, so &plusmn; 0.000 is exact, not "
         "rounded. The paper tracker's "
         "FULL variant is one fit of the whole SLAM trajectory onto the independent predictions "
         "x&#770;<sub>t</sub> of all "
         "frames with a scan (RANSAC, then a least-squares refit on its inliers). The "
         "x&#770;<sub>t</sub> (the argmax of S) do not depend on the seed, and "
         "RANSAC's seeded draws find the same consensus set, so the FULL fit is deterministic "
         "given the observations.";
  if (table.find("&dagger;") != std::string::npos)
    h += "</p><p class=\"note\">&dagger; One run, so no spread: the grid tracker does not use the "
         "seed"
         " (or the run was made with <code>--runs 1</code>).";
  return table + h + "</p>";
}

// What a robot's user asks of the online estimate (first run), docs/SCENARIOS.md "Metrics".
std::string tracking_table(const json& variants) {
  std::string h =
      "<table><tr><th>online variant</th><th>frames tracking / localizing / lost</th><th>mean "
      "(m)</th>"
      "<th>median (m)</th><th>p95 (m)</th><th>max (m)</th><th>heading (&deg;)</th><th>first fix "
      "(frame)</th>"
      "<th>inside 95 % ellipse</th></tr>";
  for (auto it = variants.begin(); it != variants.end(); ++it) {
    if (!it->contains("online")) continue;
    const json& o = (*it)["online"];
    h += "<tr><th class=\"row\">" + html_escape(it.key()) + "</th><td>" +
         std::to_string(o["frames_tracking"].get<int>()) + " / " +
         std::to_string(o["frames_localizing"].get<int>()) + " / " +
         std::to_string(o["frames_lost"].get<int>()) + "</td>";
    for (const char* k :
         {"mean_tracking_m", "median_tracking_m", "p95_tracking_m", "max_tracking_m"})
      h += "<td>" + number(o[k].get<double>(), 2) + "</td>";
    const int fix = o["first_fix_frame"].get<int>();
    h += "<td>" + number(o["mean_heading_tracking_deg"].get<double>(), 1) + "</td><td>" +
         (fix < 0 ? "never" : std::to_string(fix)) + "</td><td>" +
         number(100.0 * o["calibration_95"].get<double>(), 1) + " %</td></tr>";
  }
  return h + "</table>";
}

std::string faults_table(const json& variants) {
  std::string h =
      "<table><tr><th>online variant</th><th>fault</th><th>frames</th><th>left tracking after "
      "(frames)</th>"
      "<th>tracked within 2 m again after (frames)</th></tr>";
  const auto frames = [](const json& n) {
    return n.is_null()        ? std::string("&ndash;")
           : n.get<int>() < 0 ? "never"
                              : std::to_string(n.get<int>());
  };
  for (auto it = variants.begin(); it != variants.end(); ++it)
    for (const json& f :
         it->contains("online") ? (*it)["online"].value("faults", json::array()) : json::array())
      h += "<tr><th class=\"row\">" + html_escape(it.key()) + "</th><td>" +
           html_escape(f["type"].get<std::string>()) + "</td><td>" +
           std::to_string(f["first_frame"].get<int>()) + "&ndash;" +
           std::to_string(f["last_frame"].get<int>()) + "</td><td>" +
           frames(f["lost_after_frames"]) + "</td><td>" + frames(f["recovered_after_frames"]) +
           "</td></tr>";
  return h + "</table>";
}

std::string predictions_table(const json& predictions) {
  std::string h =
      "<table><tr><th>descriptor</th><th>x&#770;<sub>t</sub> within 2 m</th><th>within 5 "
      "m</th><th>median error (m)</th></tr>";
  for (auto it = predictions.begin(); it != predictions.end(); ++it)
    h += "<tr><th class=\"row\">" + html_escape(it.key()) + "</th><td>" +
         number(100.0 * (*it)["share_within_2m"].get<double>(), 1) + " %</td><td>" +
         number(100.0 * (*it)["share_within_5m"].get<double>(), 1) + " %</td><td>" +
         number((*it)["median_m"].get<double>(), 2) + "</td></tr>";
  return h + "</table>";
}

// segmentation.json's evaluations (those with per-class IoU), one row each.
std::string segmentation_table(const json& segmentation) {
  std::vector<std::string> classes;
  for (auto it = segmentation.begin(); it != segmentation.end(); ++it)
    if (it->is_object() && it->contains("iou"))
      for (auto c = (*it)["iou"].begin(); c != (*it)["iou"].end(); ++c)
        if (std::find(classes.begin(), classes.end(), c.key()) == classes.end())
          classes.push_back(c.key());
  std::string h = "<table><tr><th>evaluation</th><th>mIoU</th><th>pixel accuracy</th>";
  for (const std::string& c : classes) h += "<th>IoU " + html_escape(c) + "</th>";
  h += "</tr>";
  for (auto it = segmentation.begin(); it != segmentation.end(); ++it) {
    if (!it->is_object() || !it->contains("iou")) continue;
    h += "<tr><th class=\"row\">" + html_escape(it.key()) + "</th><td>" +
         number(it->value("miou", 0.0)) + "</td><td>" + number(it->value("pixel_accuracy", 0.0)) +
         "</td>";
    for (const std::string& c : classes)
      h += "<td>" +
           ((*it)["iou"].contains(c) ? number((*it)["iou"][c].get<double>())
                                     : std::string("&ndash;")) +
           "</td>";
    h += "</tr>";
  }
  return h + "</table>";
}

std::string file_links(const std::vector<std::string>& files) {
  std::string h;
  for (const std::string& n : files)
    h += std::string(h.empty() ? "" : ", ") + "<a href=\"../" + html_escape(n) + "\">" +
         html_escape(n) + "</a>";
  return h;
}

// The files beside the report (metrics.json, the estimates CSVs, ...), not its pictures.
std::vector<std::string> files_in(const fs::path& results) {
  std::vector<std::string> names;
  for (const fs::directory_entry& e : fs::directory_iterator(results))
    if (e.is_regular_file() && e.path().extension() != ".png")
      names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<TimeSpan> fault_spans(const json& faults, const std::vector<double>& t_s) {
  std::vector<TimeSpan> out;
  for (const json& f : faults) {
    const int a = f["first_frame"].get<int>(), b = f["last_frame"].get<int>();
    if (a < 0 || a >= static_cast<int>(t_s.size())) continue;
    const double t1 =
        t_s[static_cast<std::size_t>(std::min<int>(b + 1, static_cast<int>(t_s.size()) - 1))];
    out.push_back({t_s[static_cast<std::size_t>(a)], std::max(t1, t_s[static_cast<std::size_t>(a)]),
                   f["type"].get<std::string>()});
  }
  return out;
}

std::string error_plot_caption(const ErrorAxis& axis, bool faults) {
  std::string c = "Error vs truth over time of every variant, first run (paper tracker: seed 1).";
  if (faults) c += " Shaded: the faults of truth/faults.yaml.";
  if (axis.clipped > 0)
    c += " The error axis ends at " + number(axis.y_max_m, 0) +
         " m so that the rest stays readable: " + std::to_string(axis.clipped) +
         " values above it (the largest " + number(axis.max_m, 1) +
         " m) are drawn as triangles on the top edge.";
  else
    c += " The error axis covers every value (the largest " + number(axis.max_m, 1) + " m).";
  return c;
}

}  // namespace

std::string report_html(const json& m, const std::vector<PageFigure>& figures,
                        const std::vector<std::string>& files) {
  const int runs = m["runs"].get<int>();
  const json faults = m.value("faults", json::array());
  std::string h =
      std::string(
          "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>ugvreg: ") +
      html_escape(m["scenario"].get<std::string>()) + "</title><style>" + kStyle +
      "</style></head><body>";
  h += "<h1>ugvreg run: " + html_escape(m["scenario"].get<std::string>()) + "</h1>";
  h += "<p>" + std::to_string(runs) +
       (runs == 1 ? " run (seed 1), " : " runs (" + seeds_up_to(runs) + "), ") +
       std::to_string(m["frames"].get<int>()) +
       " frames, semantics of the RANGE-SEMANTIC variants: " +
       html_escape(m["semantics"].get<std::string>()) + ". Files: " + file_links(files) + ".</p>";
  h += "<h2>Table I</h2>" + table_one_notes(m);
  h += "<h2>Online estimate (first run)</h2>" + tracking_table(m["variants"]);
  if (!faults.empty()) h += "<h2>Faults</h2>" + faults_table(m["variants"]);
  if (m.contains("independent_predictions"))
    h += "<h2>Independent predictions</h2><p class=\"note\">How often argmax S lands near the "
         "truth, before RANSAC and the "
         "filter (seed-independent).</p>" +
         predictions_table(m["independent_predictions"]);
  if (m.contains("segmentation"))
    h += "<h2>Segmentation</h2>" + segmentation_table(m["segmentation"]);
  h += "<h2>Figures</h2>";
  for (std::size_t n = 0; n < figures.size(); ++n) {
    const PageFigure& f = figures[n];
    const std::string number = std::to_string(n + 1);
    h += "<figure><img src=\"" + html_escape(f.file) + "\" width=\"" +
         std::to_string(f.size.width) + "\" height=\"" + std::to_string(f.size.height) +
         "\" alt=\"Figure " + number + "\"><figcaption>Figure " + number + ". " +
         html_escape(f.caption) + "</figcaption></figure>";
  }
  return h + "</body></html>\n";
}

void write_report(const ReportInputs& in, const fs::path& dir) {
  std::vector<ReportFigure> figures;
  const localizer::Dataset dataset = localizer::Dataset::open(in.dataset_dir);
  const cv::Mat truth_labels =
      cv::imread((in.dataset_dir / "truth/aerial/labels.png").string(), cv::IMREAD_GRAYSCALE);
  figures.push_back(
      {"The aerial map (the paper's Fig. 4): orthophoto, DEM (height of the top surface; NoData "
       "white) and the "
       "true labels of the UAV flight",
       aerial_overview_picture(dataset.aerial(), truth_labels)});
  figures.insert(figures.end(), in.figures.begin(), in.figures.end());
  const ErrorAxis axis = error_axis(in.errors);
  const json faults = in.metrics.value("faults", json::array());
  figures.push_back({error_plot_caption(axis, !faults.empty()),
                     error_plot(in.errors, in.t_s, axis, fault_spans(faults, in.t_s))});

  fs::create_directories(dir);
  std::vector<PageFigure> page;
  for (const ReportFigure& f : figures) {
    if (f.image.empty()) continue;
    char file[32];
    std::snprintf(file, sizeof file, "figure-%02zu.png", page.size() + 1);
    sim::write_image(dir / file, f.image);
    page.push_back({file, f.caption, f.image.size()});
  }
  sim::write_text(dir / "index.html", report_html(in.metrics, page, files_in(dir.parent_path())));
}

}  // namespace ugvreg
