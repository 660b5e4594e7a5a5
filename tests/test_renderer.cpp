// sim::Renderer and the aerial products on analytic scenes with exact answers.
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/aerial.hpp"
#include "sim/raycaster.hpp"
#include "sim/renderer.hpp"
#include "sim/scene_generator.hpp"
#include "ugvreg/check.hpp"
#include "ugvreg/constants.hpp"

// Mesa 22.3 never frees the per-buffer objects OSMesaMakeCurrent allocates (~200 B per context);
// keep LeakSanitizer to our own allocations in -DUGVREG_SANITIZE=ON builds.

namespace {

using sim::SemanticClass;

sim::Material material(SemanticClass c, const Eigen::Vector3f& albedo) {
  return {std::string(sim::class_info(c).name), c, albedo};
}

void add_quad(sim::Mesh& mesh, const std::array<Eigen::Vector3f, 4>& corners,
              const sim::Material& m) {
  const int base = static_cast<int>(mesh.vertices.size());
  for (const Eigen::Vector3f& p : corners) mesh.vertices.push_back(p);
  const std::uint16_t mi = mesh.material_index(m);
  mesh.triangles.emplace_back(base, base + 1, base + 2);
  mesh.triangles.emplace_back(base, base + 2, base + 3);
  mesh.triangle_material.insert(mesh.triangle_material.end(), 2, mi);
}

// An axis-aligned box (all six faces).
void add_box(sim::Mesh& mesh, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi,
             const sim::Material& m) {
  auto p = [&](int x, int y, int z) {
    return Eigen::Vector3f(x ? hi.x() : lo.x(), y ? hi.y() : lo.y(), z ? hi.z() : lo.z());
  };
  add_quad(mesh, {p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)}, m);  // top
  add_quad(mesh, {p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0)}, m);  // bottom
  add_quad(mesh, {p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1)}, m);  // south
  add_quad(mesh, {p(1, 1, 0), p(0, 1, 0), p(0, 1, 1), p(1, 1, 1)}, m);  // north
  add_quad(mesh, {p(0, 1, 0), p(0, 0, 0), p(0, 0, 1), p(0, 1, 1)}, m);  // west
  add_quad(mesh, {p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1)}, m);  // east
}

void add_ground(sim::Mesh& mesh, float x0, float y0, float x1, float y1, const sim::Material& m) {
  add_quad(mesh,
           {Eigen::Vector3f(x0, y0, 0), Eigen::Vector3f(x1, y0, 0), Eigen::Vector3f(x1, y1, 0),
            Eigen::Vector3f(x0, y1, 0)},
           m);
}

const sim::Material kGrass = material(SemanticClass::kGrass, {0.10f, 0.25f, 0.06f});
const sim::Material kRoad = material(SemanticClass::kRoad, {0.12f, 0.12f, 0.12f});
const sim::Material kRoof = material(SemanticClass::kBuilding, {0.35f, 0.18f, 0.12f});
const sim::Material kCanopy = material(SemanticClass::kTreeCanopy, {0.08f, 0.20f, 0.05f});
const sim::Material kTrunk = material(SemanticClass::kTreeTrunk, {0.20f, 0.13f, 0.07f});
const sim::Material kCar = material(SemanticClass::kVehicle, {0.50f, 0.05f, 0.05f});

sim::FlatScene finish(sim::Scene scene, float half_extent_m) {
  scene.bounds_m = Eigen::AlignedBox2f(Eigen::Vector2f::Constant(-half_extent_m),
                                       Eigen::Vector2f::Constant(half_extent_m));
  return sim::flatten(scene);
}

// A 20 m × 10 m × 8 m building centred at the origin on 60 m × 60 m of grass.
sim::FlatScene box_building_scene() {
  sim::Scene s;
  add_ground(s.static_mesh, -30, -30, 30, 30, kGrass);
  add_box(s.static_mesh, {-10, -5, 0}, {10, 5, 8}, kRoof);
  return finish(s, 30);
}

// A road, three buildings, a tree and a car on grass (ground pieces do not overlap).
sim::FlatScene small_town_scene() {
  sim::Scene s;
  add_ground(s.static_mesh, -30, -30, 30, -3, kGrass);
  add_ground(s.static_mesh, -30, -3, 30, 3, kRoad);
  add_ground(s.static_mesh, -30, 3, 30, 30, kGrass);
  add_box(s.static_mesh, {-25, 8, 0}, {-12, 20, 12}, kRoof);
  add_box(s.static_mesh, {5.3f, 6.1f, 0}, {18.7f, 13.9f, 6}, kRoof);
  add_box(s.static_mesh, {-8, -25, 0}, {7, -9, 20}, kRoof);
  add_box(s.static_mesh, {14.6f, -14.4f, 0}, {15.4f, -13.6f, 3}, kTrunk);
  add_box(s.static_mesh, {12, -17, 3}, {18, -11, 8}, kCanopy);
  add_box(s.static_mesh, {-3.1f, -1.9f, 0}, {1.2f, 0.1f, 1.5f}, kCar);
  return finish(s, 30);
}

// Camera at (0, 0, 1.5) looking north (+y): x_cam = east, y_cam = down, z_cam = north.
Eigen::Isometry3d camera_looking_north(double height_m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  T.translation() << 0, 0, height_m;
  return T;
}

cv::Rect label_bbox(const cv::Mat& labels, SemanticClass c) {
  cv::Mat mask = labels == static_cast<int>(c);
  return cv::boundingRect(mask);
}

double mean_abs_diff(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  const cv::Scalar m = cv::mean(diff, mask);
  return (m[0] + m[1] + m[2]) / 3.0;
}

}  // namespace

TEST_CASE("AerialGrid::covering places pixel centres inside the bounds", "[renderer]") {
  const sim::AerialGrid g = sim::AerialGrid::covering(
      Eigen::AlignedBox2f(Eigen::Vector2f(-30, -20), Eigen::Vector2f(30, 20)), 0.5);
  CHECK(g.width_px == 120);
  CHECK(g.height_px == 80);
  CHECK(g.pixel_centre(0, 0).isApprox(Eigen::Vector2d(-29.75, 19.75)));
  CHECK(g.pixel_centre(119, 79).isApprox(Eigen::Vector2d(29.75, -19.75)));
  CHECK_THROWS_AS(sim::AerialGrid::covering(Eigen::AlignedBox2f(), 0.5), std::invalid_argument);
}

TEST_CASE("Orthophoto footprint and exact DEM of a box building", "[renderer]") {
  sim::DemConfig exact;
  exact.photogrammetric = false;
  const sim::AerialProducts a = sim::render_aerial(box_building_scene(), {}, 0.5, exact, 7);
  REQUIRE(a.labels.size() == cv::Size(120, 120));
  // 20 m × 10 m at 0.5 m/px is 40 × 20 px, columns 40..79 and rows 50..69.
  const cv::Rect roof = label_bbox(a.labels, SemanticClass::kBuilding);
  CHECK(std::abs(roof.width - 40) <= 1);
  CHECK(std::abs(roof.height - 20) <= 1);
  CHECK(std::abs(roof.x - 40) <= 1);
  CHECK(std::abs(roof.y - 50) <= 1);
  CHECK(cv::countNonZero(a.labels == static_cast<int>(SemanticClass::kBuilding)) == 800);
  CHECK(cv::countNonZero(a.labels == static_cast<int>(SemanticClass::kGrass)) == 120 * 120 - 800);
  for (int r = 0; r < 120; r += 3) {
    for (int c = 0; c < 120; c += 3) {
      const bool on_roof =
          a.labels.at<std::uint8_t>(r, c) == static_cast<int>(SemanticClass::kBuilding);
      REQUIRE(a.dem_m.at<float>(r, c) == Approx(on_roof ? 8.0f : 0.0f).margin(1e-3));
    }
  }
  // The orthophoto shows the roof apart from the grass.
  const cv::Scalar roof_bgr =
      cv::mean(a.orthophoto, a.labels == static_cast<int>(SemanticClass::kBuilding));
  const cv::Scalar grass_bgr =
      cv::mean(a.orthophoto, a.labels == static_cast<int>(SemanticClass::kGrass));
  CHECK(roof_bgr[2] > grass_bgr[2] + 20);  // red-brown roof vs green grass
}

TEST_CASE("Every class is drawn with its material program, in every season", "[renderer]") {
  // Nine 4 m ground strips, classes 1..9 west to east; the renderer draws each material group
  // with its own program, so a class left out of the grouping would stay black or unlabelled.
  sim::Scene s;
  for (int k = 1; k <= 9; ++k) {
    const float x0 = -18.0f + 4.0f * static_cast<float>(k - 1);
    add_ground(s.static_mesh, x0, -2, x0 + 4, 2,
               material(static_cast<SemanticClass>(k), {0.4f, 0.4f, 0.4f}));
  }
  const sim::FlatScene scene = finish(s, 20);
  const sim::AerialGrid grid = sim::AerialGrid::covering(scene.bounds_m, 0.5);
  for (sim::Season season : {sim::Season::kSummer, sim::Season::kAutumn, sim::Season::kWinter}) {
    sim::Appearance appearance;
    appearance.season = season;
    sim::Renderer r(scene, appearance);
    const sim::Renderer::Ortho o = r.render_ortho(grid);
    for (int k = 1; k <= 9; ++k) {
      const cv::Rect inner(4 + 8 * (k - 1) + 2, 37, 4,
                           6);  // strip k: columns 4+8(k-1) .. +8, rows 36..43
      const cv::Mat labels = o.labels(inner), rgb = o.rgb(inner);
      CAPTURE(k, static_cast<int>(season));
      CHECK(cv::countNonZero(labels != k) == 0);
      cv::Mat grey;
      cv::cvtColor(rgb, grey, cv::COLOR_BGR2GRAY);
      const bool see_through =
          season == sim::Season::kWinter && k == static_cast<int>(SemanticClass::kTreeCanopy);
      CHECK(cv::countNonZero(grey > 10) >= (see_through ? 1 : static_cast<int>(inner.area())));
    }
  }
}

TEST_CASE("Photogrammetric DEM keeps the roof and the ground, with noise and filled holes",
          "[renderer]") {
  sim::DemConfig photo;
  photo.hole_fraction = 0.01f;
  const sim::AerialProducts a = sim::render_aerial(box_building_scene(), {}, 0.5, photo, 7);
  const cv::Mat roof_interior = a.dem_m(cv::Rect(45, 54, 30, 12));  // ≥ 4 px inside the edges
  CHECK(cv::mean(roof_interior)[0] == Approx(8.0).margin(0.02));
  const cv::Mat ground = a.dem_m(cv::Rect(0, 0, 120, 30));
  cv::Scalar mean, stddev;
  cv::meanStdDev(ground, mean, stddev);
  CHECK(mean[0] == Approx(0.0).margin(0.02));
  CHECK(stddev[0] > 0.025);  // noise present (white noise, holes smoothed: ~ 0.05 m)
  CHECK(stddev[0] < 0.08);
  double lo = 0, hi = 0;
  cv::minMaxLoc(a.dem_m, &lo, &hi);
  CHECK(lo > -0.5);  // holes filled, nothing left at an invalid value
  CHECK(hi < 8.5);
  // Edges are smoothed: a pixel just outside the roof is between ground and roof.
  const float edge_outside = a.dem_m.at<float>(60, 39);
  CHECK(edge_outside > 0.3f);
  CHECK(edge_outside < 7.7f);
  // Deterministic in the seed.
  const sim::AerialProducts again = sim::render_aerial(box_building_scene(), {}, 0.5, photo, 7);
  const sim::AerialProducts other = sim::render_aerial(box_building_scene(), {}, 0.5, photo, 8);
  CHECK(cv::norm(a.dem_m, again.dem_m, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(a.dem_m, other.dem_m, cv::NORM_INF) > 0.01);
}

// How the aerial labels and heights agree with a vertical Embree ray at each pixel centre:
// overall fractions, and per class the pixels the ray sees (reference), the renderer draws, and
// both agree on.
struct Agreement {
  double labels = 0.0, heights = 0.0;  // fractions of all pixels
  std::array<int, sim::kNumSemanticClasses> reference{}, rendered{}, both{};
  double recall(int c) const {
    return reference[c] > 0 ? double(both[c]) / double(reference[c]) : 0.0;
  }
  double precision(int c) const {
    return rendered[c] > 0 ? double(both[c]) / double(rendered[c]) : 0.0;
  }
};

static Agreement raycast_agreement(const sim::FlatScene& scene, const sim::AerialProducts& a) {
  const sim::Raycaster raycaster(scene);
  Agreement out;
  int agree = 0, height_agree = 0;
  for (int r = 0; r < a.grid.height_px; ++r) {
    for (int c = 0; c < a.grid.width_px; ++c) {
      const Eigen::Vector2d xy = a.grid.pixel_centre(c, r);
      const auto hit = raycaster.intersect(Eigen::Vector3f(float(xy.x()), float(xy.y()), 100.0f),
                                           -Eigen::Vector3f::UnitZ(), 200.0f);
      const int expected = hit ? static_cast<int>(raycaster.triangle_class(hit->triangle)) : 0;
      const int label = a.labels.at<std::uint8_t>(r, c);
      agree += label == expected;
      ++out.reference[static_cast<std::size_t>(expected)];
      if (label < sim::kNumSemanticClasses) ++out.rendered[static_cast<std::size_t>(label)];
      if (label == expected) ++out.both[static_cast<std::size_t>(expected)];
      const float z = hit ? 100.0f - hit->range_m : 0.0f;
      height_agree += std::abs(a.dem_m.at<float>(r, c) - z) < 0.01f;
    }
  }
  const double n = double(a.grid.width_px) * a.grid.height_px;
  out.labels = agree / n;
  out.heights = height_agree / n;
  return out;
}

// Per class: of the pixels the ray sees as the class, and of those the renderer draws as it, at
// least `min_fraction` agree; for every class of at least `min_pixels` reference pixels.
static void check_classes_agree(const Agreement& g, double min_fraction, int min_pixels) {
  for (int c = 0; c < sim::kNumSemanticClasses; ++c) {
    CAPTURE(sim::class_info(static_cast<SemanticClass>(c)).name, g.reference[c], g.rendered[c],
            g.both[c]);
    if (g.reference[c] < min_pixels) {
      CHECK(g.rendered[c] < 2 * min_pixels);  // a class the ray barely sees is barely drawn
      continue;
    }
    CHECK(g.recall(c) >= min_fraction);
    CHECK(g.precision(c) >= min_fraction);
  }
}

// The scene's exact aerial products (no photogrammetric DEM model) at 0.34 m/px and their
// agreement with the raycast, whose labels and heights must agree at >= 99 % of all pixels.
struct ExactAerial {
  sim::AerialProducts products;
  Agreement agreement;
};
static ExactAerial exact_aerial_agreement(const sim::FlatScene& scene) {
  sim::DemConfig exact;
  exact.photogrammetric = false;
  ExactAerial out;
  out.products = sim::render_aerial(scene, {}, 0.34, exact, 1);
  out.agreement = raycast_agreement(scene, out.products);
  CHECK(out.agreement.labels >= 0.99);
  CHECK(out.agreement.heights >= 0.99);
  return out;
}

TEST_CASE("Aerial labels agree with an Embree top-down raycast (analytic town)", "[renderer]") {
  const auto [a, g] = exact_aerial_agreement(small_town_scene());
  check_classes_agree(g, 0.98, 50);
  CHECK(cv::countNonZero(a.labels == static_cast<int>(SemanticClass::kTreeCanopy)) > 200);
  CHECK(cv::countNonZero(a.labels == static_cast<int>(SemanticClass::kVehicle)) > 50);
}

TEST_CASE("Aerial labels agree with an Embree top-down raycast (generated site)", "[renderer]") {
  sim::SceneGeneratorConfig config;
  config.size_m = 100.0f;
  config.seed = 3;
  const auto [a, g] = exact_aerial_agreement(sim::flatten(sim::generate_scene(config).scene));
  for (const SemanticClass c :
       {SemanticClass::kRoad, SemanticClass::kBuilding, SemanticClass::kTreeCanopy}) {
    CHECK(cv::countNonZero(a.labels == static_cast<int>(c)) > 500);
  }
  // Per class, so that a small class drawn wrong (containers, cars: under 1 % of the pixels)
  // cannot hide in the overall fraction.
  for (const SemanticClass c :
       {SemanticClass::kVehicle, SemanticClass::kObstacle, SemanticClass::kShrub}) {
    CHECK(g.reference[static_cast<std::size_t>(c)] > 60);
  }
  check_classes_agree(g, 0.98, 50);
}

TEST_CASE("Ortho of a sub-grid equals the crop of the full grid", "[renderer]") {
  sim::Renderer renderer(small_town_scene(), {});
  const sim::AerialGrid full = sim::AerialGrid::covering(
      Eigen::AlignedBox2f(Eigen::Vector2f::Constant(-30), Eigen::Vector2f::Constant(30)), 0.5);
  sim::AerialGrid part = full;
  part.origin_x_m += 17 * full.resolution_m;
  part.origin_y_m -= 23 * full.resolution_m;
  part.width_px = 50;
  part.height_px = 40;
  const sim::Renderer::Ortho a = renderer.render_ortho(full);
  const sim::Renderer::Ortho b = renderer.render_ortho(part);
  const cv::Rect roi(17, 23, 50, 40);
  CHECK(cv::countNonZero(a.labels(roi) != b.labels) <= 2);
  CHECK(cv::norm(a.height_m(roi), b.height_m, cv::NORM_L1) / roi.area() < 0.05);
}

TEST_CASE("Ortho wider than one tile is rendered in tiles without seams", "[renderer]") {
  sim::Renderer renderer(box_building_scene(), {});
  sim::AerialGrid
      strip;  // 4800 px across 60 m (tiles are at most 4096 px), 2 rows through the roof
  strip.resolution_m = 0.0125;
  strip.origin_x_m = -30.0;
  strip.origin_y_m = 0.0125;
  strip.width_px = 4800;
  strip.height_px = 2;
  const sim::Renderer::Ortho o = renderer.render_ortho(strip);
  int wrong = 0;
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < strip.width_px; ++c) {
      const double x = strip.pixel_centre(c, r).x();
      const bool roof = x > -10.0 && x < 10.0;
      const int expected =
          static_cast<int>(roof ? SemanticClass::kBuilding : SemanticClass::kGrass);
      wrong += o.labels.at<std::uint8_t>(r, c) != expected;
      wrong += std::abs(o.height_m.at<float>(r, c) - (roof ? 8.0f : 0.0f)) > 1e-3f;
    }
  }
  CHECK(wrong == 0);
  const cv::Scalar left = cv::mean(o.rgb(cv::Rect(3800, 0, 296, 2))),
                   right = cv::mean(o.rgb(cv::Rect(4096, 0, 296, 2)));
  CHECK(std::abs(left[1] - right[1]) < 25.0);  // grass on both sides of the tile seam
}

TEST_CASE("Camera depth and label of a wall at a known distance", "[renderer]") {
  sim::Scene s;
  add_ground(s.static_mesh, -40, -40, 40, 40, kGrass);
  add_box(s.static_mesh, {-30, 10, 0}, {30, 11, 5}, kRoof);  // south face at y = 10, 5 m high
  const sim::FlatScene scene = finish(s, 40);
  sim::Renderer renderer(scene, {});
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(64, 48, 90.0);
  CHECK(cam.fx_px == Approx(32.0));
  CHECK(cam.cx_px == Approx(31.5));
  const sim::CameraImage img = renderer.render_camera(camera_looking_north(1.5), cam);
  REQUIRE(img.rgb.type() == CV_8UC3);
  REQUIRE(img.depth_m.type() == CV_32F);
  // Every pixel seeing the wall has z-depth 10 m (the wall is perpendicular to the optical axis).
  CHECK(img.depth_m.at<float>(24, 32) == Approx(10.0f).epsilon(0.01));
  CHECK(img.depth_m.at<float>(20, 5) == Approx(10.0f).epsilon(0.01));
  CHECK(img.labels.at<std::uint8_t>(24, 32) == static_cast<int>(SemanticClass::kBuilding));
  // The bottom row sees grass: z-depth = height · fy / (v − cy).
  const double v = 47.0;
  CHECK(img.labels.at<std::uint8_t>(47, 32) == static_cast<int>(SemanticClass::kGrass));
  CHECK(img.depth_m.at<float>(47, 32) == Approx(1.5 * cam.fy_px / (v - cam.cy_px)).epsilon(0.01));
  // The rows above the 5 m wall (v < cy − 3.5·fy/10 = 12.3) are sky: label 0, depth 0.
  CHECK(img.labels.at<std::uint8_t>(0, 32) == 0);
  CHECK(img.depth_m.at<float>(0, 32) == 0.0f);
  const cv::Vec3b sky = img.rgb.at<cv::Vec3b>(0, 32);
  CHECK(sky[0] > sky[2]);  // blue sky (BGR)
}

TEST_CASE("A projected 3D point lands on the pixel that sees it", "[renderer]") {
  sim::Scene s;
  add_ground(s.static_mesh, -40, -40, 40, 40, kGrass);
  add_box(s.static_mesh, {-30, 20, 0}, {30, 21, 15}, kRoof);
  add_box(s.static_mesh, {-3.5f, 8.0f, 2.0f}, {-2.5f, 9.0f, 3.0f}, kCar);  // up and to the left
  const sim::FlatScene scene = finish(s, 40);
  sim::Renderer renderer(scene, {});
  sim::PinholeCamera cam;  // off-centre principal point, non-square pixels
  cam.width_px = 96;
  cam.height_px = 64;
  cam.fx_px = 60;
  cam.fy_px = 55;
  cam.cx_px = 40.0;
  cam.cy_px = 36.0;
  Eigen::Isometry3d T_world_camera = camera_looking_north(1.5);
  T_world_camera.translation().x() = 0.5;
  const sim::CameraImage img = renderer.render_camera(T_world_camera, cam);
  const Eigen::Vector3d p_world(-3.0, 8.0, 2.5);  // centre of the box's south face
  const Eigen::Vector3d p_cam = T_world_camera.inverse() * p_world;
  const double u = cam.fx_px * p_cam.x() / p_cam.z() + cam.cx_px;
  const double v = cam.fy_px * p_cam.y() / p_cam.z() + cam.cy_px;
  const int c = static_cast<int>(std::lround(u)), r = static_cast<int>(std::lround(v));
  REQUIRE(c >= 0);
  REQUIRE(r >= 0);
  CHECK(img.labels.at<std::uint8_t>(r, c) == static_cast<int>(SemanticClass::kVehicle));
  CHECK(img.depth_m.at<float>(r, c) == Approx(p_cam.z()).epsilon(0.01));
  // Points 0.2 m (1.5 px) inside the south face's corners see the box; points 0.2 m beside it see
  // the wall.
  auto label_at = [&](const Eigen::Vector3d& q_world) {
    const Eigen::Vector3d q = T_world_camera.inverse() * q_world;
    const int qc = static_cast<int>(std::lround(cam.fx_px * q.x() / q.z() + cam.cx_px));
    const int qr = static_cast<int>(std::lround(cam.fy_px * q.y() / q.z() + cam.cy_px));
    return static_cast<SemanticClass>(img.labels.at<std::uint8_t>(qr, qc));
  };
  for (const double x : {-3.3, -2.7}) {
    for (const double z : {2.2, 2.8}) CHECK(label_at({x, 8.0, z}) == SemanticClass::kVehicle);
  }
  CHECK(label_at({-3.7, 8.0, 2.5}) == SemanticClass::kBuilding);  // west of the box
  CHECK(label_at({-3.0, 8.0, 3.2}) == SemanticClass::kBuilding);  // above the box
}

// A crown like the scene generator's: a UV ellipsoid of `segments` × `rings`, counter-clockwise
// seen from outside.
static void add_crown(sim::Mesh& mesh, const Eigen::Vector3f& centre, const Eigen::Vector3f& radii,
                      int segments, int rings, const sim::Material& m) {
  const int base = static_cast<int>(mesh.vertices.size());
  const float pi = ugvreg::kPiF;
  mesh.vertices.push_back(centre + Eigen::Vector3f(0, 0, radii.z()));
  for (int r = 1; r < rings; ++r) {
    for (int k = 0; k < segments; ++k) {
      const float polar = pi * float(r) / float(rings),
                  azimuth = 2.0f * pi * float(k) / float(segments);
      const Eigen::Vector3f unit(std::sin(polar) * std::cos(azimuth),
                                 std::sin(polar) * std::sin(azimuth), std::cos(polar));
      mesh.vertices.push_back(centre + radii.cwiseProduct(unit));
    }
  }
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(centre - Eigen::Vector3f(0, 0, radii.z()));
  auto at = [&](int r, int k) { return base + 1 + r * segments + k % segments; };
  const std::uint16_t mi = mesh.material_index(m);
  for (int k = 0; k < segments; ++k) {
    mesh.triangles.emplace_back(base, at(0, k), at(0, k + 1));
    mesh.triangles.emplace_back(bottom, at(rings - 2, k + 1), at(rings - 2, k));
    for (int r = 0; r + 2 < rings; ++r) {
      mesh.triangles.emplace_back(at(r, k), at(r + 1, k), at(r + 1, k + 1));
      mesh.triangles.emplace_back(at(r, k), at(r + 1, k + 1), at(r, k + 1));
    }
  }
  mesh.triangle_material.resize(mesh.triangles.size(), mi);
}

// A horizontal camera at `eye` looking towards `target` (x_cam right, y_cam down).
static Eigen::Isometry3d camera_towards(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d forward =
      Eigen::Vector3d(target.x() - eye.x(), target.y() - eye.y(), 0.0).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) << forward.y(), -forward.x(), 0.0;
  T.linear().col(1) << 0.0, 0.0, -1.0;
  T.linear().col(2) = forward;
  T.translation() = eye;
  return T;
}

// The class an Embree ray through each pixel centre hits (0 = nothing): the full geometry.
static cv::Mat raycast_labels(const sim::FlatScene& scene, const Eigen::Isometry3d& T_world_camera,
                              const sim::PinholeCamera& cam) {
  const sim::Raycaster raycaster(scene);
  cv::Mat labels(cam.height_px, cam.width_px, CV_8U);
  for (int v = 0; v < cam.height_px; ++v) {
    for (int u = 0; u < cam.width_px; ++u) {
      const Eigen::Vector3d ray_cam((u - cam.cx_px) / cam.fx_px, (v - cam.cy_px) / cam.fy_px, 1.0);
      const Eigen::Vector3f dir = (T_world_camera.linear() * ray_cam.normalized()).cast<float>();
      const auto hit =
          raycaster.intersect(T_world_camera.translation().cast<float>(), dir, 1000.0f);
      labels.at<std::uint8_t>(v, u) =
          hit ? static_cast<std::uint8_t>(raycaster.triangle_class(hit->triangle)) : 0;
    }
  }
  return labels;
}

TEST_CASE("Far crowns keep the full mesh's footprint, and near crowns are drawn exactly",
          "[renderer]") {
  // A generator-sized crown (24 × 16 UV ellipsoid, 3 m × 3 m × 2.4 m): beyond 35 m the camera draws
  // it vertex-clustered, so its label footprint is compared with Embree rays through the full mesh.
  sim::Scene s;
  add_ground(s.static_mesh, -100, -100, 100, 100, kGrass);
  add_crown(s.static_mesh, {0, 0, 5}, {3, 3, 2.4f}, 24, 16, kCanopy);
  add_box(s.static_mesh, {-0.2f, -0.2f, 0}, {0.2f, 0.2f, 2.8f}, kTrunk);
  const sim::FlatScene scene = finish(s, 100);
  sim::Renderer renderer(scene, {});
  const auto canopy = [](const cv::Mat& labels) {
    return labels == static_cast<int>(SemanticClass::kTreeCanopy);
  };
  struct View {
    double distance_m, hfov_deg, min_iou;
  };
  for (const View view : {View{10.0, 90.0, 0.99}, View{60.0, 20.0, 0.95}}) {
    const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(160, 120, view.hfov_deg);
    const Eigen::Isometry3d T =
        camera_towards({view.distance_m * 0.6, -view.distance_m * 0.8, 5.0}, {0, 0, 5});
    const cv::Mat rendered = canopy(renderer.render_camera(T, cam).labels),
                  traced = canopy(raycast_labels(scene, T, cam));
    CAPTURE(view.distance_m);
    REQUIRE(cv::countNonZero(traced) > 1000);  // ~45 px across
    const double iou =
        double(cv::countNonZero(rendered & traced)) / double(cv::countNonZero(rendered | traced));
    CHECK(iou >= view.min_iou);
    const cv::Rect a = cv::boundingRect(rendered), b = cv::boundingRect(traced);
    CHECK(std::abs(a.x - b.x) <= 1);
    CHECK(std::abs(a.y - b.y) <= 1);
    CHECK(std::abs(a.br().x - b.br().x) <= 1);
    CHECK(std::abs(a.br().y - b.br().y) <= 1);
    CHECK(std::abs(cv::countNonZero(rendered) - cv::countNonZero(traced)) <=
          0.02 * cv::countNonZero(traced));
  }
}

TEST_CASE("Camera view: a building's shadow on the ground and on a sunlit wall", "[renderer]") {
  // Sun due south at 45°: box A (x in [-6, -3], y in [0, 2], 6 m) shades the ground north of it and
  // the south wall of B (y = 6) below z = 6 - (6 - 2) = 2 m. The ground's shadow comes from its
  // baked visibility, the sunlit wall's from the shadow map.
  sim::Scene s;
  add_ground(s.static_mesh, -30, -30, 30, 30, kGrass);
  add_box(s.static_mesh, {-6, 0, 0}, {-3, 2, 6}, kRoof);
  add_box(s.static_mesh, {-15, 6, 0}, {15, 10, 10}, kRoof);
  const sim::FlatScene scene = finish(s, 30);
  sim::Appearance sun_south;
  sun_south.sun_azimuth_deg = 180.0f;
  sun_south.sun_elevation_deg = 45.0f;
  sim::Renderer renderer(scene, sun_south);
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(320, 240, 90.0);
  const Eigen::Isometry3d T = camera_towards({6, -4, 1.5}, {-1, 6, 1.5});
  const sim::CameraImage img = renderer.render_camera(T, cam);
  // Mean green over a 3 × 3 patch around the pixel that sees p_world, which must carry `expected`.
  auto green_at = [&](const Eigen::Vector3d& p_world, SemanticClass expected) {
    const Eigen::Vector3d p = T.inverse() * p_world;
    const int u = static_cast<int>(std::lround(cam.fx_px * p.x() / p.z() + cam.cx_px));
    const int v = static_cast<int>(std::lround(cam.fy_px * p.y() / p.z() + cam.cy_px));
    REQUIRE(u >= 1);
    REQUIRE(v >= 1);
    REQUIRE(u + 1 < cam.width_px);
    REQUIRE(v + 1 < cam.height_px);
    CHECK(static_cast<SemanticClass>(img.labels.at<std::uint8_t>(v, u)) == expected);
    return cv::mean(img.rgb(cv::Rect(u - 1, v - 1, 3, 3)))[1];
  };
  const double ground_shadow = green_at({-4.5, 4.0, 0.0}, SemanticClass::kGrass);
  const double ground_lit = green_at({3.0, 4.0, 0.0}, SemanticClass::kGrass);
  const double wall_shadow = green_at({-4.5, 6.0, 0.6}, SemanticClass::kBuilding);
  const double wall_lit_beside = green_at({1.0, 6.0, 0.6}, SemanticClass::kBuilding);
  const double wall_lit_above = green_at({-4.5, 6.0, 3.0}, SemanticClass::kBuilding);
  CHECK(ground_shadow < 0.7 * ground_lit);
  CHECK(wall_shadow < 0.7 * wall_lit_beside);
  CHECK(wall_shadow < 0.7 * wall_lit_above);
}

TEST_CASE("Winter changes colours, never labels or depth", "[renderer]") {
  const sim::FlatScene scene = small_town_scene();
  sim::Appearance winter;
  winter.season = sim::Season::kWinter;
  winter.overcast = 0.4f;
  sim::DemConfig exact;
  exact.photogrammetric = false;
  const sim::AerialProducts s = sim::render_aerial(scene, {}, 0.5, exact, 1);
  const sim::AerialProducts w = sim::render_aerial(scene, winter, 0.5, exact, 1);
  CHECK(cv::countNonZero(s.labels != w.labels) == 0);
  CHECK(cv::norm(s.dem_m, w.dem_m, cv::NORM_INF) == 0.0);
  const cv::Mat grass = s.labels == static_cast<int>(SemanticClass::kGrass);
  const cv::Mat canopy = s.labels == static_cast<int>(SemanticClass::kTreeCanopy);
  CHECK(mean_abs_diff(s.orthophoto, w.orthophoto, grass) > 15.0);
  CHECK(mean_abs_diff(s.orthophoto, w.orthophoto, canopy) > 15.0);
  // Camera: same labels and depth, different colours.
  sim::Renderer rs(scene, {}), rw(scene, winter);
  Eigen::Isometry3d T = camera_looking_north(1.5);
  T.linear() = Eigen::AngleAxisd(-2.5, Eigen::Vector3d::UnitZ()) * T.linear();  // towards the tree
  T.translation() << 5.0, 0.0, 1.5;
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(80, 64, 90.0);
  const sim::CameraImage cs = rs.render_camera(T, cam), cw = rw.render_camera(T, cam);
  CHECK(cv::countNonZero(cs.labels != cw.labels) == 0);
  CHECK(cv::norm(cs.depth_m, cw.depth_m, cv::NORM_INF) == 0.0);
  const cv::Mat cam_canopy = cs.labels == static_cast<int>(SemanticClass::kTreeCanopy);
  REQUIRE(cv::countNonZero(cam_canopy) > 30);
  CHECK(mean_abs_diff(cs.rgb, cw.rgb, cam_canopy) > 15.0);
}

TEST_CASE("Autumn turns the canopy orange, grass stays green", "[renderer]") {
  const sim::FlatScene scene = small_town_scene();
  sim::Appearance autumn;
  autumn.season = sim::Season::kAutumn;
  sim::Renderer r(scene, autumn);
  const sim::Renderer::Ortho o = r.render_ortho(sim::AerialGrid::covering(scene.bounds_m, 0.5));
  const cv::Scalar canopy =
      cv::mean(o.rgb, o.labels == static_cast<int>(SemanticClass::kTreeCanopy));
  const cv::Scalar grass = cv::mean(o.rgb, o.labels == static_cast<int>(SemanticClass::kGrass));
  CHECK(canopy[2] > canopy[1]);  // red > green (BGR)
  CHECK(grass[1] > grass[2]);
}

TEST_CASE("Shadows fall away from the sun and vanish when overcast", "[renderer]") {
  const sim::FlatScene scene = box_building_scene();  // roof 8 m high, y in [-5, 5]
  sim::Appearance sun_south;
  sun_south.sun_azimuth_deg = 180.0f;  // the shadow falls north, 8 m long at 45°
  sim::Appearance overcast = sun_south;
  overcast.overcast = 1.0f;
  const sim::AerialGrid grid = sim::AerialGrid::covering(scene.bounds_m, 0.5);
  sim::Renderer clear_sky(scene, sun_south), cloudy(scene, overcast);
  const cv::Mat a = clear_sky.render_ortho(grid).rgb, b = cloudy.render_ortho(grid).rgb;
  // Grass north of the building (y in [6, 12], rows 36..47) vs south of it (y in [-12, -6]).
  const cv::Rect north(44, 36, 32, 12), south(44, 72, 32, 12);
  const double shadowed = cv::mean(a(north))[1], lit = cv::mean(a(south))[1];
  CHECK(shadowed < 0.7 * lit);
  CHECK(std::abs(cv::mean(b(north))[1] - cv::mean(b(south))[1]) < 0.1 * cv::mean(b(south))[1]);
}

TEST_CASE("Rendering is deterministic", "[renderer]") {
  // Tolerance: llvmpipe is bit-exact run to run on one CPU; ±1 LSB allowed for other CPU models.
  const sim::FlatScene scene = small_town_scene();
  sim::Renderer r1(scene, {}), r2(scene, {});
  const sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(80, 64, 90.0);
  const sim::CameraImage a = r1.render_camera(camera_looking_north(1.5), cam);
  const sim::CameraImage b = r2.render_camera(camera_looking_north(1.5), cam);
  const sim::CameraImage c = r1.render_camera(camera_looking_north(1.5), cam);
  CHECK(cv::norm(a.rgb, b.rgb, cv::NORM_INF) <= 1.0);
  CHECK(cv::norm(a.rgb, c.rgb, cv::NORM_INF) <= 1.0);
  CHECK(cv::countNonZero(a.labels != b.labels) == 0);
  CHECK(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF) == 0.0);
  sim::Appearance seeded;
  seeded.texture_seed = 99;
  sim::Renderer r3(scene, seeded);
  const sim::CameraImage d = r3.render_camera(camera_looking_north(1.5), cam);
  CHECK(cv::norm(a.rgb, d.rgb, cv::NORM_L1) > 0.0);  // the texture seed changes the textures
  CHECK(cv::countNonZero(a.labels != d.labels) == 0);
}

TEST_CASE("Invalid appearance, DEM config and camera are rejected", "[renderer]") {
  std::string why;
  CHECK(sim::Appearance{}.IsValid(&why));
  sim::Appearance a;
  a.sun_elevation_deg = 0.0f;
  CHECK_FALSE(a.IsValid(&why));
  CHECK(why.find("sun_elevation_deg") != std::string::npos);
  a = {};
  a.sun_azimuth_deg = std::nanf("");
  CHECK_FALSE(a.IsValid(nullptr));
  a = {};
  a.overcast = 1.5f;
  CHECK_FALSE(a.IsValid(&why));
  a = {};
  a.colour_gain.y() = 0.0f;
  CHECK_FALSE(a.IsValid(&why));
  a = {};
  a.season = static_cast<sim::Season>(7);
  CHECK_FALSE(a.IsValid(&why));
  CHECK_THROWS_AS(sim::Renderer(box_building_scene(), a), ugvreg::ConfigError);
  CHECK_THROWS_WITH(sim::Renderer(box_building_scene(), a),
                    "Renderer: invalid Appearance: unknown season");

  sim::DemConfig d;
  CHECK(d.IsValid(&why));
  d.hole_fraction = 0.5f;
  CHECK_FALSE(d.IsValid(&why));
  d = {};
  d.noise_sigma_m = -1.0f;
  CHECK_FALSE(d.IsValid(&why));
  CHECK_THROWS_AS(sim::render_aerial(box_building_scene(), {}, 0.5, d, 1), std::invalid_argument);
  CHECK_THROWS_AS(sim::render_aerial(box_building_scene(), {}, 0.0, {}, 1), std::invalid_argument);

  sim::Renderer r(box_building_scene(), {});
  sim::PinholeCamera cam = sim::PinholeCamera::from_hfov(32, 24, 90.0);
  cam.fx_px = std::nan("");
  CHECK_THROWS_AS(r.render_camera(Eigen::Isometry3d::Identity(), cam), ugvreg::ConfigError);
  sim::AerialGrid g;
  CHECK_THROWS_AS(r.render_ortho(g), ugvreg::ConfigError);
}

TEST_CASE("Aerial overview places the three products side by side", "[renderer]") {
  const sim::AerialProducts a = sim::render_aerial(box_building_scene(), {}, 1.0, {}, 1);
  const cv::Mat overview = sim::aerial_overview(a);
  CHECK(overview.type() == CV_8UC3);
  CHECK(overview.rows == a.orthophoto.rows);
  CHECK(overview.cols == 3 * a.orthophoto.cols + 8);
  // The label panel shows the building in its class colour (BGR).
  const sim::ClassInfo& b = sim::class_info(SemanticClass::kBuilding);
  const cv::Vec3b px = overview.at<cv::Vec3b>(30, 2 * a.orthophoto.cols + 8 + 30);
  CHECK(px == cv::Vec3b(b.b, b.g, b.r));
}
