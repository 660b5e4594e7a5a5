# The one command-line program, `ugvreg <command>`: parse -> config -> library call -> write.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# What the tests check of the tools on its own: trajectory errors against truth/ (evaluate.cpp)
# the output policy (output.cpp) and the live mode's helpers (live.cpp), provenance and threads
# (provenance.cpp), the statistics and gates of sweeps (sweep_stats.cpp, sweep_gate.cpp).
add_library(ugvreg_tools STATIC evaluate.cpp output.cpp live.cpp provenance.cpp sweep_stats.cpp sweep_gate.cpp)
target_include_directories(ugvreg_tools PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ugvreg_tools PUBLIC localizer nlohmann_json::nlohmann_json PRIVATE yaml-cpp TBB::tbb opencv_core)
target_compile_definitions(ugvreg_tools PRIVATE UGVREG_VERSION="${PROJECT_VERSION}")
ugvreg_set_warnings(ugvreg_tools)
# The git commit of the source tree, looked up at every build (tools/git_commit.cmake); the header
# changes, and provenance.cpp is recompiled, only when the commit or its modified state does.
add_custom_target(ugvreg_git_commit
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/ugvreg_git_commit.inc
          -P ${CMAKE_CURRENT_SOURCE_DIR}/git_commit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/ugvreg_git_commit.inc
  COMMENT "git commit for ugvreg --version")
add_dependencies(ugvreg_tools ugvreg_git_commit)

# MCAP (ROS 2 bags) and the CDR messages ugvreg reads and writes in them (docs/INTEROP.md); zstd and
# lz4 for compressed chunks. The localizer does not depend on it.
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
add_library(ugvreg_mcap STATIC mcap_compression.cpp mcap_reader.cpp mcap_records.cpp mcap_scan.cpp mcap_writer.cpp
  ros_cdr.cpp ros_msgs.cpp ros_schemas.cpp)
target_include_directories(ugvreg_mcap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ugvreg_mcap PRIVATE PkgConfig::ZSTD PkgConfig::LZ4)
ugvreg_set_warnings(ugvreg_mcap)

# The pictures and the HTML report of `ugvreg run` (docs/SCENARIOS.md, "The report").
add_library(ugvreg_report STATIC figure.cpp pictures.cpp report.cpp)
target_include_directories(ugvreg_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ugvreg_report PUBLIC localizer nlohmann_json::nlohmann_json PRIVATE sim opencv_core opencv_imgcodecs opencv_imgproc)
ugvreg_set_warnings(ugvreg_report)

add_executable(ugvreg
  ugvreg.cpp
  cmd_simulate.cpp
  cmd_evaluate.cpp
  cmd_pcap.cpp
  cmd_run.cpp
  cmd_mcap.cpp
  cmd_export_mcap.cpp
  cmd_import_mcap.cpp
  bag_common.cpp
  bag_export_files.cpp
  bag_import_cloud.cpp
  bag_import_image.cpp
  bag_import_index.cpp
  bag_import_topics.cpp
  scenario_yaml.cpp
  run_command.cpp
  run_prepare.cpp
  sweep_plan.cpp
  sweep_shard.cpp
  sweep_command.cpp
  cmd_segment.cpp
  cmd_localize.cpp
  cmd_replay.cpp
)
target_link_libraries(ugvreg PRIVATE ugvreg_report ugvreg_tools ugvreg_mcap sim localizer yaml-cpp CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgcodecs opencv_imgproc opencv_calib3d)
ugvreg_set_warnings(ugvreg)
set_source_files_properties(cmd_export_mcap.cpp PROPERTIES COMPILE_DEFINITIONS UGVREG_VERSION="${PROJECT_VERSION}")
