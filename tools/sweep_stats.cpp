#include "sweep_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <stdexcept>

#include "evaluate.hpp"
#include "html.hpp"

namespace ugvreg {
using json = nlohmann::json;

namespace {

// The same arithmetic (and order) as `ugvreg run` always used: the figures stay bit-identical.
double mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}
double standard_error(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = mean(v);
  double s = 0.0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1)) /
         std::sqrt(static_cast<double>(v.size()));
}

bool online_variant(const std::string& name) {
  return name.size() < 5 || name.compare(name.size() - 5, 5, "-FULL") != 0;
}
bool first_fix_metric(const std::string& m) { return m == "first_fix_s" || m == "first_fix_frame"; }

json summary_json(const std::vector<double>& runs, std::size_t never) {
  const Summary s = summarize(runs);
  json out{{"mean", s.mean},          {"median", s.median}, {"p95", s.p95}, {"max", s.max},
           {"stderr", s.stderr_mean}, {"n", s.n},           {"runs", runs}};
  if (never > 0) out["never"] = never;  // first fix: runs without one (left out of the figures)
  return out;
}

}  // namespace

const std::vector<std::string>& run_metric_names() {
  static const std::vector<std::string> names{"mean_truth_m", "median_truth_m", "p95_truth_m",
                                              "max_truth_m",  "mean_gps_m",     "mean_heading_deg",
                                              "first_fix_s"};
  return names;
}

const std::vector<std::string>& online_metric_names() {
  static const std::vector<std::string> names{
      "mean_tracking_m",           "median_tracking_m", "p95_tracking_m", "max_tracking_m",
      "mean_heading_tracking_deg", "first_fix_frame",   "calibration_95", "frames_localizing",
      "frames_tracking",           "frames_lost"};
  return names;
}

Summary summarize(const std::vector<double>& values) {
  Summary s;
  s.n = values.size();
  if (values.empty()) return s;
  const ErrorStats e = error_stats(values);  // evaluate's quantiles
  s.mean = mean(values);
  s.median = e.median_m;
  s.p95 = e.p95_m;
  s.max = e.max_m;
  s.stderr_mean = standard_error(values);
  return s;
}

json merge_result(std::vector<json> shards, const json& segmentation) {
  if (shards.empty()) throw std::invalid_argument("merge_result: no shards");
  std::sort(shards.begin(), shards.end(),
            [](const json& a, const json& b) { return a.at("seeds").at(0) < b.at("seeds").at(0); });
  const json& head = shards.front();
  std::map<std::string, std::vector<json>> runs;  // variant → runs, in seed order
  std::vector<std::uint64_t> seeds;
  for (const json& s : shards) {
    if (s.at("result") != head.at("result"))
      throw std::invalid_argument("merge_result: shards of different results");
    for (const auto& [variant, list] : s.at("variants").items())
      for (const json& r : list) runs[variant].push_back(r);
    for (const json& k : s.at("seeds")) seeds.push_back(k.get<std::uint64_t>());
  }
  json out{{"scenario", head.at("scenario")},
           {"runs", seeds.size()},
           {"seeds", seeds},
           {"frames", head.at("frames")},
           {"semantics", head.at("semantics")},
           {"provenance", head.at("provenance")}};
  json variants = json::object();
  for (auto& [variant, list] : runs) {
    std::sort(list.begin(), list.end(),
              [](const json& a, const json& b) { return a.at("seed") < b.at("seed"); });
    std::vector<double> truth, gps;
    for (const json& r : list) {
      truth.push_back(r.at("mean_truth_m").get<double>());
      gps.push_back(r.at("mean_gps_m").get<double>());
    }
    json v{{"mean_truth_m", mean(truth)}, {"stderr_truth_m", standard_error(truth)},
           {"mean_gps_m", mean(gps)},     {"stderr_gps_m", standard_error(gps)},
           {"runs_truth_m", truth},       {"runs_gps_m", gps}};
    json stats = json::object();
    const auto add = [&](const std::string& metric, bool from_online) {
      std::vector<double> values;
      std::size_t never = 0;
      for (const json& r : list) {
        const json& src = from_online ? r.at("online") : r;
        const double x = src.at(metric).get<double>();
        if (first_fix_metric(metric) && x < 0)
          ++never;
        else
          values.push_back(x);
      }
      stats[metric] = summary_json(values, never);
    };
    for (const std::string& m : run_metric_names()) add(m, false);
    if (online_variant(variant) && list.front().contains("online")) {
      v["online"] = list.front().at("online");  // the first seed's, as `run` always reported
      for (const std::string& m : online_metric_names()) add(m, true);
    }
    v["stats"] = stats;
    variants[variant] = v;
  }
  out["variants"] = variants;
  if (!segmentation.is_null()) out["segmentation"] = segmentation;
  out["independent_predictions"] = head.at("independent_predictions");
  out["faults"] = head.at("faults");
  return out;
}

json compare_metrics(const json& older, const json& newer) {
  // One result (run's metrics.json) is compared as a sweep of one result named by its scenario.
  const auto results = [](const json& m) {
    return m.contains("results") ? m.at("results") : json{{m.at("scenario").get<std::string>(), m}};
  };
  const json a = results(older), b = results(newer);
  json out = json::object();
  for (const auto& [key, rb] : b.items()) {
    if (!a.contains(key)) continue;
    const json& ra = a.at(key);
    for (const auto& [variant, vb] : rb.at("variants").items()) {
      if (!ra.at("variants").contains(variant)) continue;
      const json& va = ra.at("variants").at(variant);
      if (!va.contains("stats") || !vb.contains("stats")) continue;
      for (const auto& [metric, sb] : vb.at("stats").items()) {
        if (!va.at("stats").contains(metric)) continue;
        const json& sa = va.at("stats").at(metric);
        if (sa.at("n").get<int>() == 0 || sb.at("n").get<int>() == 0) continue;
        const double d = sb.at("mean").get<double>() - sa.at("mean").get<double>();
        const double se = std::hypot(sa.at("stderr").get<double>(), sb.at("stderr").get<double>());
        out[key][variant][metric] = {{"older", sa.at("mean")},
                                     {"newer", sb.at("mean")},
                                     {"difference", d},
                                     {"stderr", se},
                                     {"z", se > 0 ? json(d / se) : json()}};
      }
    }
  }
  return out;
}

std::string sweep_page(const json& m, const json& comparison, const json& gate) {
  static const char* const kVariants[] = {
      "RANGE",      "RANGE-FULL",      "RANGE-SEMANTIC",      "RANGE-SEMANTIC-FULL",
      "RANGE-GRID", "RANGE-GRID-FULL", "RANGE-SEMANTIC-GRID", "RANGE-SEMANTIC-GRID-FULL"};
  std::string h = "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>ugvreg sweep " +
                  html_escape(m.value("sweep", "")) +
                  "</"
                  "title><style>body{font-family:sans-serif;margin:1em}table{border-collapse:"
                  "collapse}th{cursor:pointer;background:#eee}"
                  "td,th{border:1px solid #aaa;padding:3px "
                  "8px;text-align:right}td.l{text-align:left}small{color:#555}"
                  ".worse{background:#f6c6c6}.better{background:#c6f0c6}</style></head><body>";
  h += "<h1>Sweep " + html_escape(m.value("sweep", "")) + "</h1><p>ugvreg " +
       html_escape(m["provenance"].value("ugvreg_version", "")) + ", commit " +
       html_escape(m["provenance"].value("git_commit", "")) +
       ". Per cell: mean over runs of a run's mean error vs truth (m) &plusmn; standard error";
  if (!comparison.is_null())
    h += "; below it the difference to the earlier sweep &plusmn; its standard error (coloured "
         "beyond 3 standard errors)";
  h += ". A scenario's name links to its report. Click a column header to sort.</p><table "
       "id=\"t\"><thead><tr><th>scenario</th><th>grid point</th><th>runs</th>";
  for (const char* v : kVariants) h += std::string("<th>") + v + "</th>";
  if (!gate.is_null()) h += "<th>gate</th>";
  h += "</tr></thead><tbody>\n";
  for (const auto& [key, r] : m.at("results").items()) {
    h += "<tr><td class=\"l\"><a href=\"reports/" + html_escape(key) + "/index.html\">" +
         html_escape(r.at("scenario").get<std::string>()) + "</a></td><td class=\"l\">" +
         html_escape(r.value("label", "")) + "</td><td>" + std::to_string(r.at("runs").get<int>()) +
         "</td>";
    for (const char* v : kVariants) {
      if (!r.at("variants").contains(v)) {
        h += "<td></td>";
        continue;
      }
      const json& x = r.at("variants").at(v);
      char cell[160];
      std::snprintf(cell, sizeof cell, "%.3f <small>&plusmn; %.3f</small>",
                    x.at("mean_truth_m").get<double>(), x.at("stderr_truth_m").get<double>());
      std::string cls, extra;
      if (!comparison.is_null() && comparison.contains(key) && comparison[key].contains(v) &&
          comparison[key][v].contains("mean_truth_m")) {
        const json& c = comparison[key][v]["mean_truth_m"];
        const double d = c["difference"].get<double>(), se = c["stderr"].get<double>();
        char diff[96];
        std::snprintf(diff, sizeof diff, "<br><small>&Delta; %+.3f &plusmn; %.3f</small>", d, se);
        extra = diff;
        if (std::abs(d) > 3 * se && std::abs(d) > 1e-9)
          cls = d > 0 ? " class=\"worse\"" : " class=\"better\"";
      }
      h += "<td" + cls + " data-v=\"" + std::to_string(x.at("mean_truth_m").get<double>()) + "\">" +
           cell + extra + "</td>";
    }
    if (!gate.is_null()) {
      const json g = gate.contains(key) ? gate[key] : json();
      h += g.is_null() ? "<td></td>"
                       : std::string("<td class=\"l ") + (g["pass"].get<bool>() ? "" : "worse") +
                             "\">" + (g["pass"].get<bool>() ? "pass" : "FAIL") + " (" +
                             std::to_string(g["worse"].get<int>()) + " worse, " +
                             std::to_string(g["better"].get<int>()) + " better)</td>";
    }
    h += "</tr>\n";
  }
  h +=
      "</tbody></table><script>\n"
      "document.querySelectorAll('#t th').forEach(function(th,col){var "
      "up=true;th.onclick=function(){"
      "var b=document.querySelector('#t tbody'),rows=Array.prototype.slice.call(b.rows);"
      "rows.sort(function(x,y){var a=x.cells[col],c=y.cells[col];"
      "var "
      "p=parseFloat(a.dataset.v!==undefined?a.dataset.v:a.textContent),q=parseFloat(c.dataset.v!=="
      "undefined?c.dataset.v:c.textContent);"
      "var r=(isNaN(p)||isNaN(q))?a.textContent.localeCompare(c.textContent):p-q;return up?r:-r;});"
      "up=!up;rows.forEach(function(r){b.appendChild(r);});};});\n</script></body></html>\n";
  return h;
}

}  // namespace ugvreg
