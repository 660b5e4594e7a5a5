#include "sim/raycaster.hpp"

#include <embree3/rtcore.h>
#include <emmintrin.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace sim {
namespace {

// An Embree device's errors: record() is its error callback (any thread; the first error wins),
// check() throws that error after the call that caused it, naming the call.
struct EmbreeErrors {
  std::atomic<int> code{RTC_ERROR_NONE};
  std::mutex mutex;
  std::string message;

  static void record(void* user, RTCError error, const char* text) {
    auto* self = static_cast<EmbreeErrors*>(user);
    std::lock_guard<std::mutex> lock(self->mutex);
    if (self->code.load() != RTC_ERROR_NONE) return;
    self->message = "code " + std::to_string(static_cast<int>(error)) + " (" +
                    (text != nullptr ? text : "no message") + ")";
    self->code.store(static_cast<int>(error));
  }
  void check(const char* call) {
    if (code.load(std::memory_order_relaxed) == RTC_ERROR_NONE) return;
    std::lock_guard<std::mutex> lock(mutex);
    throw std::runtime_error(std::string("Embree error after ") + call + ": " + message);
  }
};

}  // namespace

struct Raycaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  const char* isa = "sse4.2";
  std::vector<SemanticClass> triangle_class;
  std::vector<std::uint16_t> triangle_instance;
  std::vector<Eigen::Vector3f> triangle_albedo;
  std::vector<Eigen::Vector3f> triangle_normal;   // unit, from the vertex winding
  std::vector<TriangleSurface> triangle_surface;  // normal, class and instance, packed

  EmbreeErrors errors;  // the device's; check() after each Embree call that can fail

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }
  void check(const char* call) { errors.check(call); }
};

namespace {

// Pinned so that results do not change with the CPU's widest ISA (AVX-512 vs AVX2 FMA order).
const char* pinned_isa() { return __builtin_cpu_supports("avx2") ? "avx2" : "sse4.2"; }

void validate(const FlatScene& s) {
  const std::size_t n = s.triangles.size();
  if (s.triangle_class.size() != n || s.triangle_albedo.size() != n ||
      s.triangle_instance.size() != n) {
    throw std::runtime_error("Raycaster: FlatScene per-triangle arrays differ in size from its " +
                             std::to_string(n) + " triangles");
  }
  for (std::size_t v = 0; v < s.vertices.size(); ++v) {
    if (!s.vertices[v].allFinite()) {
      throw std::runtime_error("Raycaster: FlatScene vertex " + std::to_string(v) +
                               " is not finite");
    }
  }
  const int num_vertices = static_cast<int>(s.vertices.size());
  for (std::size_t t = 0; t < n; ++t) {
    const Eigen::Vector3i& tri = s.triangles[t];
    if (tri.minCoeff() < 0 || tri.maxCoeff() >= num_vertices) {
      throw std::runtime_error("Raycaster: FlatScene triangle " + std::to_string(t) +
                               " references a vertex out of range");
    }
  }
}

Eigen::Vector3f unit_normal(const FlatScene& s, const Eigen::Vector3i& tri) {
  const Eigen::Vector3f& a = s.vertices[tri[0]];
  const Eigen::Vector3f n = (s.vertices[tri[1]] - a).cross(s.vertices[tri[2]] - a);
  const float norm = n.norm();
  return norm > 0.0f ? Eigen::Vector3f(n / norm) : Eigen::Vector3f::UnitZ();
}

// Copies the triangles into Embree-owned buffers (Embree pads them as it needs).
void attach_triangles(RTCDevice device, RTCScene scene, const FlatScene& s) {
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), s.vertices.size()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), s.triangles.size()));
  if (vertices != nullptr && indices != nullptr) {
    for (std::size_t v = 0; v < s.vertices.size(); ++v) {
      for (int k = 0; k < 3; ++k) vertices[3 * v + k] = s.vertices[v][k];
    }
    for (std::size_t t = 0; t < s.triangles.size(); ++t) {
      for (int k = 0; k < 3; ++k) indices[3 * t + k] = static_cast<unsigned>(s.triangles[t][k]);
    }
  }
  rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);  // geometry ID 0: primID is the FlatScene triangle index
  rtcReleaseGeometry(geom);
}

}  // namespace

Raycaster::Raycaster(const FlatScene& scene, const RaycasterOptions& options)
    : impl_(std::make_unique<Impl>()) {
  validate(scene);
  Impl& im = *impl_;
  im.isa = pinned_isa();
  im.device = rtcNewDevice((std::string("isa=") + im.isa).c_str());
  if (im.device == nullptr) {
    throw std::runtime_error(std::string("Embree: rtcNewDevice(isa=") + im.isa +
                             ") failed, error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))));
  }
  rtcSetDeviceErrorFunction(im.device, &EmbreeErrors::record, &im.errors);
  im.scene = rtcNewScene(im.device);
  im.check("rtcNewScene");
  if (options.watertight) rtcSetSceneFlags(im.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);
  if (!scene.triangles.empty()) attach_triangles(im.device, im.scene, scene);
  im.check("building the triangle geometry");
  rtcCommitScene(im.scene);
  im.check("rtcCommitScene");

  im.triangle_class = scene.triangle_class;
  im.triangle_instance = scene.triangle_instance;
  im.triangle_albedo = scene.triangle_albedo;
  im.triangle_normal.reserve(scene.triangles.size());
  for (const Eigen::Vector3i& tri : scene.triangles)
    im.triangle_normal.push_back(unit_normal(scene, tri));
  im.triangle_surface.resize(scene.triangles.size());
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const Eigen::Vector3f& n = im.triangle_normal[t];
    im.triangle_surface[t] = {n.x(), n.y(), n.z(),
                              static_cast<std::uint16_t>(scene.triangle_class[t]),
                              scene.triangle_instance[t]};
  }
}

Raycaster::~Raycaster() = default;

std::optional<RayHit> Raycaster::intersect(const Eigen::Vector3f& origin,
                                           const Eigen::Vector3f& direction, float tmax_m,
                                           float tmin_m) const {
  if (!origin.allFinite() || !direction.allFinite() || !(tmax_m >= tmin_m) || !(tmin_m >= 0.0f)) {
    return std::nullopt;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = origin.x();
  rh.ray.org_y = origin.y();
  rh.ray.org_z = origin.z();
  rh.ray.dir_x = direction.x();
  rh.ray.dir_y = direction.y();
  rh.ray.dir_z = direction.z();
  rh.ray.tnear = tmin_m;
  rh.ray.tfar = tmax_m;
  rh.ray.time = 0.0f;
  rh.ray.mask = ~0u;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  impl_->check("rtcIntersect1");
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return std::nullopt;

  RayHit hit;
  hit.range_m = rh.ray.tfar;
  hit.triangle = rh.hit.primID;
  const Eigen::Vector3f& n = impl_->triangle_normal[hit.triangle];
  hit.normal_world = n.dot(direction) > 0.0f ? Eigen::Vector3f(-n) : n;
  return hit;
}

namespace {

constexpr int kHalf = RayPacket16::kSize / 2;

// Lanes h*8 .. h*8+7 of `p` into an Embree 8-ray packet, four lanes at a time (SSE2); a lane is
// valid when active, with finite origin and direction and tmax_m >= 0. Returns whether any is.
bool fill_half(const RayPacket16& p, int h, RTCRayHit8& rh, int* valid) {
  const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7FFFFFFF));
  const __m128 max_finite = _mm_set1_ps(std::numeric_limits<float>::max());
  int any = 0;
  for (int q = 0; q < kHalf; q += 4) {
    const int i = h * kHalf + q;
    // Copies four lanes of one field; true lanes where the value is finite.
    auto copy = [&](const float* from, float* to) {
      const __m128 v = _mm_load_ps(from + i);
      _mm_store_ps(to + q, v);
      return _mm_cmple_ps(_mm_and_ps(v, abs_mask), max_finite);
    };
    __m128 ok = _mm_and_ps(copy(p.origin_x, rh.ray.org_x), copy(p.origin_y, rh.ray.org_y));
    ok = _mm_and_ps(ok, _mm_and_ps(copy(p.origin_z, rh.ray.org_z), copy(p.dir_x, rh.ray.dir_x)));
    ok = _mm_and_ps(ok, _mm_and_ps(copy(p.dir_y, rh.ray.dir_y), copy(p.dir_z, rh.ray.dir_z)));
    const __m128 tfar = _mm_load_ps(p.tmax_m + i);
    _mm_store_ps(rh.ray.tfar + q, tfar);
    ok = _mm_and_ps(ok, _mm_cmpge_ps(tfar, _mm_setzero_ps()));
    const __m128i inactive = _mm_cmpeq_epi32(
        _mm_load_si128(reinterpret_cast<const __m128i*>(p.active + i)), _mm_setzero_si128());
    const __m128i lane_valid = _mm_andnot_si128(inactive, _mm_castps_si128(ok));
    _mm_store_si128(reinterpret_cast<__m128i*>(valid + q), lane_valid);
    any |= _mm_movemask_epi8(lane_valid);
  }
  for (int j = 0; j < kHalf; ++j) {
    rh.ray.tnear[j] = 0.0f;
    rh.ray.time[j] = 0.0f;
    rh.ray.mask[j] = ~0u;
    rh.ray.id[j] = static_cast<unsigned>(h * kHalf + j);
    rh.ray.flags[j] = 0;
    rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
  }
  return any != 0;
}

// The results of lanes h*8 .. h*8+7 back into `p`: range_m = -1 and triangle = 0 where a lane
// was not valid or hit nothing (a skipped half still has geomID = RTC_INVALID_GEOMETRY_ID).
void read_half(const RTCRayHit8& rh, const int* valid, int h, RayPacket16& p) {
  const __m128i invalid_id = _mm_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID));
  for (int q = 0; q < kHalf; q += 4) {
    const int i = h * kHalf + q;
    const __m128i geom = _mm_load_si128(reinterpret_cast<const __m128i*>(rh.hit.geomID + q));
    const __m128i hit =
        _mm_andnot_si128(_mm_cmpeq_epi32(geom, invalid_id),
                         _mm_load_si128(reinterpret_cast<const __m128i*>(valid + q)));
    const __m128 hit_ps = _mm_castsi128_ps(hit);
    _mm_store_ps(p.range_m + i, _mm_or_ps(_mm_and_ps(hit_ps, _mm_load_ps(rh.ray.tfar + q)),
                                          _mm_andnot_ps(hit_ps, _mm_set1_ps(-1.0f))));
    const __m128i prim = _mm_load_si128(reinterpret_cast<const __m128i*>(rh.hit.primID + q));
    _mm_store_si128(reinterpret_cast<__m128i*>(p.triangle + i), _mm_and_si128(hit, prim));
  }
}

}  // namespace

void Raycaster::intersect(RayPacket16& p) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (int h = 0; h < 2; ++h) {
    RTCRayHit8 rh;  // RTC_ALIGN(32) in its declaration
    alignas(32) int valid[kHalf];
    const bool any = fill_half(p, h, rh, valid);
    if (any) {
      rtcIntersect8(valid, impl_->scene, &context, &rh);
      impl_->check("rtcIntersect8");
    }
    read_half(rh, valid, h, p);
  }
}

std::size_t Raycaster::num_triangles() const { return impl_->triangle_class.size(); }
SemanticClass Raycaster::triangle_class(std::uint32_t t) const {
  return impl_->triangle_class.at(t);
}
std::uint16_t Raycaster::triangle_instance(std::uint32_t t) const {
  return impl_->triangle_instance.at(t);
}
const Eigen::Vector3f& Raycaster::triangle_albedo(std::uint32_t t) const {
  return impl_->triangle_albedo.at(t);
}
Eigen::Vector3f Raycaster::triangle_normal(std::uint32_t t) const {
  return impl_->triangle_normal.at(t);
}
const TriangleSurface* Raycaster::triangle_surfaces() const {
  return impl_->triangle_surface.data();
}
const char* Raycaster::isa() const { return impl_->isa; }

// ---- MovingRaycaster -----------------------------------------------------------------------

struct MovingRaycaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<TriangleSurface> surface;  // class and instance per triangle (normals from the hit)
  EmbreeErrors errors;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }
  void check(const char* call) { errors.check(call); }
};

MovingRaycaster::MovingRaycaster() : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  im.device = rtcNewDevice((std::string("isa=") + pinned_isa()).c_str());
  if (im.device == nullptr)
    throw std::runtime_error("Embree: rtcNewDevice failed for the moving geometry");
  rtcSetDeviceErrorFunction(im.device, &EmbreeErrors::record, &im.errors);
}

MovingRaycaster::~MovingRaycaster() = default;

bool MovingRaycaster::empty() const { return impl_->scene == nullptr; }

void MovingRaycaster::commit(const MovingTriangles& m) {
  const std::size_t n = m.triangles.size();
  if (m.time_steps < 2 || m.time_steps > 129)
    throw std::runtime_error("MovingRaycaster: time_steps must be in [2, 129]");
  if (m.vertices.size() != static_cast<std::size_t>(m.time_steps) * m.num_vertices ||
      m.semantic_class.size() != n || m.instance.size() != n) {
    throw std::runtime_error("MovingRaycaster: MovingTriangles arrays differ in size");
  }
  for (const Eigen::Vector3f& v : m.vertices) {
    if (!v.allFinite()) throw std::runtime_error("MovingRaycaster: a vertex is not finite");
  }
  for (const Eigen::Vector3i& t : m.triangles) {
    if (t.minCoeff() < 0 || static_cast<std::size_t>(t.maxCoeff()) >= m.num_vertices) {
      throw std::runtime_error("MovingRaycaster: a triangle references a vertex out of range");
    }
  }
  Impl& im = *impl_;
  if (im.scene != nullptr) rtcReleaseScene(im.scene);
  im.scene = nullptr;
  im.surface.clear();
  if (n == 0) return;
  RTCScene scene = rtcNewScene(im.device);
  RTCGeometry geom = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetGeometryTimeStepCount(geom, static_cast<unsigned>(m.time_steps));
  for (int k = 0; k < m.time_steps; ++k) {
    auto* v = static_cast<float*>(
        rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, static_cast<unsigned>(k),
                                RTC_FORMAT_FLOAT3, 3 * sizeof(float), m.num_vertices));
    if (v == nullptr) continue;
    const Eigen::Vector3f* snapshot =
        m.vertices.data() + static_cast<std::size_t>(k) * m.num_vertices;
    for (std::size_t i = 0; i < m.num_vertices; ++i) {
      for (int c = 0; c < 3; ++c) v[3 * i + c] = snapshot[i][c];
    }
  }
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), n));
  if (idx != nullptr) {
    for (std::size_t t = 0; t < n; ++t) {
      for (int c = 0; c < 3; ++c) idx[3 * t + c] = static_cast<unsigned>(m.triangles[t][c]);
    }
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  im.scene = scene;
  im.check("committing the moving geometry");
  im.surface.resize(n);
  for (std::size_t t = 0; t < n; ++t)
    im.surface[t] = {0.0f, 0.0f, 1.0f, m.semantic_class[t], m.instance[t]};
}

namespace {

TriangleSurface moving_surface(const std::vector<TriangleSurface>& surfaces, unsigned prim,
                               float ng_x, float ng_y, float ng_z) {
  TriangleSurface s = surfaces[prim];
  const float norm = std::sqrt(ng_x * ng_x + ng_y * ng_y + ng_z * ng_z);
  if (norm > 0.0f) {
    s.normal_x = ng_x / norm;
    s.normal_y = ng_y / norm;
    s.normal_z = ng_z / norm;
  }
  return s;
}

}  // namespace

MovingHit MovingRaycaster::intersect(const Eigen::Vector3f& origin,
                                     const Eigen::Vector3f& direction, float tmax_m,
                                     float time01) const {
  MovingHit out;
  if (impl_->scene == nullptr || !origin.allFinite() || !direction.allFinite() || !(tmax_m >= 0.0f))
    return out;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = origin.x();
  rh.ray.org_y = origin.y();
  rh.ray.org_z = origin.z();
  rh.ray.dir_x = direction.x();
  rh.ray.dir_y = direction.y();
  rh.ray.dir_z = direction.z();
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = tmax_m;
  rh.ray.time = std::clamp(time01, 0.0f, 1.0f);
  rh.ray.mask = ~0u;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  impl_->check("rtcIntersect1 (moving)");
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return out;
  out.range_m = rh.ray.tfar;
  out.surface =
      moving_surface(impl_->surface, rh.hit.primID, rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
  return out;
}

void MovingRaycaster::intersect(const RayPacket16& p, const float* time01, MovingHit* hits) const {
  for (int i = 0; i < RayPacket16::kSize; ++i) hits[i] = MovingHit{};
  if (impl_->scene == nullptr) return;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (int h = 0; h < 2; ++h) {
    RTCRayHit8 rh;
    alignas(32) int valid[kHalf];
    bool any = false;
    for (int j = 0; j < kHalf; ++j) {
      const int i = h * kHalf + j;
      rh.ray.org_x[j] = p.origin_x[i];
      rh.ray.org_y[j] = p.origin_y[i];
      rh.ray.org_z[j] = p.origin_z[i];
      rh.ray.dir_x[j] = p.dir_x[i];
      rh.ray.dir_y[j] = p.dir_y[i];
      rh.ray.dir_z[j] = p.dir_z[i];
      rh.ray.tnear[j] = 0.0f;
      rh.ray.tfar[j] = p.tmax_m[i];
      rh.ray.time[j] = std::clamp(time01[i], 0.0f, 1.0f);
      rh.ray.mask[j] = ~0u;
      rh.ray.id[j] = static_cast<unsigned>(i);
      rh.ray.flags[j] = 0;
      rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
      const bool ok = p.active[i] != 0 && std::isfinite(p.origin_x[i]) &&
                      std::isfinite(p.origin_y[i]) && std::isfinite(p.origin_z[i]) &&
                      std::isfinite(p.dir_x[i]) && std::isfinite(p.dir_y[i]) &&
                      std::isfinite(p.dir_z[i]) && p.tmax_m[i] >= 0.0f;
      valid[j] = ok ? -1 : 0;
      any = any || ok;
    }
    if (!any) continue;
    rtcIntersect8(valid, impl_->scene, &context, &rh);
    impl_->check("rtcIntersect8 (moving)");
    for (int j = 0; j < kHalf; ++j) {
      if (valid[j] == 0 || rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) continue;
      MovingHit& out = hits[h * kHalf + j];
      out.range_m = rh.ray.tfar[j];
      out.surface = moving_surface(impl_->surface, rh.hit.primID[j], rh.hit.Ng_x[j], rh.hit.Ng_y[j],
                                   rh.hit.Ng_z[j]);
    }
  }
}

ScopedFlushDenormals::ScopedFlushDenormals() : saved_mxcsr_(_mm_getcsr()) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}
ScopedFlushDenormals::~ScopedFlushDenormals() { _mm_setcsr(saved_mxcsr_); }

}  // namespace sim
