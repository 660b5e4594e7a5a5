// Scenario files (tools/scenario_yaml.hpp, docs/SCENARIOS.md): every hostile input is a
// ConfigError "FILE: 'KEY' problem (line N)", before anything is simulated; the limits hold.
// Built with tools/scenario_yaml.cpp as an extra source:
//   ugvreg_add_test(test_scenario_yaml sim localizer yaml-cpp ugvreg_tools) +
//   tools/scenario_yaml.cpp
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <list>
#include <sstream>
#include <string>
#include <vector>

#include "scenario_yaml.hpp"
#include "temp_dir.hpp"
#include "ugvreg/field_count.hpp"

namespace fs = std::filesystem;

namespace {

const fs::path kSource = fs::path(UGVREG_SOURCE_DIR);

fs::path scratch() {
  static const fs::path dir = [] {
    const fs::path p =
        fs::temp_directory_path() / ("ugvreg_test_scenario_yaml_" + std::to_string(::getpid()));
    fs::remove_all(p);
    fs::create_directories(p);
    return p;
  }();
  static RemoveAtExit cleanup{dir};
  return dir;
}

fs::path write(const std::string& name, const std::string& text) {
  const fs::path file = scratch() / name;
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary | std::ios::trunc) << text;
  return file;
}

// The ConfigError's message ("" when load_scenario succeeds).
std::string error_of(const fs::path& file) {
  try {
    (void)ugvreg::load_scenario(file);
  } catch (const ugvreg::ConfigError& e) {
    return e.what();
  }
  return "";
}

const std::string kHead = "format: ugvreg-scenario-1\n";

// A small site with a scene folder of its own (the courtyard, 24 m), for scene.file cases.
fs::path courtyard() {
  static const fs::path dir = [] {
    const fs::path d = scratch() / "courtyard";
    fs::copy(kSource / "scenes" / "courtyard", d, fs::copy_options::recursive);
    return d;
  }();
  return dir;
}

}  // namespace

TEST_CASE("the bundled scenarios load") {
  int count = 0;
  for (const auto& e : fs::directory_iterator(kSource / "scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    INFO(e.path());
    CHECK(error_of(e.path()) == "");
    ++count;
  }
  CHECK(count >= 8);
}

TEST_CASE("hostile scenario files: the file, the key and the problem are named") {
  struct Case {
    std::string name, text, key, problem;
  };
  const std::vector<Case> cases{
      // Duplicate keys, at every level (yaml-cpp alone keeps the first silently).
      {"dup_top", kHead + "seed: 1\nseed: 2\n", "'seed'", "is given twice, on lines 2 and 3"},
      {"dup_section", kHead + "route: {speed_mps: 1}\nroute: {speed_mps: 2}\n", "'route'",
       "is given twice"},
      {"dup_in_section", kHead + "route: {speed_mps: 1, speed_mps: 2}\n", "'route.speed_mps'",
       "is given twice"},
      {"dup_nested", kHead + "route:\n  streets: {length_m: 20, seed: 3, seed: 4}\n",
       "'route.streets.seed'", "is given twice"},
      {"dup_localizer", kHead + "localizer:\n  num_particles: 10\n  num_particles: 20\n",
       "'localizer.num_particles'", "is given twice, on lines 3 and 4"},
      {"dup_dem", kHead + "aerial: {dem: {noise_sigma_m: 0, noise_sigma_m: 1}}\n",
       "'aerial.dem.noise_sigma_m'", "is given twice"},
      // Keys that are not strings, unknown keys.
      {"key_list", kHead + "[1, 2]: 3\n", "'(top level)'",
       "has a key that is not a plain string (line 2)"},
      {"key_null", kHead + "~: 3\n", "'(top level)'", "has a key that is not a plain string"},
      {"key_map_nested", kHead + "lidar:\n  ? [1]\n  : 2\n", "'lidar'",
       "has a key that is not a plain string"},
      {"unknown_top", kHead + "scnee: {}\n", "'scnee'", "is not a known key (line 2)"},
      {"unknown_nested", kHead + "aerial: {dem: {foo: 1}}\n", "'aerial.dem.foo'",
       "is not a known key"},
      {"merge_key", kHead + "<<: {seed: 1}\n", "'<<'", "is not a known key"},
      // Wrong types (the library text "operator[] call on a scalar", "bad conversion" is never
      // shown).
      {"section_scalar", kHead + "camera: 5\n", "'camera'", "must be a mapping, not '5' (line 2)"},
      {"section_list", kHead + "scene: [1, 2]\n", "'scene'", "must be a mapping, not a list"},
      {"nested_scalar", kHead + "scene: {generate: 5}\n", "'scene.generate'", "must be a mapping"},
      {"number_text", kHead + "route: {speed_mps: fast}\n", "'route.speed_mps'",
       "has the wrong type: must be a number, not 'fast'"},
      {"number_list", kHead + "camera: {hfov_deg: [90]}\n", "'camera.hfov_deg'",
       "must be a number, not a list"},
      {"number_nan", kHead + "route: {speed_mps: .nan}\n", "'route.speed_mps'", "is not finite"},
      {"integer_float", kHead + "scene: {generate: {num_vehicles: 2.5}}\n",
       "'scene.generate.num_vehicles'", "must be an integer in [0, 10000]"},
      {"integer_exponent", kHead + "scene: {generate: {num_arcades: 1e3}}\n",
       "'scene.generate.num_arcades'", "must be an integer in [0, 1000], not '1e3'"},
      {"bool_number", kHead + "camera: {enabled: 5}\n", "'camera.enabled'",
       "must be true or false, not '5'"},
      {"string_map", kHead + "name: {a: 1}\n", "'name'", "must be a string, not a mapping"},
      {"format_list", "format: [1]\n", "'format'", "must be a string, not a list"},
      {"season_list", kHead + "flight: {season: [1]}\n", "'flight.season'", "must be a string"},
      {"season_unknown", kHead + "mission: {season: monsoon}\n", "'mission.season'",
       "must be summer, autumn or winter"},
      {"method_unknown", kHead + "localizer: {method: magic}\n", "'localizer.method'",
       "must be range or range-semantic"},
      {"scene_file_list", kHead + "scene: {file: [1]}\n", "'scene.file'",
       "must be a string, not a list"},
      {"seed_negative", kHead + "seed: -1\n", "'seed'", "must be >= 0"},
      {"seed_too_big", kHead + "seed: 18446744073709551616\n", "'seed'",
       "must be an integer in [0, 2^64 - 1]"},
      {"texture_seed_negative", kHead + "flight: {texture_seed: -5}\n", "'flight.texture_seed'",
       "must be >= 0"},
      // Lists of the wrong length or content.
      {"gain_short", kHead + "flight: {colour_gain: [1, 2]}\n", "'flight.colour_gain'",
       "needs 3 values [r, g, b], not 2"},
      {"gain_map", kHead + "flight: {colour_gain: {a: 1}}\n", "'flight.colour_gain'",
       "must be [r, g, b], not a mapping"},
      {"region_text", kHead + "changes: {region_m: [0, 0, a, 1]}\n", "'changes.region_m[2]'",
       "must be a number, not 'a'"},
      {"region_empty", kHead + "changes: {region_m: [5, 0, 1, 1]}\n", "'changes.region_m'",
       "needs xmin < xmax"},
      {"remove_ids_map", kHead + "changes: {remove_ids: {a: 1}}\n", "'changes.remove_ids'",
       "must be a list of strings"},
      {"remove_ids_nested", kHead + "changes: {remove_ids: [[a]]}\n", "'changes.remove_ids[0]'",
       "must be a non-empty string"},
      {"waypoints_map", kHead + "route: {waypoints_m: {a: 1}}\n", "'route.waypoints_m'",
       "must be a list of [x, y], not a mapping"},
      {"waypoints_scalars", kHead + "route: {waypoints_m: [1, 2]}\n", "'route.waypoints_m[0]'",
       "must be [x, y], not '1'"},
      {"waypoint_three", kHead + "route: {waypoints_m: [[1, 2, 3], [4, 5]]}\n",
       "'route.waypoints_m[0]'", "must be [x, y]"},
      {"waypoint_one", kHead + "route: {waypoints_m: [[10, 10], [20]]}\n", "'route.waypoints_m[1]'",
       "must be [x, y]"},
      {"waypoint_text", kHead + "route: {waypoints_m: [[a, b], [1, 2]]}\n",
       "'route.waypoints_m[0][0]'", "must be a number, not 'a'"},
      {"waypoint_alias_loop", kHead + "route: {waypoints_m: &a [*a, *a]}\n",
       "'route.waypoints_m[0]", "must be"},
      {"waypoints_single", kHead + "route: {waypoints_m: [[1, 2]]}\n", "'route.waypoints_m'",
       "needs at least 2 waypoints"},
      {"waypoints_and_streets",
       kHead + "route: {waypoints_m: [[1, 2], [3, 4]], streets: {length_m: 5}}\n",
       "'route.streets'", "cannot be combined with 'waypoints_m'"},
      {"file_and_generate", kHead + "scene: {file: courtyard/scene.yaml, generate: {size_m: 60}}\n",
       "'scene.generate'", "cannot be combined with 'file'"},
      // Required and constrained values.
      {"format_missing", "seed: 1\n", "'format'", "must be 'ugvreg-scenario-1'"},
      {"format_wrong", "format: something-else\n", "'format'", "must be 'ugvreg-scenario-1'"},
      {"scene_file_missing", kHead + "scene: {file: nowhere/scene.yaml}\n", "'scene.file'",
       "names a missing file"},
      {"scene_file_folder", kHead + "scene: {file: courtyard}\n", "'scene.file'", "not a file"},
      {"hfov", kHead + "camera: {hfov_deg: 180}\n", "'camera.hfov_deg'", "must be in (10, 170)"},
      {"name_control", kHead + "name: \"a\\u0001b\"\n", "'name'", "contains a control character"},
      {"name_long", kHead + "name: " + std::string(300, 'x') + "\n", "'name'",
       "is longer than 256 bytes"},
      // The limits (docs/SCENARIOS.md "Limits").
      {"route_1e9", kHead + "route: {streets: {length_m: 1e9}}\n", "'route.streets.length_m'",
       "must be in (0, 50000] m"},
      {"route_2_32", kHead + "route: {streets: {length_m: 4294967296}}\n",
       "'route.streets.length_m'", "must be in (0, 50000] m"},
      {"route_polyline",
       kHead +
           "scene: {generate: {size_m: 5000}}\naerial: {resolution_m: 1}\nroute: {waypoints_m: [" +
           [] {
             std::string w;  // 12 legs across a 5 km site: 60 km
             for (int i = 0; i < 13; ++i)
               w += std::string(i ? ", " : "") + "[" + (i % 2 ? "4999" : "1") + ", " +
                    std::to_string(100 * i) + "]";
             return w;
           }() +
           "]}\n",
       "route.waypoints_m: the route is", "more than the limit of 50000 m"},
      {"frames_speed", kHead + "route: {streets: {length_m: 20}, speed_mps: 0.0001}\n",
       "frames: the route gives 200001 frames", "more than the limit of 100000"},
      {"frames_period", kHead + "frames: {period_s: 1e-9}\n", "frames.period_s",
       "must be in [0.05, 60]"},
      {"site_size", kHead + "scene: {generate: {size_m: 1000000}}\n", "'scene.generate.size_m'",
       "must be in [20, 5000]"},
      {"map_pixels", kHead + "scene: {generate: {size_m: 4000}}\naerial: {resolution_m: 0.05}\n",
       "aerial.resolution_m", "80000 px a side, more than the limit of 16384"},
      {"waypoint_outside",
       kHead + "scene: {generate: {size_m: 60}}\nroute: {waypoints_m: [[10, 10], [500, 10]]}\n",
       "route.waypoints_m[1] (500, 10)", "lies outside the site [0, 60] x [0, 60]"},
      {"camera_width", kHead + "camera: {width_px: 100000}\n", "'camera.width_px'",
       "must be an integer in [16, 8192], not '100000'"},
      {"camera_height", kHead + "camera: {height_px: 4294967296}\n", "'camera.height_px'",
       "must be an integer in [16, 8192]"},
      {"camera_negative", kHead + "camera: {height_px: -5}\n", "'camera.height_px'",
       "must be an integer in [16, 8192]"},
      {"lidar_range", kHead + "lidar: {max_range_m: 1000}\n", "'lidar.max_range_m'", "<= 130"},
      {"lidar_noise", kHead + "lidar: {range_noise_sigma_m: 5}\n", "lidar.range_noise_sigma_m",
       "must be in [0, 1]"},
      {"lidar_rotation", kHead + "lidar: {rotation_hz: 50}\n", "lidar",
       "rotation_hz must be in [5, 20]"},
      {"vehicles", kHead + "scene: {generate: {num_vehicles: 100000}}\n",
       "'scene.generate.num_vehicles'", "must be an integer in [0, 10000]"},
      {"containers", kHead + "scene: {generate: {num_containers: 4294967296}}\n",
       "'scene.generate.num_containers'", "[0, 10000]"},
      {"arcades", kHead + "scene: {generate: {num_arcades: 5000}}\n",
       "'scene.generate.num_arcades'", "[0, 1000]"},
      {"move", kHead + "changes: {move: 2000000000}\n", "'changes.move'",
       "must be an integer in [0, 65534]"},
      {"remove", kHead + "changes: {remove: -1}\n", "'changes.remove'",
       "must be an integer in [0, 65534]"},
      {"add", kHead + "changes: {add: 1000000}\n", "'changes.add'",
       "must be an integer in [0, 10000]"},
      {"particles", kHead + "localizer: {num_particles: 1000000000}\n", "'localizer.num_particles'",
       "must be an integer in [1, 1000000]"},
      {"particles_2_32", kHead + "localizer: {num_particles: 4294967296}\n",
       "'localizer.num_particles'", "not '4294967296'"},
      {"particles_zero", kHead + "localizer: {num_particles: 0}\n", "'localizer.num_particles'",
       "[1, 1000000]"},
      {"ransac", kHead + "localizer: {ransac_iterations: 2000000000}\n",
       "'localizer.ransac_iterations'", "[1, 1000000]"},
      {"ransac_inliers", kHead + "localizer: {ransac_min_inliers: 1}\n",
       "'localizer.ransac_min_inliers'", "[2, 100000]"},
      {"prior_frames", kHead + "localizer: {min_frames_for_prior: 2000000000}\n",
       "'localizer.min_frames_for_prior'", "[2, 100000]"},
      {"lines", kHead + "localizer: {num_lines: 1000}\n", "'localizer.num_lines'",
       "must be an integer in [1, 64]"},
      {"descriptor_range", kHead + "localizer: {max_range_m: -1}\n", "localizer: descriptor",
       "max_range_m must be > 0"},
      // N / v is chosen by name; 0 is no longer a weight that means it.
      {"weight_zero", kHead + "localizer: {semantic_weight: 0}\n", "localizer: score",
       "semantic_weighting: paper"},
      {"weighting_unknown", kHead + "localizer: {semantic_weighting: nv}\n",
       "'localizer.semantic_weighting'", "must be fixed or paper"},
      {"quantum_threshold", kHead + "localizer: {range_quantum_m: 0.01}\n",
       "localizer:", "must round to 1..255 units of range_quantum_m"},
      {"dem_ground_key", kHead + "localizer: {dem_ground: {edge_band: 2}}\n",
       "'localizer.dem_ground.edge_band'", "is not a known key"},
      {"dem_ground_value", kHead + "localizer: {dem_ground: {edge_band_px: -1}}\n",
       "localizer: dem_ground", "edge_band_px must be in [0, 1000]"},
      {"scan_obstacles_value", kHead + "localizer: {scan_obstacles: {cell_m: 0}}\n",
       "localizer: scan_obstacles", "cell_m must be > 0"},
      {"grid_value", kHead + "localizer: {grid: {window_m: 1}}\n",
       "localizer:", "grid.window_m must exceed grid.cluster_radius_m"},
      {"relocalize", kHead + "localizer: {relocalize_sigmas: 0}\n",
       "localizer:", "relocalize_sigmas must be > 0"},
      // Malformed YAML.
      {"syntax", kHead + "scene: {generate: {seed: [1\n", "malformed YAML",
       "yaml-cpp: error at line"},
      {"deep", kHead + "name: " + std::string(100000, '['), "malformed YAML", "nested too deeply"},
      {"empty", "", "a scenario must be a YAML mapping", ""},
      {"list", "- 1\n- 2\n", "a scenario must be a YAML mapping", ""},
  };
  (void)courtyard();
  for (const Case& c : cases) {
    INFO(c.name);
    const fs::path file = write(c.name + ".yaml", c.text);
    const std::string what = error_of(file);
    CHECK_THAT(what, Catch::StartsWith(file.string() + ": ") && Catch::Contains(c.key) &&
                         Catch::Contains(c.problem));
    CHECK_THAT(what, !Catch::Contains("operator[]") && !Catch::Contains("bad conversion") &&
                         !Catch::Contains("bad_alloc"));
  }
}

TEST_CASE("a scenario file that is too large, a folder or missing is refused before it is parsed") {
  const fs::path big = write("big.yaml", kHead);
  fs::resize_file(big, (4u << 20) + 1);  // sparse: nothing is read
  CHECK_THAT(error_of(big), Catch::StartsWith(big.string() + ": ") &&
                                Catch::Contains("more than the limit of 4 MiB"));
  const fs::path folder = scratch() / "folder.yaml";
  fs::create_directories(folder);
  CHECK_THAT(error_of(folder),
             Catch::StartsWith(folder.string() + ": ") && Catch::Contains("not a regular file"));
  CHECK_THAT(error_of(scratch() / "nowhere.yaml"), Catch::Contains("nowhere.yaml: file not found"));
}

TEST_CASE("scene files: waypoints outside their bounds and broken scene.yaml name both files") {
  (void)courtyard();
  const std::string scene = "scene: {file: courtyard/scene.yaml}\n";
  CHECK(error_of(write("inside.yaml",
                       kHead + scene + "route: {waypoints_m: [[3, 3.5], [20, 3.5]]}\n")) == "");
  const fs::path outside =
      write("outside.yaml", kHead + scene + "route: {waypoints_m: [[3, 3.5], [30, 3.5]]}\n");
  CHECK_THAT(error_of(outside),
             Catch::StartsWith(
                 outside.string() +
                 ": route.waypoints_m[1] (30, 3.5) lies outside the site [0, 24] x [0, 24]") &&
                 Catch::Contains("bounds_m of " + (courtyard() / "scene.yaml").string()));
  // A broken scene.yaml is reported when the scenario is loaded, under 'scene.file'.
  const fs::path broken_dir = scratch() / "broken";
  fs::copy(courtyard(), broken_dir, fs::copy_options::recursive);
  std::ofstream(broken_dir / "scene.yaml", std::ios::app) << "format: again\n";
  const fs::path broken = write(
      "broken.yaml",
      kHead + "scene: {file: broken/scene.yaml}\nroute: {waypoints_m: [[3, 3.5], [20, 3.5]]}\n");
  CHECK_THAT(error_of(broken), Catch::StartsWith(broken.string() + ": 'scene.file': " +
                                                 (broken_dir / "scene.yaml").string()) &&
                                   Catch::Contains("'format': duplicate key"));
}

TEST_CASE("values at the limits load, and a name with YAML syntax is kept exactly") {
  const fs::path file =
      write("limits.yaml",
            kHead +
                "name: \"site A: run #1 'x' \\\"y\\\"\\nline two\"\n"
                "scene: {generate: {size_m: 5000, num_vehicles: 10000, num_containers: 10000, "
                "num_arcades: 1000}}\n"
                "route: {streets: {length_m: 50000}, speed_mps: 10}\n"
                "frames: {period_s: 0.05}\n"
                "aerial: {resolution_m: 0.31}\n"
                "camera: {width_px: 8192, height_px: 16}\n"
                "lidar: {max_range_m: 130, range_noise_sigma_m: 1}\n"
                "changes: {move: 65534, remove: 0, add: 10000}\n"
                "localizer: {num_particles: 1000000, ransac_iterations: 1000000, "
                "ransac_min_inliers: 100000, min_frames_for_prior: 100000, num_lines: 64}\n");
  std::string what = error_of(file);
  // 50 km at 10 m/s every 0.05 s is 100001 frames: one too many.
  CHECK_THAT(what, Catch::Contains("100001 frames"));
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  std::string fixed = text.str();
  fixed.replace(fixed.find("period_s: 0.05"), 14, "period_s: 0.06");
  write("limits.yaml", fixed);
  REQUIRE(error_of(file) == "");
  const ugvreg::Scenario s = ugvreg::load_scenario(file);
  CHECK(s.simulation.name == "site A: run #1 'x' \"y\"\nline two");
  CHECK(s.simulation.robot.camera.width_px == 8192);
  CHECK(s.localizer.particle_filter.num_particles == 1000000);
  CHECK(s.simulation.changes.move_count == 65534);
  CHECK(s.simulation.planned_frames() <= 100000);
}

TEST_CASE("every localizer setting can be set from a scenario file") {
  // A new field in one of these configs fails here until parse_localizer reads it (and
  // docs/SCENARIOS.md lists it); LocalizerConfig's own fields are counted by hand below.
  static_assert(ugvreg::field_count<localizer::DescriptorConfig>() == 3);
  static_assert(ugvreg::field_count<localizer::ScoreConfig>() == 5);  // use_semantics: `method`
  static_assert(ugvreg::field_count<localizer::CanopyConfig>() == 2);
  static_assert(ugvreg::field_count<localizer::DemGroundConfig>() == 4);
  static_assert(ugvreg::field_count<localizer::ScanObstacleConfig>() == 4);
  static_assert(ugvreg::field_count<localizer::RansacConfig>() == 6);
  static_assert(ugvreg::field_count<localizer::ParticleFilterConfig>() == 3);
  static_assert(ugvreg::field_count<localizer::GridTrackerConfig>() == 23);
  const fs::path file = write(
      "all_settings.yaml",
      kHead +
          "localizer:\n"
          "  method: range\n"
          "  num_lines: 48\n"
          "  max_range_m: 30\n"
          "  range_quantum_m: 0.25\n"
          "  range_threshold_m: 3\n"
          "  semantic_weighting: paper\n"
          "  semantic_weight: 2\n"
          "  passed_threshold_m: 1.5\n"
          "  surface_gating: false\n"
          "  crown_base_m: 3\n"
          "  lidar_max_elevation_deg: 12\n"
          "  label_halo_px: 2\n"
          "  dem_ground: {edge_step_m: 0.6, grow_step_m: 0.3, min_region_px: 20, edge_band_px: 2}\n"
          "  scan_obstacles: {cell_m: 0.2, step_m: 0.3, max_range_m: 35, min_range_m: 1.5}\n"
          "  num_particles: 500\n"
          "  lambda_px: 10\n"
          "  prior_sigma_scale: 2\n"
          "  ransac_iterations: 100\n"
          "  ransac_inlier_threshold_m: 5\n"
          "  ransac_with_scale: true\n"
          "  ransac_min_inliers: 4\n"
          "  ransac_min_sample_separation_m: 4\n"
          "  ransac_residual_floor_m: 2\n"
          "  min_frames_for_prior: 5\n"
          "  relocalize_sigmas: 3\n"
          "  grid: {cell_px: 2, num_headings: 36, score_beta_range: 0.3, score_beta_semantic: "
          "0.7,\n"
          "         score_cap: 9, heading_sigma_deg: 12, heading_floor: 0.2, motion_sigma_m: 0.4,\n"
          "         motion_sigma_per_m: 0.2, heading_drift_deg_per_sqrt_m: 0.4, uniform_mix: "
          "0.001,\n"
          "         widen_mix: 0.6, max_speed_mps: 6, max_yaw_rate_dps: 80, cluster_radius_m: 6,\n"
          "         tracking_mass: 0.8, max_tracking_sigma_m: 4, lost_score_gap: 0.3,\n"
          "         confirm_frames: 4, reacquire_mass: 0.9, jump_m: 9, window_m: 31,\n"
          "         window_mass: 0.98}\n");
  REQUIRE(error_of(file) == "");
  const localizer::LocalizerConfig l = ugvreg::load_scenario(file).localizer;
  CHECK(l.method == localizer::Method::kRange);
  CHECK(l.descriptor.num_lines == 48);
  CHECK(l.descriptor.max_range_m == 30);
  CHECK(l.descriptor.range_quantum_m == 0.25);
  CHECK(l.score.range_threshold_m == 3);
  CHECK(l.score.semantic_weighting == localizer::SemanticWeighting::kPaper);
  CHECK(l.score.semantic_weight == 2);
  CHECK(l.score.passed_threshold_m == 1.5);
  CHECK(!l.surface_gating);
  CHECK(l.canopy.crown_base_m == 3);
  CHECK(l.canopy.lidar_max_elevation_deg == 12);
  CHECK(l.label_halo_px == 2);
  CHECK(l.dem_ground.edge_step_m == 0.6);
  CHECK(l.dem_ground.grow_step_m == 0.3);
  CHECK(l.dem_ground.min_region_px == 20);
  CHECK(l.dem_ground.edge_band_px == 2);
  CHECK(l.scan_obstacles.cell_m == 0.2);
  CHECK(l.scan_obstacles.step_m == 0.3);
  CHECK(l.scan_obstacles.max_range_m == 35);
  CHECK(l.scan_obstacles.min_range_m == 1.5);
  CHECK(l.particle_filter.num_particles == 500);
  CHECK(l.particle_filter.lambda_px == 10);
  CHECK(l.particle_filter.prior_sigma_scale == 2);
  CHECK(l.ransac.iterations == 100);
  CHECK(l.ransac.inlier_threshold_m == 5);
  CHECK(l.ransac.with_scale);
  CHECK(l.ransac.min_inliers == 4);
  CHECK(l.ransac.min_sample_separation_m == 4);
  CHECK(l.ransac.residual_floor_m == 2);
  CHECK(l.min_frames_for_prior == 5);
  CHECK(l.relocalize_sigmas == 3);
  const localizer::GridTrackerConfig& g = l.grid;
  CHECK(g.cell_px == 2);
  CHECK(g.num_headings == 36);
  CHECK(g.score_beta_range == 0.3);
  CHECK(g.score_beta_semantic == 0.7);
  CHECK(g.score_cap == 9);
  CHECK(g.heading_sigma_deg == 12);
  CHECK(g.heading_floor == 0.2);
  CHECK(g.motion_sigma_m == 0.4);
  CHECK(g.motion_sigma_per_m == 0.2);
  CHECK(g.heading_drift_deg_per_sqrt_m == 0.4);
  CHECK(g.uniform_mix == 0.001);
  CHECK(g.widen_mix == 0.6);
  CHECK(g.max_speed_mps == 6);
  CHECK(g.max_yaw_rate_dps == 80);
  CHECK(g.cluster_radius_m == 6);
  CHECK(g.tracking_mass == 0.8);
  CHECK(g.max_tracking_sigma_m == 4);
  CHECK(g.lost_score_gap == 0.3);
  CHECK(g.confirm_frames == 4);
  CHECK(g.reacquire_mass == 0.9);
  CHECK(g.jump_m == 9);
  CHECK(g.window_m == 31);
  CHECK(g.window_mass == 0.98);
}

// ---- faults (docs/SCENARIOS.md "Faults")
// ---------------------------------------------------------

namespace {

// A 60 m site with a 30 m route: 20 s at 1.5 m/s, frames every second (0 .. 20).
const std::string kFaultSite =
    kHead + "scene: {generate: {size_m: 60}}\nroute: {waypoints_m: [[10, 10], [40, 10]]}\n";

}  // namespace

TEST_CASE("faults: each type's keys load") {
  const fs::path file =
      write("faults_all.yaml",
            kFaultSite +
                "faults:\n"
                "  - {type: kidnap, t_s: 12, waypoints_m: [[10, 30], [50, 30], [50, 50]]}\n"
                "  - {type: slam_reset, t_s: 5}\n"
                "  - {type: slam_jump, t_s: 7.5, step_m: 2, direction_deg: 90, yaw_deg: -4}\n"
                "  - {type: lidar_blackout, t_s: 2, duration_s: 3}\n"
                "  - {type: camera_blackout, t_s: 3, duration_s: 1.5}\n"
                "  - type: lidar_occlusion\n"
                "    t_s: 6\n"
                "    duration_s: 4\n"
                "    centre_deg: -90\n"
                "    width_deg: 45\n"
                "    distance_m: 2.5\n"
                "  - {type: slam_jump, t_s: 9, yaw_deg: 3}\n");
  REQUIRE(error_of(file) == "");
  const std::vector<sim::Fault> f = ugvreg::load_scenario(file).simulation.faults;
  REQUIRE(f.size() == 7);
  CHECK(f[0].type == sim::FaultType::kKidnap);
  CHECK(f[0].t_s == 12.0);
  REQUIRE(f[0].waypoints_m.size() == 3);
  CHECK(f[0].waypoints_m[2] == Eigen::Vector2d(50, 50));
  CHECK(f[1].type == sim::FaultType::kSlamReset);
  CHECK(f[1].t_s == 5.0);
  CHECK(f[2].type == sim::FaultType::kSlamJump);
  CHECK(f[2].step_m == 2.0);
  CHECK(f[2].direction_deg == 90.0);
  CHECK(f[2].yaw_deg == -4.0);
  CHECK(f[3].type == sim::FaultType::kLidarBlackout);
  CHECK(f[3].duration_s == 3.0);
  CHECK(f[4].type == sim::FaultType::kCameraBlackout);
  CHECK(f[4].duration_s == 1.5);
  CHECK(f[5].type == sim::FaultType::kLidarOcclusion);
  CHECK(f[5].centre_deg == -90.0);
  CHECK(f[5].width_deg == 45.0);
  CHECK(f[5].distance_m == 2.5);
  CHECK(f[5].height_m == 3.5);  // the default
  CHECK(f[6].step_m == 0.0);
  CHECK(f[6].yaw_deg == 3.0);
  // The kidnap lengthens the mission: 12 s, then 60 m at 1.5 m/s (corners rounded: a little less).
  const ugvreg::Scenario s = ugvreg::load_scenario(file);
  CHECK(s.simulation.planned_duration_s() == Approx(52.0));
  CHECK(s.simulation.planned_frames() == 53);
  // No faults, an empty list, an empty value: none.
  CHECK(ugvreg::load_scenario(write("faults_none.yaml", kFaultSite + "faults: []\n"))
            .simulation.faults.empty());
  CHECK(ugvreg::load_scenario(write("faults_null.yaml", kFaultSite + "faults:\n"))
            .simulation.faults.empty());
}

TEST_CASE("hostile faults: the file, the key and the problem are named") {
  struct Case {
    std::string name, faults, key, problem;
  };
  const std::vector<Case> cases{
      // Structure.
      {"not_list", "faults: {type: kidnap}\n", "'faults'",
       "has the wrong type: must be a list of faults, not a mapping (line 4)"},
      {"entry_scalar", "faults: [5]\n", "'faults[0]'", "must be a mapping, not '5' (line 4)"},
      {"entry_list", "faults: [[1]]\n", "'faults[0]'", "must be a mapping, not a list"},
      {"no_type", "faults:\n  - {t_s: 3}\n", "'faults[0].type'", "is required (line 5)"},
      {"type_unknown", "faults:\n  - {type: teleport, t_s: 3}\n", "'faults[0].type'",
       "must be one of kidnap, slam_reset, slam_jump, lidar_blackout, camera_blackout, "
       "lidar_occlusion, not 'teleport' (line 5)"},
      {"type_list", "faults:\n  - {type: [kidnap], t_s: 3}\n", "'faults[0].type'",
       "has the wrong type: must be a string, not a list"},
      {"no_t", "faults:\n  - {type: slam_reset}\n", "'faults[0].t_s'", "is required (line 5)"},
      {"t_text", "faults:\n  - {type: slam_reset, t_s: soon}\n", "'faults[0].t_s'",
       "has the wrong type: must be a number, not 'soon' (line 5)"},
      {"t_negative", "faults:\n  - {type: slam_reset, t_s: -2}\n", "'faults[0].t_s'",
       "must be a time >= 0 s (line 5)"},
      {"unknown_key", "faults:\n  - {type: slam_reset, t_s: 3, duration_s: 2}\n",
       "'faults[0].duration_s'",
       "is not a known key of a slam_reset fault (its keys: type, t_s) (line 5)"},
      {"unknown_key_kidnap",
       "faults:\n  - {type: kidnap, t_s: 3, waypoints_m: [[1, 1], [2, 2]], heading_deg: 4}\n",
       "'faults[0].heading_deg'",
       "is not a known key of a kidnap fault (its keys: type, t_s, waypoints_m)"},
      {"duplicate", "faults:\n  - {type: slam_reset, t_s: 3, t_s: 4}\n", "'faults[0].t_s'",
       "is given twice"},
      {"duplicate_type", "faults:\n  - type: slam_reset\n    type: kidnap\n    t_s: 3\n",
       "'faults[0].type'", "is given twice, on lines 5 and 6"},
      {"second_entry",
       "faults:\n  - {type: slam_reset, t_s: 3}\n  - {type: slam_jump, t_s: 4, stp_m: 2}\n",
       "'faults[1].stp_m'",
       "is not a known key of a slam_jump fault (its keys: type, t_s, step_m, direction_deg, "
       "yaw_deg) (line 6)"},
      // Values.
      {"no_duration", "faults:\n  - {type: lidar_blackout, t_s: 3}\n", "'faults[0].duration_s'",
       "is required"},
      {"duration_negative", "faults:\n  - {type: camera_blackout, t_s: 3, duration_s: -1}\n",
       "'faults[0].duration_s'", "must be > 0 s (line 5)"},
      {"duration_zero", "faults:\n  - {type: lidar_blackout, t_s: 3, duration_s: 0}\n",
       "'faults[0].duration_s'", "must be > 0 s"},
      {"duration_nan", "faults:\n  - {type: lidar_blackout, t_s: 3, duration_s: .nan}\n",
       "'faults[0].duration_s'", "is not finite"},
      {"occlusion_missing",
       "faults:\n  - {type: lidar_occlusion, t_s: 3, duration_s: 2, width_deg: 30, distance_m: "
       "3}\n",
       "'faults[0].centre_deg'", "is required"},
      {"occlusion_wide",
       "faults:\n  - {type: lidar_occlusion, t_s: 3, duration_s: 2, centre_deg: 90, width_deg: "
       "200, distance_m: 3}\n",
       "'faults[0].width_deg'", "must be in (0, 170] degrees"},
      {"occlusion_near",
       "faults:\n  - {type: lidar_occlusion, t_s: 3, duration_s: 2, centre_deg: 90, width_deg: 20, "
       "distance_m: 0.1}\n",
       "'faults[0].distance_m'", "must be in [0.5, 50] m"},
      {"occlusion_tall",
       "faults:\n  - {type: lidar_occlusion, t_s: 3, duration_s: 2, centre_deg: 90, width_deg: 20, "
       "distance_m: 3, height_m: 0}\n",
       "'faults[0].height_m'", "must be in (0, 10] m"},
      {"jump_nothing", "faults:\n  - {type: slam_jump, t_s: 3, direction_deg: 90}\n",
       "'faults[0].step_m'", "and yaw_deg are both 0: a slam_jump needs a step or a turn"},
      {"jump_far", "faults:\n  - {type: slam_jump, t_s: 3, step_m: 5000}\n", "'faults[0].step_m'",
       "must be in [0, 1000] m"},
      {"jump_turn", "faults:\n  - {type: slam_jump, t_s: 3, yaw_deg: 270}\n", "'faults[0].yaw_deg'",
       "must be in [-180, 180] degrees"},
      {"kidnap_no_route", "faults:\n  - {type: kidnap, t_s: 3}\n", "'faults[0].waypoints_m'",
       "is required"},
      {"kidnap_one_point", "faults:\n  - {type: kidnap, t_s: 3, waypoints_m: [[5, 5]]}\n",
       "'faults[0].waypoints_m'", "needs at least 2 waypoints"},
      {"kidnap_point_text", "faults:\n  - {type: kidnap, t_s: 3, waypoints_m: [[5, 5], [x, 5]]}\n",
       "'faults[0].waypoints_m[1][0]'", "must be a number, not 'x'"},
      {"kidnap_same_points", "faults:\n  - {type: kidnap, t_s: 3, waypoints_m: [[5, 5], [5, 5]]}\n",
       "faults[0].waypoints_m", "a route needs at least two distinct waypoints"},
      {"kidnap_outside", "faults:\n  - {type: kidnap, t_s: 3, waypoints_m: [[5, 5], [500, 10]]}\n",
       "faults[0].waypoints_m[1] (500, 10)", "lies outside the site [0, 60] x [0, 60]"},
      {"too_many",
       "faults: [" +
           [] {
             std::string list;
             for (int i = 0; i < 1001; ++i)
               list += std::string(i ? ", " : "") + "{type: slam_reset, t_s: 1}";
             return list;
           }() +
           "]\n",
       "'faults'", "has 1001 entries, more than the limit of 1000"},
      // The time line (the route lasts 20 s; frames at 0, 1, .., 20 s).
      {"after_end", "faults:\n  - {type: lidar_blackout, t_s: 19, duration_s: 2}\n",
       "faults[0].t_s",
       "the lidar_blackout at 19 s ends at 21 s, after the end of the mission (20 s)"},
      {"instant_after", "faults:\n  - {type: slam_jump, t_s: 20.5, step_m: 1}\n", "faults[0].t_s",
       "the slam_jump at 20.5 s comes after the last frame (20 s; the mission ends at 20 s)"},
      {"instant_at_start", "faults:\n  - {type: slam_reset, t_s: 0}\n", "faults[0].t_s",
       "must come after the mission's start"},
      {"no_frame", "faults:\n  - {type: camera_blackout, t_s: 3.2, duration_s: 0.5}\n",
       "faults[0].t_s",
       "the camera_blackout at 3.2 s lasting 0.5 s covers no frame (frames every 1 s)"},
      {"overlap",
       "faults:\n  - {type: lidar_blackout, t_s: 3, duration_s: 4}\n  - {type: lidar_occlusion, "
       "t_s: 6, duration_s: 2, "
       "centre_deg: 90, width_deg: 20, distance_m: 3}\n",
       "faults[0] (lidar_blackout at 3 s) and faults[1] (lidar_occlusion at 6 s)",
       "overlap in time (3 to 7 s, 6 to 8 s): one LiDAR fault at a time"},
      {"overlap_camera",
       "faults:\n  - {type: camera_blackout, t_s: 3, duration_s: 4}\n  - {type: camera_blackout, "
       "t_s: 4, duration_s: 1}\n",
       "faults[0] (camera_blackout at 3 s) and faults[1] (camera_blackout at 4 s)",
       "one camera fault at a time"},
      {"slam_same_time",
       "faults:\n  - {type: slam_reset, t_s: 8}\n  - {type: slam_jump, t_s: 8, step_m: 1}\n",
       "faults[0] (slam_reset at 8 s) and faults[1] (slam_jump at 8 s)",
       "are two SLAM faults at the same time"},
      {"kidnap_late", "faults:\n  - {type: kidnap, t_s: 25, waypoints_m: [[10, 30], [50, 30]]}\n",
       "faults[0].t_s", "the kidnap at 25 s comes after the end of the route being driven (20 s)"},
      {"kidnap_second_late",
       "faults:\n  - {type: kidnap, t_s: 10, waypoints_m: [[10, 30], [25, 30]]}\n"
       "  - {type: kidnap, t_s: 25, waypoints_m: [[10, 50], [50, 50]]}\n",
       "faults[1].t_s", "the kidnap at 25 s comes after the end of the route being driven (20 s)"},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    const fs::path file = write("faults_" + c.name + ".yaml", kFaultSite + c.faults);
    const std::string what = error_of(file);
    CHECK_THAT(what, Catch::StartsWith(file.string() + ": ") && Catch::Contains(c.key) &&
                         Catch::Contains(c.problem));
  }
  // A streets route is checked against its planned length (30 m: 20 s) when the scenario is read.
  const fs::path streets = write(
      "faults_streets.yaml", kHead +
                                 "route: {streets: {length_m: 30}}\n"
                                 "faults:\n  - {type: lidar_blackout, t_s: 19, duration_s: 2}\n");
  CHECK_THAT(error_of(streets), Catch::Contains("faults[0].t_s: the lidar_blackout at 19 s ends at "
                                                "21 s, after the end of the mission (20 s)"));
  // A kidnap lengthens the mission: the same blackout fits after one.
  CHECK(error_of(write(
            "faults_later.yaml",
            kFaultSite + "faults:\n  - {type: kidnap, t_s: 10, waypoints_m: [[10, 30], [50, 30]]}\n"
                         "  - {type: lidar_blackout, t_s: 19, duration_s: 2}\n")) == "");
}

TEST_CASE(
    "the fault scenarios: about 60 s before the fault, 40 s or more after it, the kidnap on "
    "another street") {
  auto load = [](const std::string& name) {
    return ugvreg::load_scenario(kSource / "scenarios" / (name + ".yaml")).simulation;
  };
  {
    const sim::SimulationConfig c = load("kidnap");
    REQUIRE(c.faults.size() == 1);
    const sim::Fault& k = c.faults[0];
    REQUIRE(k.type == sim::FaultType::kKidnap);
    CHECK(k.t_s >= 55.0);
    const sim::MissionMotion motion(sim::Route(c.waypoints_m, c.speed_mps, c.corner_radius_m),
                                    c.faults, c.speed_mps, c.corner_radius_m);
    const sim::Pose2 picked_up = motion.leg_pose(0, k.t_s), put_down = motion.at_time(k.t_s);
    CHECK((put_down.position_m - picked_up.position_m).norm() >= 40.0);
    // Another street: the landing lies well off the line of the street the robot was on.
    const Eigen::Vector2d along(std::cos(picked_up.yaw_rad), std::sin(picked_up.yaw_rad));
    const Eigen::Vector2d off = put_down.position_m - picked_up.position_m;
    CHECK(std::abs(along.x() * off.y() - along.y() * off.x()) >= 40.0);
    CHECK(motion.duration_s() - k.t_s >= 40.0);
    const double route_m = motion.length_m();
    CHECK(route_m >= 240.0);
    CHECK(route_m <= 300.0);
  }
  {
    const sim::SimulationConfig c = load("slam-reset");
    REQUIRE(c.faults.size() == 1);
    CHECK(c.faults[0].type == sim::FaultType::kSlamReset);
    const sim::Route route(c.waypoints_m, c.speed_mps, c.corner_radius_m);
    CHECK(c.faults[0].t_s >= 55.0);
    CHECK(route.duration_s() - c.faults[0].t_s >= 40.0);
    CHECK(route.length_m() >= 240.0);
    CHECK(route.length_m() <= 300.0);
  }
  {
    const sim::SimulationConfig c = load("blackout");
    REQUIRE(c.faults.size() == 3);
    CHECK(c.faults[0].type == sim::FaultType::kLidarBlackout);
    CHECK(c.faults[1].type == sim::FaultType::kCameraBlackout);
    CHECK(c.faults[2].type == sim::FaultType::kLidarOcclusion);
    CHECK(c.faults[0].duration_s <= 10.0);  // a few seconds
    const sim::Route route(c.waypoints_m, c.speed_mps, c.corner_radius_m);
    double first = 1e9, last_end = 0.0;
    for (std::size_t i = 0; i < c.faults.size(); ++i) {
      first = std::min(first, c.faults[i].t_s);
      last_end = std::max(last_end, c.faults[i].t_s + c.faults[i].duration_s);
      for (std::size_t j = 0; j < i; ++j) {  // at different times
        CHECK((c.faults[i].t_s >= c.faults[j].t_s + c.faults[j].duration_s ||
               c.faults[j].t_s >= c.faults[i].t_s + c.faults[i].duration_s));
      }
    }
    CHECK(first >= 55.0);
    CHECK(route.duration_s() - last_end >= 40.0);
    CHECK(route.length_m() >= 240.0);
    CHECK(route.length_m() <= 300.0);
  }
}
