#pragma once
// Off-screen OpenGL rendering (OSMesa, llvmpipe) of a FlatScene: UGV camera images and top-down
// orthographic aerial views, each with colour, true labels and depth/height from one geometry.
// Colours follow sim::Appearance (procedural per-class textures, sun with shadow map, sky);
// labels and depth never depend on it.

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core.hpp>

#include "sim/aerial.hpp"
#include "sim/appearance.hpp"
#include "sim/scene.hpp"

namespace sim {

// Pinhole intrinsics, OpenCV convention: camera frame x right, y down, z forward; pixel (u, v)
// integer coordinates are pixel centres, u = fx·x/z + cx, v = fy·y/z + cy.
struct PinholeCamera {
  int width_px = 688;  // Prosilica GT2750C (2750 × 2200) scaled by 1/4
  int height_px = 550;
  double fx_px = 344.0;  // defaults: 90° horizontal field of view
  double fy_px = 344.0;
  double cx_px = 343.5;
  double cy_px = 274.5;

  // Square pixels, principal point at the image centre.
  static PinholeCamera from_hfov(int width_px, int height_px, double hfov_deg);
};

struct CameraImage {
  cv::Mat rgb;      // CV_8UC3, BGR (ready for cv::imwrite)
  cv::Mat labels;   // CV_8U SemanticClass ids, 0 = sky
  cv::Mat depth_m;  // CV_32F z-depth along the optical axis (m), 0 = sky
};

// Owns an OSMesa context and the scene uploaded once into vertex buffers; per frame only uniforms
// change. Camera views draw tree crowns and shrubs farther than 35 m as coarser meshes (built at
// upload, same class and material): their label outlines stay within ~1 px of the full geometry's
// that the LiDAR traces; ortho views and shadows always use the full geometry. Not thread-safe: use
// one Renderer per thread. LP_NUM_THREADS (llvmpipe's worker count) is read from the environment
// when the process creates its first context. Throws ugvreg::ConfigError for an invalid Appearance
// (and, from render_camera/render_ortho, for an invalid camera, pose or grid), std::runtime_error
// if no OpenGL 3.3 core context can be created.
class Renderer {
 public:
  Renderer(const FlatScene& scene, const Appearance& appearance);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // T_world_camera maps camera-frame (OpenCV) points into the world frame.
  CameraImage render_camera(const Eigen::Isometry3d& T_world_camera, const PinholeCamera& camera);

  // Geometry drawn in camera views (not in ortho views, not in the shadow map) on top of the
  // scene until replaced: the moving actors at the image's time (actors.hpp). Empty: none.
  void set_moving(const FlatScene& moving);

  struct Ortho {
    cv::Mat rgb;       // CV_8UC3, BGR
    cv::Mat labels;    // CV_8U, 0 = nothing below
    cv::Mat height_m;  // CV_32F, z of the top surface (m); 0 where nothing is below
  };
  // Top-down orthographic view of `grid` (tiled when larger than the GL size limit).
  Ortho render_ortho(const AerialGrid& grid);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sim
