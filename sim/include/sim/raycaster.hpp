#pragma once
// Ray queries against a FlatScene, behind one small wrapper around Embree 3 (which stays
// inside sim/src). Built once; queries on a built Raycaster are thread-safe.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "sim/scene.hpp"

namespace sim {

struct RayHit {
  float range_m = 0.0f;                            // distance along the (unit) direction
  std::uint32_t triangle = 0;                      // index into FlatScene::triangles
  Eigen::Vector3f normal_world{0.0f, 0.0f, 1.0f};  // unit geometric normal, facing the ray origin
};

// A bundle of up to 16 rays traced together (one Embree packet).
struct RayPacket16 {
  static constexpr int kSize = 16;
  alignas(64) float origin_x[kSize], origin_y[kSize], origin_z[kSize];
  alignas(64) float dir_x[kSize], dir_y[kSize], dir_z[kSize];  // unit directions
  alignas(64) float tmax_m[kSize];
  alignas(64) int active[kSize];  // -1 = trace this lane, 0 = ignore it
  // Results: range_m < 0 where nothing was hit within tmax_m.
  alignas(64) float range_m[kSize];
  alignas(64) std::uint32_t triangle[kSize];
};

// What a LiDAR return needs from the triangle it hit, in one 16-byte record, so that the
// per-return model does one load instead of three accessor calls.
struct TriangleSurface {
  float normal_x, normal_y, normal_z;  // unit, not oriented (= Raycaster::triangle_normal)
  std::uint16_t semantic_class;        // static_cast<std::uint16_t>(SemanticClass)
  std::uint16_t instance;              // FlatScene::triangle_instance
};

struct RaycasterOptions {
  // RTC_SCENE_FLAG_ROBUST: watertight traversal and triangle test, guaranteed never to let a
  // ray slip through an edge shared by two triangles. Off by default: it makes an HDL-32E
  // revolution ~8 % slower, and on a generated site it loses no return: the same points and labels,
  // ranges equal but for about 1 in 20,000 one 2 mm quantum away (test_hdl32e). Rays through a
  // shared diagonal hit in both modes (test_raycaster); the guarantee is what the flag adds.
  bool watertight = false;
};

class Raycaster {
 public:
  // Copies what it needs from `scene`; the FlatScene may be destroyed afterwards.
  // The Embree ISA is pinned (AVX2 where available, else SSE4.2) so results are bit-identical
  // across runs, thread counts and CPUs that support the pinned ISA. The BVH is built with
  // high quality. Throws std::runtime_error for a malformed scene (index out of range,
  // non-finite vertex, per-triangle arrays of the wrong size) or when Embree reports an error.
  explicit Raycaster(const FlatScene& scene, const RaycasterOptions& options = {});
  ~Raycaster();
  Raycaster(const Raycaster&) = delete;
  Raycaster& operator=(const Raycaster&) = delete;

  // The nearest hit on [tmin_m, tmax_m] along unit `direction`, or nullopt (rtcIntersect1).
  std::optional<RayHit> intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                                  float tmax_m, float tmin_m = 0.0f) const;
  // Traces the active lanes of `packet` in place (two rtcIntersect8 of 8 lanes each, coherent-ray
  // hint; a half with no active lane is skipped); the ranges equal those of intersect() for the
  // same rays, bit for bit (tmin_m = 0).
  void intersect(RayPacket16& packet) const;

  std::size_t num_triangles() const;
  SemanticClass triangle_class(std::uint32_t triangle) const;
  std::uint16_t triangle_instance(std::uint32_t triangle) const;
  const Eigen::Vector3f& triangle_albedo(std::uint32_t triangle) const;
  Eigen::Vector3f triangle_normal(std::uint32_t triangle) const;  // unit, not oriented
  // num_triangles() records indexed like FlatScene::triangles, alive as long as the Raycaster;
  // unchecked, for hot loops over hit triangles (the accessors above check the index).
  const TriangleSurface* triangle_surfaces() const;

  const char* isa() const;  // the pinned Embree ISA: "avx2" or "sse4.2"

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Triangles that move during one time window (the moving actors of one LiDAR revolution):
// `time_steps` snapshots of every vertex, evenly spaced over the window, between which Embree's
// motion blur interpolates linearly; a ray's time is its place in the window, in [0, 1].
struct MovingTriangles {
  int time_steps = 2;                     // >= 2
  std::size_t num_vertices = 0;           // per snapshot
  std::vector<Eigen::Vector3f> vertices;  // time_steps * num_vertices, snapshot-major
  std::vector<Eigen::Vector3i> triangles;
  std::vector<std::uint16_t>
      semantic_class;                   // per triangle, static_cast<std::uint16_t>(SemanticClass)
  std::vector<std::uint16_t> instance;  // per triangle
};

// A hit on a MovingTriangles: the surface at the ray's time.
struct MovingHit {
  float range_m = -1.0f;  // < 0: no hit
  TriangleSurface surface{0.0f, 0.0f, 1.0f, 0,
                          0};  // unit geometric normal (not oriented) at the ray's time
};

// Ray queries against MovingTriangles (an Embree scene with motion blur), rebuilt by commit()
// for each time window; queries on a committed tracer are thread-safe, commit() is not.
class MovingRaycaster {
 public:
  MovingRaycaster();
  ~MovingRaycaster();
  MovingRaycaster(const MovingRaycaster&) = delete;
  MovingRaycaster& operator=(const MovingRaycaster&) = delete;

  // Replaces the geometry. Throws std::runtime_error for a malformed set (sizes, indices,
  // non-finite vertices, time_steps < 2) or an Embree error.
  void commit(const MovingTriangles& triangles);
  bool empty() const;
  // The nearest hit on (0, tmax_m] along unit `direction` at `time01` in [0, 1].
  MovingHit intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction, float tmax_m,
                      float time01) const;
  // The active lanes of `packet` at their times (range_m < 0 where nothing is hit within
  // tmax_m); `packet`'s own results are not touched.
  void intersect(const RayPacket16& packet, const float* time01, MovingHit* hits) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Sets the FTZ and DAZ bits of this thread's MXCSR for its lifetime and restores them after.
// Embree recommends both on every tracing thread for speed; results do not depend on them
// for scenes in metres. Cheap, but not free: scope it around a batch of rays, not one ray.
class ScopedFlushDenormals {
 public:
  ScopedFlushDenormals();
  ~ScopedFlushDenormals();
  ScopedFlushDenormals(const ScopedFlushDenormals&) = delete;
  ScopedFlushDenormals& operator=(const ScopedFlushDenormals&) = delete;

 private:
  unsigned int saved_mxcsr_;
};

}  // namespace sim
