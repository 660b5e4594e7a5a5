# The simulator: scenes, the HDL-32E LiDAR, robot motion, rendering, and the dataset writer.
add_library(sim
  src/semantic_class.cpp
  src/scene.cpp
  src/terrain.cpp
  src/scene_io.cpp
  src/scene_generator.cpp
  src/organic_site.cpp
  src/raycaster.cpp
  src/hdl32e.cpp
  src/actors.cpp
  src/trajectory.cpp
  src/changes.cpp
  src/dataset_writer.cpp
  src/simulate.cpp
  src/faults.cpp
  src/renderer.cpp
  src/aerial.cpp
  src/velodyne_pcap.cpp
  src/georeference.cpp
  src/training_export.cpp
)
target_include_directories(sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(sim
  PUBLIC ugvreg_common Eigen3::Eigen opencv_core
  PRIVATE PkgConfig::OSMESA embree tinyobjloader::tinyobjloader TBB::tbb yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
ugvreg_set_warnings(sim)
