# The localizer: reads a dataset's sensor/ folder only and never links the simulator.
add_library(localizer
  src/descriptor.cpp
  src/scorer.cpp
  src/alignment.cpp
  src/particle_filter.cpp
  src/obstacles.cpp
  src/delaunay.cpp
  src/dataset.cpp
  src/dataset_aerial.cpp
  src/dataset_io.cpp
  src/dataset_pcd.cpp
  src/dataset_tum.cpp
  src/semantics.cpp
  src/segmentation.cpp
  src/flat_forest.cpp
  src/learned_semantics.cpp
  src/pipeline.cpp
  src/grid_tracker.cpp
  src/localizer.cpp
  src/velodyne_pcap.cpp
)
target_include_directories(localizer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# LZF (Debian liblzf-dev) decodes PCL's binary_compressed PCDs. PUBLIC so that the tests that
# link the localizer can write such PCDs with lzf_compress, as PCL does.
find_package(liblzf REQUIRED)
target_link_libraries(localizer
  PUBLIC ugvreg_common Eigen3::Eigen opencv_core liblzf::liblzf
  PRIVATE TBB::tbb yaml-cpp opencv_imgproc opencv_imgcodecs opencv_ml)
ugvreg_set_warnings(localizer)
ugvreg_forbid_link(localizer "sim|embree|tinyobjloader::.*|PkgConfig::OSMESA")
