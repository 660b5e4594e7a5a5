#include "sim/raycaster.hpp"

#include <embree3/rtcore.h>
#include <emmintrin.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <Eigen/Geometry>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace sim {

struct Raycaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  const char* isa = "sse4.2";
  std::vector<SemanticClass> triangle_class;
  std::vector<std::uint16_t> triangle_instance;
  std::vector<Eigen::Vector3f> triangle_albedo;
  std::vector<Eigen::Vector3f> triangle_normal;  // unit, from the vertex winding
  std::vector<TriangleSurface> triangle_surface;  // normal, class and instance, packed

  // Set by the device error callback (any thread); the first error wins.
  std::atomic<int> error_code{RTC_ERROR_NONE};
  std::mutex error_mutex;
  std::string error_message;

  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }

  // Throws if Embree reported an error since construction; `call` names the failing step.
  void check(const char* call) {
    if (error_code.load(std::memory_order_relaxed) == RTC_ERROR_NONE) return;
    std::lock_guard<std::mutex> lock(error_mutex);
    throw std::runtime_error(std::string("Embree error after ") + call + ": " + error_message);
  }
};

namespace {

// Pinned so that results do not change with the CPU's widest ISA (AVX-512 vs AVX2 FMA order).
const char* pinned_isa() { return __builtin_cpu_supports("avx2") ? "avx2" : "sse4.2"; }

void validate(const FlatScene& s) {
  const std::size_t n = s.triangles.size();
  if (s.triangle_class.size() != n || s.triangle_albedo.size() != n || s.triangle_instance.size() != n) {
    throw std::runtime_error("Raycaster: FlatScene per-triangle arrays differ in size from its " +
                             std::to_string(n) + " triangles");
  }
  for (std::size_t v = 0; v < s.vertices.size(); ++v) {
    if (!s.vertices[v].allFinite()) {
      throw std::runtime_error("Raycaster: FlatScene vertex " + std::to_string(v) + " is not finite");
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

Raycaster::Raycaster(const FlatScene& scene, const RaycasterOptions& options) : impl_(std::make_unique<Impl>()) {
  validate(scene);
  Impl& im = *impl_;
  im.isa = pinned_isa();
  im.device = rtcNewDevice((std::string("isa=") + im.isa).c_str());
  if (im.device == nullptr) {
    throw std::runtime_error(std::string("Embree: rtcNewDevice(isa=") + im.isa + ") failed, error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))));
  }
  // The one error callback: records the first error; check() throws it after the failing call.
  auto on_error = [](void* user, RTCError code, const char* message) {
    auto* impl = static_cast<Impl*>(user);
    std::lock_guard<std::mutex> lock(impl->error_mutex);
    if (impl->error_code.load() != RTC_ERROR_NONE) return;
    impl->error_message = "code " + std::to_string(static_cast<int>(code)) + " (" +
                          (message != nullptr ? message : "no message") + ")";
    impl->error_code.store(static_cast<int>(code));
  };
  rtcSetDeviceErrorFunction(im.device, on_error, &im);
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
  for (const Eigen::Vector3i& tri : scene.triangles) im.triangle_normal.push_back(unit_normal(scene, tri));
  im.triangle_surface.resize(scene.triangles.size());
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const Eigen::Vector3f& n = im.triangle_normal[t];
    im.triangle_surface[t] = {n.x(), n.y(), n.z(), static_cast<std::uint16_t>(scene.triangle_class[t]),
                              scene.triangle_instance[t]};
  }
}

Raycaster::~Raycaster() = default;

std::optional<RayHit> Raycaster::intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                                           float tmax_m, float tmin_m) const {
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
    const __m128i inactive = _mm_cmpeq_epi32(_mm_load_si128(reinterpret_cast<const __m128i*>(p.active + i)),
                                             _mm_setzero_si128());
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
    const __m128i hit = _mm_andnot_si128(_mm_cmpeq_epi32(geom, invalid_id),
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
SemanticClass Raycaster::triangle_class(std::uint32_t t) const { return impl_->triangle_class.at(t); }
std::uint16_t Raycaster::triangle_instance(std::uint32_t t) const { return impl_->triangle_instance.at(t); }
const Eigen::Vector3f& Raycaster::triangle_albedo(std::uint32_t t) const { return impl_->triangle_albedo.at(t); }
Eigen::Vector3f Raycaster::triangle_normal(std::uint32_t t) const { return impl_->triangle_normal.at(t); }
const TriangleSurface* Raycaster::triangle_surfaces() const { return impl_->triangle_surface.data(); }
const char* Raycaster::isa() const { return impl_->isa; }

ScopedFlushDenormals::ScopedFlushDenormals() : saved_mxcsr_(_mm_getcsr()) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}
ScopedFlushDenormals::~ScopedFlushDenormals() { _mm_setcsr(saved_mxcsr_); }

}  // namespace sim
