# ugvreg_common: the basics both libraries use (random numbers, constants, the HDL-32E's published
# specification, the time-stamped pose, the configuration error and its precondition macro).
# Header-only, and it depends on nothing but the standard library and Eigen (header-only too), so
# linking it never brings the simulator into the localizer.
add_library(ugvreg_common INTERFACE)
target_include_directories(ugvreg_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ugvreg_common INTERFACE Eigen3::Eigen)
target_compile_features(ugvreg_common INTERFACE cxx_std_17)

# The guard: common/ sits below both libraries, so none of its headers may include a sim/,
# localizer/ or tools/ header. Checked twice: here, by reading the includes (a clear message at
# configure time), and by compiling every header on its own with nothing but common/include on
# the include path (ugvreg_common_selfcontained, part of every build), which also catches an
# include this scan cannot see (a macro, a relative path) and a header that is not
# self-contained.
file(GLOB ugvreg_common_headers CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/include/ugvreg/*.hpp)
set(ugvreg_common_sources)
foreach(header IN LISTS ugvreg_common_headers)
  file(STRINGS ${header} forbidden REGEX "^[ \t]*#[ \t]*include[ \t]*[<\"](sim|localizer|tools)/")
  if(forbidden)
    message(FATAL_ERROR "${header} includes ${forbidden}: common/ must not depend on sim/, "
                        "localizer/ or tools/ (it is the layer below both libraries)")
  endif()
  get_filename_component(name ${header} NAME_WE)
  set(source ${CMAKE_CURRENT_BINARY_DIR}/selfcontained/${name}.cpp)
  file(CONFIGURE OUTPUT ${source} CONTENT "#include \"ugvreg/${name}.hpp\"\n")
  list(APPEND ugvreg_common_sources ${source})
endforeach()
add_library(ugvreg_common_selfcontained OBJECT ${ugvreg_common_sources})
target_link_libraries(ugvreg_common_selfcontained PRIVATE ugvreg_common)
ugvreg_set_warnings(ugvreg_common_selfcontained)
