# The one command-line program, `ugvreg <command>`: parse -> config -> library call -> write.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(ugvreg
  ugvreg.cpp
  scenario_yaml.cpp
  evaluate.cpp
  pictures.cpp
  run_command.cpp
  cmd_segment.cpp
)
target_link_libraries(ugvreg PRIVATE sim localizer yaml-cpp CLI11::CLI11 nlohmann_json::nlohmann_json
  opencv_core opencv_imgcodecs opencv_imgproc)
ugvreg_set_warnings(ugvreg)
