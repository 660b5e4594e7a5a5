# ugvreg_common: the basics both libraries use (random numbers, constants, the HDL-32E's published
# specification, the configuration error and its precondition macro). Header-only, and it depends
# on nothing but the standard library, so linking it never brings the simulator into the localizer.
add_library(ugvreg_common INTERFACE)
target_include_directories(ugvreg_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_features(ugvreg_common INTERFACE cxx_std_17)
