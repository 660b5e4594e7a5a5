find_package(Catch2 2 REQUIRED)
include(Catch)

# Every test: Mesa's own leaks suppressed in the sanitizer build. (catch_discover_tests passes a
# property value with a ';' as two values, so the unit tests get this one variable only.)
set(UGVREG_LSAN_ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
set(UGVREG_TEST_ENVIRONMENT "MESA_SHADER_CACHE_DISABLE=true;${UGVREG_LSAN_ENVIRONMENT}")

# ugvreg_add_test(<name> <libraries...>): one test program per module (tests/<name>.cpp), one
# ctest entry per Catch2 test case. `-w NoTests` makes an entry whose filter matches no test case
# fail instead of passing with "No tests ran"; meta:discovery below checks the entries themselves.
function(ugvreg_add_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE Catch2::Catch2WithMain ${ARGN})
  target_compile_definitions(${name} PRIVATE UGVREG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                             UGVREG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  ugvreg_set_warnings(${name})
  catch_discover_tests(${name} TEST_PREFIX "${name}:" EXTRA_ARGS -w NoTests
                       PROPERTIES ENVIRONMENT "${UGVREG_LSAN_ENVIRONMENT}")
  set_property(GLOBAL APPEND PROPERTY UGVREG_UNIT_TESTS ${name})
endfunction()

# Simulator
ugvreg_add_test(test_scene sim)
ugvreg_add_test(test_scene_generator sim)
ugvreg_add_test(test_layout sim)
ugvreg_add_test(test_raycaster sim)
ugvreg_add_test(test_hdl32e sim)
ugvreg_add_test(test_actors sim)
ugvreg_add_test(test_trajectory sim)
ugvreg_add_test(test_renderer sim opencv_imgproc)
ugvreg_add_test(test_changes sim)
ugvreg_add_test(test_training_export sim opencv_imgcodecs)
# Localizer
ugvreg_add_test(test_descriptor localizer)
ugvreg_add_test(test_scorer localizer)
ugvreg_add_test(test_cache_key localizer opencv_imgproc)
ugvreg_add_test(test_alignment localizer)
ugvreg_add_test(test_particle_filter localizer)
ugvreg_add_test(test_obstacles localizer)
ugvreg_add_test(test_delaunay localizer)
ugvreg_add_test(test_semantics localizer)
ugvreg_add_test(test_pipeline localizer)
ugvreg_add_test(test_localizer localizer)
ugvreg_add_test(test_segmentation localizer opencv_imgcodecs opencv_imgproc)
ugvreg_add_test(test_flat_forest localizer opencv_imgproc opencv_ml)
# Both, through a dataset on disk
ugvreg_add_test(test_dataset sim localizer opencv_imgcodecs)
ugvreg_add_test(test_pcap sim localizer)
ugvreg_add_test(test_georeference sim opencv_imgcodecs)
ugvreg_add_test(test_common sim localizer)  # ugvreg_common: the shared streams and constants
ugvreg_add_test(test_faults sim localizer yaml-cpp TBB::tbb)
ugvreg_add_test(test_real_log localizer opencv_imgcodecs opencv_imgproc)
ugvreg_add_test(test_cli sim localizer opencv_imgcodecs)
target_compile_definitions(test_cli PRIVATE UGVREG_EXE="$<TARGET_FILE:ugvreg>")
add_dependencies(test_cli ugvreg)
# The tools' own logic
ugvreg_add_test(test_evaluate ugvreg_tools)
ugvreg_add_test(test_output ugvreg_tools)
ugvreg_add_test(test_scenario_yaml sim localizer yaml-cpp ugvreg_tools)
target_sources(test_scenario_yaml PRIVATE ${PROJECT_SOURCE_DIR}/tools/scenario_yaml.cpp)
ugvreg_add_test(test_sweep sim localizer yaml-cpp ugvreg_tools)
target_sources(test_sweep PRIVATE ${PROJECT_SOURCE_DIR}/tools/sweep_plan.cpp ${PROJECT_SOURCE_DIR}/tools/scenario_yaml.cpp)
# run's report (docs/SCENARIOS.md, "The report"): its figure parts and page here, the whole page in
# headless Chromium in report:chromium (ctest -L report; the screenshot stays in report-check/).
ugvreg_add_test(test_report ugvreg_report sim opencv_imgproc opencv_imgcodecs)
add_test(NAME report:chromium
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/report_check/run.sh $<TARGET_FILE:ugvreg> ${CMAKE_BINARY_DIR}/report-check)
set_tests_properties(report:chromium PROPERTIES LABELS report ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT}" TIMEOUT 300)
# ROS 2 bags (docs/INTEROP.md): MCAP and CDR, export-mcap/import-mcap through the program, and the
# independent reader (@mcap/core under node, installed by scripts/setup.sh; skipped without node).
ugvreg_add_test(test_mcap ugvreg_mcap localizer opencv_imgcodecs opencv_core)
target_compile_definitions(test_mcap PRIVATE UGVREG_EXE="$<TARGET_FILE:ugvreg>")
add_dependencies(test_mcap ugvreg)
add_test(NAME mcap:independent-reader
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/mcap_check/run.sh $<TARGET_FILE:ugvreg> ${PROJECT_SOURCE_DIR}
          ${CMAKE_BINARY_DIR}/mcap-node ${CMAKE_CURRENT_BINARY_DIR}/mcap-independent-reader)
set_tests_properties(mcap:independent-reader PROPERTIES SKIP_RETURN_CODE 77 ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT}" TIMEOUT 300)
# docs/RELIABILITY.md's cases, through the program
ugvreg_add_test(test_reliability opencv_imgcodecs opencv_core)
target_compile_definitions(test_reliability PRIVATE UGVREG_EXE="$<TARGET_FILE:ugvreg>")
add_dependencies(test_reliability ugvreg)
# Live mode (docs/DATASET.md): Dataset::refresh, the skip rule, replay and localize --follow
find_package(nlohmann_json 3 REQUIRED)
ugvreg_add_test(test_live ugvreg_tools localizer opencv_imgcodecs opencv_core nlohmann_json::nlohmann_json)
target_compile_definitions(test_live PRIVATE UGVREG_EXE="$<TARGET_FILE:ugvreg>")
add_dependencies(test_live ugvreg)

# Every Catch2 test case is exactly one ctest entry (a name with ';' becomes two, neither of
# which runs anything) and no name holds a character that catch_discover_tests mangles.
get_property(UGVREG_UNIT_TEST_TARGETS GLOBAL PROPERTY UGVREG_UNIT_TESTS)
set(UGVREG_UNIT_TEST_FILES)
foreach(t ${UGVREG_UNIT_TEST_TARGETS})
  list(APPEND UGVREG_UNIT_TEST_FILES "$<TARGET_FILE:${t}>")
endforeach()
add_test(NAME meta:discovery
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_discovery.sh ${CMAKE_BINARY_DIR} ${UGVREG_UNIT_TEST_FILES})

# Every C++ file is as clang-format writes it (tests/check_format.sh; fix: scripts/format.sh).
add_test(NAME meta:format COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh ${CMAKE_SOURCE_DIR})

# Scenario regression suite (ctest -L scenario): short runs of the bundled scenarios, checked
# against the bounds in scenarios/checks/ (docs/SCENARIOS.md) and gated against the baselines in
# scenarios/baselines/ (docs/SWEEPS.md; refresh: scripts/sweep-refresh-baselines.sh). The
# segmenters are trained once, on other generated sites, by a fixture.
set(UGVREG_SCENARIO_DIR ${CMAKE_BINARY_DIR}/scenario)
add_test(NAME scenario:train-segmenters
  COMMAND sh -c "rm -rf '${UGVREG_SCENARIO_DIR}/models' && '$<TARGET_FILE:ugvreg>' export-training --out '${UGVREG_SCENARIO_DIR}/training' && '$<TARGET_FILE:ugvreg>' train-segmenter --data '${UGVREG_SCENARIO_DIR}/training' --out '${UGVREG_SCENARIO_DIR}/models'")
set_tests_properties(scenario:train-segmenters PROPERTIES FIXTURES_SETUP segmenters LABELS scenario
  ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT}" TIMEOUT 900)
foreach(name default winter paper-site moved-vehicles new-obstacles heavy-drift dropout second-site kidnap slam-reset blackout campus)
  add_test(NAME scenario:${name}
    COMMAND ugvreg run --scenario ${PROJECT_SOURCE_DIR}/scenarios/${name}.yaml --runs 3
            --models ${UGVREG_SCENARIO_DIR}/models --out ${UGVREG_SCENARIO_DIR}/${name}
            --check ${PROJECT_SOURCE_DIR}/scenarios/checks/${name}.yaml
            --baseline ${PROJECT_SOURCE_DIR}/scenarios/baselines/${name}.json)
  set_tests_properties(scenario:${name} PROPERTIES FIXTURES_REQUIRED segmenters LABELS scenario
    ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT};LP_NUM_THREADS=1" TIMEOUT 900)
endforeach()

# Sweeps on real engines (docs/SWEEPS.md): a 3-scenario x 2-point x 3-seed sweep run sequentially,
# through GNU parallel, as a Slurm job array on a single-node cluster the test starts, and killed
# with SIGKILL then resumed; all give the same metrics.json. Needs root, parallel, slurm-wlm and
# munge (scripts/setup.sh); fails, not skips, without them. About 2 min on 2 cores.
add_test(NAME sweep:engines
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep.sh $<TARGET_FILE:ugvreg> ${PROJECT_SOURCE_DIR}
          ${UGVREG_SCENARIO_DIR}/models ${CMAKE_CURRENT_BINARY_DIR}/sweep-engines)
set_tests_properties(sweep:engines PROPERTIES FIXTURES_REQUIRED segmenters LABELS "sweep"
  ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT}" TIMEOUT 600)
# The gate against scenarios/baselines/ bites where the check files' bounds do not: default with a
# worse range threshold passes every bound and fails the gate (tests/test_sweep_gate.sh, ~30 s).
set_tests_properties(scenario:default PROPERTIES FIXTURES_SETUP default-dataset)
add_test(NAME sweep:gate
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep_gate.sh $<TARGET_FILE:ugvreg> ${PROJECT_SOURCE_DIR}
          ${UGVREG_SCENARIO_DIR}/models ${UGVREG_SCENARIO_DIR}/default/dataset ${CMAKE_CURRENT_BINARY_DIR}/sweep-gate)
set_tests_properties(sweep:gate PROPERTIES FIXTURES_REQUIRED "segmenters;default-dataset" LABELS "sweep"
  ENVIRONMENT "${UGVREG_TEST_ENVIRONMENT};LP_NUM_THREADS=1" TIMEOUT 600)

# --- Fuzzing (docs/RELIABILITY.md "Fuzzing") ---------------------------------------------------
# One fuzz target per reader of outside input, in tests/fuzz/. Here (the normal build) each runs
# under a replay driver as ctest entry fuzz:<reader> (ctest -L fuzz): its seed corpus, fixed
# deterministic mutations of it and its regression inputs, a few seconds each. scripts/fuzz.sh
# builds the same targets with clang's libFuzzer and sanitizers in build-fuzz/.
add_subdirectory(fuzz)
