# The one command-line program, `ugvreg <command>`: parse -> config -> library call -> write.
add_executable(ugvreg
  ugvreg.cpp
  scenario_yaml.cpp
  evaluate.cpp
)
target_link_libraries(ugvreg PRIVATE sim localizer yaml-cpp TBB::tbb opencv_core opencv_imgcodecs opencv_imgproc)
ugvreg_set_warnings(ugvreg)
