# The simulator: scenes, the HDL-32E LiDAR, robot motion, rendering, and the dataset writer.
add_library(sim
  src/semantic_class.cpp
  src/scene.cpp
  src/terrain.cpp
  src/scene_io.cpp
  src/scene_generator.cpp
  src/generator_parts.cpp
  src/grid_site.cpp
  src/grid_buildings.cpp
  src/grid_ground.cpp
  src/grid_vegetation.cpp
  src/grid_objects.cpp
  src/organic_site.cpp
  src/organic_network.cpp
  src/organic_blocks.cpp
  src/organic_ground.cpp
  src/organic_objects.cpp
  src/raycaster.cpp
  src/hdl32e.cpp
  src/hdl32e_trace.cpp
  src/hdl32e_model.cpp
  src/hdl32e_beam.cpp
  src/actors.cpp
  src/trajectory.cpp
  src/changes.cpp
  src/dataset_writer.cpp
  src/simulate.cpp
  src/faults.cpp
  src/renderer.cpp
  src/render_setup.cpp
  src/render_sun.cpp
  src/render_shaders.cpp
  src/render_geometry.cpp
  src/render_projection.cpp
  src/render_appearance.cpp
  src/render_gl.cpp
  src/appearance.cpp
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
