find_package(Catch2 2 REQUIRED)
include(Catch)

# ugvreg_add_test(<name> <libraries...>): one test program per module (tests/<name>.cpp).
function(ugvreg_add_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE Catch2::Catch2WithMain ${ARGN})
  target_compile_definitions(${name} PRIVATE UGVREG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                             UGVREG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  ugvreg_set_warnings(${name})
  catch_discover_tests(${name} TEST_PREFIX "${name}:" PROPERTIES ENVIRONMENT "MESA_SHADER_CACHE_DISABLE=true")
endfunction()

# Simulator
ugvreg_add_test(test_scene sim)
ugvreg_add_test(test_scene_generator sim)
ugvreg_add_test(test_raycaster sim)
ugvreg_add_test(test_hdl32e sim)
ugvreg_add_test(test_trajectory sim)
ugvreg_add_test(test_renderer sim opencv_imgproc)
ugvreg_add_test(test_changes sim)
ugvreg_add_test(test_training_export sim opencv_imgcodecs)
# Localizer
ugvreg_add_test(test_descriptor localizer)
ugvreg_add_test(test_scorer localizer)
ugvreg_add_test(test_alignment localizer)
ugvreg_add_test(test_particle_filter localizer)
ugvreg_add_test(test_obstacles localizer)
ugvreg_add_test(test_segmentation localizer opencv_imgcodecs opencv_imgproc)
# Both, through a dataset on disk
ugvreg_add_test(test_dataset sim localizer)
ugvreg_add_test(test_pcap sim localizer)
ugvreg_add_test(test_georeference sim opencv_imgcodecs)
ugvreg_add_test(test_real_log localizer opencv_imgcodecs)
ugvreg_add_test(test_cli sim localizer opencv_imgcodecs)
target_compile_definitions(test_cli PRIVATE UGVREG_EXE="$<TARGET_FILE:ugvreg>")
add_dependencies(test_cli ugvreg)
