#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>

#include "output.hpp"
#include "provenance.hpp"
#include "scenario_yaml.hpp"
#include "sweep.hpp"

namespace ugvreg {
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kSweepFormat = "ugvreg-sweep-1";
constexpr const char* kPlanFormat = "ugvreg-sweep-plan-1";
constexpr std::size_t kMaxSeeds = 1000, kMaxPoints = 10000, kMaxScenarios = 1000;

[[noreturn]] void fail(const fs::path& file, const std::string& key, const std::string& why) {
  throw ConfigError(file.string() + ": '" + key + "' " + why);
}

std::string emit(const YAML::Node& node) {
  YAML::Emitter y;
  y << node;
  return y.c_str();
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::uint64_t as_seed(const YAML::Node& n, const fs::path& file) {
  try {
    const long long v = n.as<long long>();
    if (v < 0) fail(file, "seeds", "must be non-negative integers");
    return static_cast<std::uint64_t>(v);
  } catch (const YAML::Exception&) {
    fail(file, "seeds", "must be a count or a list of integers");
  }
}

}  // namespace

std::string GridPoint::label() const {
  if (overrides.empty()) return "defaults";
  std::string out;
  for (const auto& [key, value] : overrides) {
    if (!out.empty()) out += ", ";
    std::string v = emit(value);
    for (char& c : v)
      if (c == '\n') c = ' ';
    out += key.substr(key.rfind('.') + 1) + "=" + v;
  }
  return out;
}

std::string stable_hash(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return out;
}

std::pair<std::string, YAML::Node> parse_override(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set '" + text +
                      "': must be KEY=VALUE, e.g. localizer.range_threshold_m=6");
  try {
    return {text.substr(0, eq), YAML::Load(text.substr(eq + 1))};
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set '" + text + "': the value is not YAML: " + e.what());
  }
}

YAML::Node apply_overrides(const YAML::Node& scenario, const fs::path& scenario_file,
                           const GridPoint& point) {
  YAML::Node out = YAML::Clone(scenario);
  if (out["scene"] && out["scene"].IsMap() && out["scene"]["file"] &&
      out["scene"]["file"].IsScalar()) {
    const fs::path scene = out["scene"]["file"].as<std::string>();
    if (scene.is_relative())
      out["scene"]["file"] =
          fs::absolute(scenario_file.parent_path() / scene).lexically_normal().string();
  }
  for (const auto& [key, value] : point.overrides) {
    // Walk the dotted path, making the mappings on the way; a scalar on the way is an error.
    std::vector<std::string> parts;
    std::size_t at = 0;
    while (true) {
      const std::size_t dot = key.find('.', at);
      parts.push_back(key.substr(at, dot - at));
      if (dot == std::string::npos) break;
      at = dot + 1;
    }
    std::vector<YAML::Node> chain{out};
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      if (parts[i].empty()) throw ConfigError("override '" + key + "': empty part in the key");
      YAML::Node next = chain.back()[parts[i]];
      if (next.IsDefined() && !next.IsNull() && !next.IsMap())
        throw ConfigError(scenario_file.string() + ": override '" + key + "': '" + parts[i] +
                          "' is not a mapping");
      if (!next.IsDefined() || next.IsNull()) {
        chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
        next = chain.back()[parts[i]];
      }
      chain.push_back(next);
    }
    if (parts.back().empty()) throw ConfigError("override '" + key + "': empty part in the key");
    chain.back()[parts.back()] = YAML::Clone(value);
  }
  return out;
}

Sweep load_sweep(const fs::path& file) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot be read");
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": malformed YAML: " + e.what());
  }
  if (!root.IsMap()) throw ConfigError(file.string() + ": a sweep file must be a YAML mapping");
  static const std::set<std::string> known{"format", "name",  "scenarios",       "overrides",
                                           "grid",   "seeds", "seeds_per_shard", "semantics"};
  for (const auto& kv : root)
    if (!known.count(kv.first.as<std::string>()))
      fail(file, kv.first.as<std::string>(), "is not a sweep key (docs/SWEEPS.md)");
  if (!root["format"] || root["format"].as<std::string>("") != kSweepFormat)
    fail(file, "format", std::string("must be '") + kSweepFormat + "'");
  Sweep s;
  s.name = root["name"] ? root["name"].as<std::string>("") : file.stem().string();
  if (s.name.empty()) fail(file, "name", "must be a non-empty string");
  const YAML::Node scenarios = root["scenarios"];
  if (!scenarios || !scenarios.IsSequence() || scenarios.size() == 0 ||
      scenarios.size() > kMaxScenarios)
    fail(file, "scenarios", "must be a non-empty list of scenario files");
  for (const YAML::Node& n : scenarios) {
    if (!n.IsScalar()) fail(file, "scenarios", "must list file names");
    const fs::path p = fs::absolute(file.parent_path() / n.as<std::string>()).lexically_normal();
    if (!fs::is_regular_file(p)) fail(file, "scenarios", "names a missing file: " + p.string());
    s.scenarios.push_back(p);
  }
  std::vector<std::pair<std::string, YAML::Node>> fixed;
  if (const YAML::Node o = root["overrides"]) {
    if (!o.IsMap()) fail(file, "overrides", "must map scenario keys to values");
    for (const auto& kv : o) fixed.emplace_back(kv.first.as<std::string>(), kv.second);
  }
  // The grid's Cartesian product, the first key varying slowest.
  std::vector<std::vector<std::pair<std::string, YAML::Node>>> points{{}};
  if (const YAML::Node g = root["grid"]) {
    if (!g.IsMap()) fail(file, "grid", "must map scenario keys to lists of values");
    for (const auto& kv : g) {
      const std::string key = kv.first.as<std::string>();
      if (!kv.second.IsSequence() || kv.second.size() == 0)
        fail(file, "grid." + key, "must be a non-empty list of values");
      std::vector<std::vector<std::pair<std::string, YAML::Node>>> next;
      for (const auto& p : points)
        for (const YAML::Node& v : kv.second) {
          next.push_back(p);
          next.back().emplace_back(key, v);
        }
      if (next.size() > kMaxPoints)
        fail(file, "grid", "has more than " + std::to_string(kMaxPoints) + " points");
      points = std::move(next);
    }
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    GridPoint p{"p" + std::to_string(i), fixed};
    p.overrides.insert(p.overrides.end(), points[i].begin(), points[i].end());
    s.points.push_back(std::move(p));
  }
  const YAML::Node seeds = root["seeds"];
  if (!seeds) fail(file, "seeds", "is required: a count K (seeds 1..K) or a list");
  if (seeds.IsScalar()) {
    const std::uint64_t k = as_seed(seeds, file);
    if (k < 1 || k > kMaxSeeds)
      fail(file, "seeds", "must be in [1, " + std::to_string(kMaxSeeds) + "]");
    for (std::uint64_t i = 1; i <= k; ++i) s.seeds.push_back(i);
  } else if (seeds.IsSequence()) {
    std::set<std::uint64_t> seen;
    for (const YAML::Node& n : seeds) {
      s.seeds.push_back(as_seed(n, file));
      if (!seen.insert(s.seeds.back()).second) fail(file, "seeds", "lists a seed twice");
    }
    if (s.seeds.empty() || s.seeds.size() > kMaxSeeds)
      fail(file, "seeds", "must list 1 to " + std::to_string(kMaxSeeds) + " seeds");
  } else {
    fail(file, "seeds", "must be a count or a list of integers");
  }
  if (const YAML::Node n = root["seeds_per_shard"]) {
    try {
      s.seeds_per_shard = n.as<int>();
    } catch (const YAML::Exception&) {
      fail(file, "seeds_per_shard", "must be an integer");
    }
    if (s.seeds_per_shard < 0)
      fail(file, "seeds_per_shard", "must be >= 0 (0: all seeds of a point in one shard)");
  }
  if (const YAML::Node n = root["semantics"]) {
    const std::optional<Semantics> semantics = parse_semantics(n.as<std::string>(""));
    if (!semantics) fail(file, "semantics", "must be learned or oracle");
    s.semantics = *semantics;
  }
  return s;
}

Plan write_plan(const Sweep& sweep, const fs::path& sweep_file, const fs::path& dir,
                const PlanOptions& o) {
  check_output(dir, "sweep", {sweep_file, o.models}, o.overwrite);
  // Everything is expanded and checked in memory first: a bad override writes nothing.
  json plan{{"format", kPlanFormat},
            {"sweep", sweep.name},
            {"sweep_file", fs::absolute(sweep_file).lexically_normal().string()},
            {"semantics", semantics_name(sweep.semantics)},
            {"seeds", sweep.seeds},
            {"seeds_per_shard", sweep.seeds_per_shard},
            {"models", o.models.empty() ? "" : fs::absolute(o.models).lexically_normal().string()},
            {"train_models", o.models.empty() && sweep.semantics == Semantics::kLearned},
            {"cache", o.cache.empty() ? "" : fs::absolute(o.cache).lexically_normal().string()}};
  json points = json::array(), shards = json::array(), datasets = json::array();
  for (const GridPoint& p : sweep.points) {
    json overrides = json::object();
    for (const auto& [key, value] : p.overrides) overrides[key] = emit(value);
    points.push_back({{"id", p.id}, {"label", p.label()}, {"overrides", overrides}});
  }
  std::vector<std::pair<fs::path, std::string>>
      files;  // materialized scenarios: plan-relative path, text
  std::set<std::string> names, dataset_ids;
  const std::size_t per_shard = sweep.seeds_per_shard == 0
                                    ? sweep.seeds.size()
                                    : static_cast<std::size_t>(sweep.seeds_per_shard);
  for (const fs::path& scenario_file : sweep.scenarios) {
    const Scenario base = load_scenario(scenario_file);  // checked before any override
    const std::string name = base.simulation.name;
    if (!names.insert(name).second)
      throw ConfigError(sweep_file.string() + ": two scenarios are named '" + name + "'");
    const YAML::Node root = YAML::LoadFile(scenario_file.string());
    for (const GridPoint& p : sweep.points) {
      const YAML::Node materialized = apply_overrides(root, scenario_file, p);
      const fs::path rel = fs::path("scenarios") / (name + "@" + p.id + ".yaml");
      const std::string text = "# " + scenario_file.string() + " with " + p.label() +
                               " (ugvreg sweep plan)\n" + emit(materialized) + "\n";
      // The dataset depends on everything but the localizer's section.
      YAML::Node sim_part = YAML::Clone(materialized);
      sim_part.remove("localizer");
      const std::string dataset = name + "-" + stable_hash(emit(sim_part)).substr(0, 10);
      if (dataset_ids.insert(dataset).second)
        datasets.push_back({{"id", dataset}, {"scenario_file", rel.string()}});
      files.emplace_back(rel, text);
      for (std::size_t first = 0; first < sweep.seeds.size(); first += per_shard) {
        const std::vector<std::uint64_t> seeds(
            sweep.seeds.begin() + static_cast<std::ptrdiff_t>(first),
            sweep.seeds.begin() +
                static_cast<std::ptrdiff_t>(std::min(sweep.seeds.size(), first + per_shard)));
        shards.push_back({{"index", shards.size()},
                          {"result", name + "@" + p.id},
                          {"scenario", name},
                          {"point", p.id},
                          {"scenario_file", rel.string()},
                          {"dataset", dataset},
                          {"seeds", seeds},
                          {"first", first == 0}});
      }
    }
  }
  plan["points"] = points;
  plan["datasets"] = datasets;
  plan["shards"] = shards;
  plan["provenance"] = provenance_json();
  // Same sweep as the plan already there: keep it and everything done in it.
  fs::create_directories(dir);
  const fs::path plan_file = dir / "plan.json";
  if (fs::exists(plan_file)) {
    json old;
    try {
      old = json::parse(read_text(plan_file));
    } catch (const json::exception&) {
    }
    json a = old, b = plan;
    a.erase("provenance");
    b.erase("provenance");
    if (a == b) return read_plan(dir);
    if (!o.overwrite)
      throw OutputError("--out '" + dir.string() +
                        "': holds the plan of another sweep (or other settings); pass --overwrite "
                        "to replace it and its results");
    // The new plan's prerequisites are prepared again (prepare skips the datasets that exist).
    for (const char* sub : {"shards", "aggregate", "scenarios", "segmentation", "prepared.json"})
      fs::remove_all(dir / sub);
  }
  fs::create_directories(dir / "scenarios");
  for (const auto& [rel, text] : files) {
    write_file_atomically(dir / rel, text);
    try {
      load_scenario(dir / rel);  // the overrides are checked by the scenario parser itself
    } catch (...) {
      for (const auto& f : files) fs::remove(dir / f.first);
      throw;
    }
  }
  write_file_atomically(dir / kManifestName,
                        json{{"command", "sweep"}, {"ugvreg_version", version()}}.dump(2) + "\n");
  write_file_atomically(plan_file, plan.dump(2) + "\n");
  return read_plan(dir);
}

Plan read_plan(const fs::path& dir) {
  const fs::path file = dir / "plan.json";
  if (!fs::is_regular_file(file))
    throw ConfigError(file.string() + ": not found (make it with `ugvreg sweep plan`)");
  Plan p;
  p.dir = dir;
  try {
    p.json = json::parse(read_text(file));
    if (p.json.value("format", "") != kPlanFormat)
      throw ConfigError(file.string() + ": not a plan of this ugvreg (format '" +
                        std::string(kPlanFormat) + "')");
    for (const json& s : p.json.at("shards")) {
      PlanShard shard;
      shard.index = s.at("index").get<int>();
      shard.result = s.at("result").get<std::string>();
      shard.scenario = s.at("scenario").get<std::string>();
      shard.point = s.at("point").get<std::string>();
      shard.scenario_file = s.at("scenario_file").get<std::string>();
      shard.dataset = s.at("dataset").get<std::string>();
      shard.seeds = s.at("seeds").get<std::vector<std::uint64_t>>();
      shard.first = s.at("first").get<bool>();
      p.shards.push_back(std::move(shard));
    }
    for (const json& d : p.json.at("datasets")) p.datasets.push_back(d.at("id").get<std::string>());
    const std::optional<Semantics> semantics =
        parse_semantics(p.json.at("semantics").get<std::string>());
    if (!semantics) throw ConfigError(file.string() + ": 'semantics' must be learned or oracle");
    p.semantics = *semantics;
    p.train_models = p.json.at("train_models").get<bool>();
    p.models = p.train_models ? fs::absolute(dir / "models")
                              : fs::path(p.json.at("models").get<std::string>());
    p.cache = p.json.at("cache").get<std::string>();
  } catch (const json::exception& e) {
    throw ConfigError(file.string() + ": malformed plan: " + e.what());
  }
  return p;
}

}  // namespace ugvreg
