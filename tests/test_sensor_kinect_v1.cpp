// kinect_v1 against its formulas: disparity grid, Nguyen σ_z (+ quantisation variance),
// projector shadow width from the baseline geometry, grazing/dark/range invalidity,
// determinism, thread independence, colour registration, parameter errors, and its cost.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <numbers>

#include "synthreg/error.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/noise/ideal.hpp"
#include "synthreg/noise/kinect_v1.hpp"
#include "synthreg/raycaster.hpp"
#include "test_support.hpp"

namespace synthreg {
namespace {

const PinholeIntrinsics kK{};  // 640x480, f = 525, c = (319.5, 239.5)

/// Adds the quad p0 p1 p2 p3 (two triangles) as its own mesh with a material of albedo `gray`.
void add_quad(Scene& scene, const Vec3d& p0, const Vec3d& p1, const Vec3d& p2, const Vec3d& p3, float gray = 0.5f) {
  Material material;
  material.name = "m" + std::to_string(scene.materials.size());
  material.base_color = {gray, gray, gray, 1.f};
  scene.materials.push_back(material);
  Mesh mesh;
  mesh.name = "quad" + std::to_string(scene.meshes.size());
  mesh.positions = {p0.cast<float>(), p1.cast<float>(), p2.cast<float>(), p3.cast<float>()};
  mesh.indices = {0, 1, 2, 0, 2, 3};
  mesh.material = static_cast<int>(scene.materials.size()) - 1;
  mesh.instance_id = static_cast<std::uint16_t>(scene.meshes.size() + 1);
  scene.meshes.push_back(std::move(mesh));
  scene.instance_names.push_back("quad");
}

/// A fronto-parallel quad z = const spanning [x0, x1] x [y0, y1].
void add_plane(Scene& scene, double z, double x0, double x1, double y0, double y1, float gray = 0.5f) {
  add_quad(scene, {x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}, gray);
}

struct Capture {
  Frame exact;
  Measurement measured;
};

Capture capture(const Scene& scene, const SensorParams& params = {}, std::uint64_t seed = 1, std::uint32_t view = 0,
                int threads = 0, const Mat4d& T_world_camera = Mat4d::Identity()) {
  const RayCaster caster(scene, threads);
  Capture c;
  c.exact = caster.render(kK, T_world_camera);
  const KinectV1Sensor sensor(params);
  c.measured = sensor.measure(c.exact, SensorContext{caster, kK, T_world_camera, seed, view});
  return c;
}

double incidence(const Frame& f, int u, int v) {
  const Vec3d ray = kK.ray_z1(u, v).normalized();
  return std::acos(std::min(1.0, std::abs(ray.dot(f.normal[f.index(u, v)].cast<double>()))));
}

std::size_t count_valid(const Measurement& m) {
  std::size_t n = 0;
  for (auto x : m.valid) n += x;
  return n;
}

// Every depth on the 1/8-px disparity grid; error std = sqrt(σ_z² + Δ²/12) within 15 %, where
// Δ = z²/(8 f b) is the local depth step of the grid (uniform quantisation error, Sheppard).
TEST(SensorKinectV1, PlaneDisparityGridAndAxialSigma) {
  const KinectV1Sensor reference;
  const double fb = kK.fx * reference.baseline();
  for (const double z : {1.0, 2.0, 3.0}) {
    const Scene scene = test::make_plane_scene(z, 2.0 * z);
    const Capture c = capture(scene, {}, 42, 3);
    double sum = 0, sum2 = 0, expected_var = 0;
    std::size_t n = 0;
    for (int v = 0; v < kK.height; ++v) {
      for (int u = 0; u < kK.width; ++u) {
        const std::size_t i = c.exact.index(u, v);
        if (!c.measured.valid[i]) continue;
        const double zm = c.measured.depth[i];
        const double grid = 8.0 * fb / zm;
        ASSERT_NEAR(grid, std::round(grid), 1e-3) << "z=" << z << " u=" << u << " v=" << v;
        const double e = zm - c.exact.depth[i];
        sum += e;
        sum2 += e * e;
        const double s = KinectV1Sensor::sigma_axial(c.exact.depth[i], incidence(c.exact, u, v));
        const double step = z * z / (8.0 * fb);
        expected_var += s * s + step * step / 12.0;
        ++n;
      }
    }
    ASSERT_GT(n, kK.pixel_count() * 99 / 100) << "z=" << z;
    const double mean = sum / static_cast<double>(n);
    const double measured = std::sqrt(sum2 / static_cast<double>(n) - mean * mean);
    const double expected = std::sqrt(expected_var / static_cast<double>(n));
    std::printf("[kinect_v1] z=%.0f m: error std %.3f mm, expected sqrt(sigma_z^2+step^2/12) %.3f mm "
                "(sigma_z %.3f mm, step %.3f mm), mean %.3f mm, %zu px\n",
                z, 1e3 * measured, 1e3 * expected, 1e3 * KinectV1Sensor::sigma_axial(z, 0.0), 1e3 * z * z / (8.0 * fb),
                1e3 * mean, n);
    EXPECT_NEAR(measured / expected, 1.0, 0.15) << "z=" << z;
  }
}

// With a negligible disparity step the error is the pre-quantisation noise alone: Nguyen's σ_z.
TEST(SensorKinectV1, PlaneAxialSigmaWithoutQuantisation) {
  for (const double z : {1.0, 2.0, 3.0}) {
    const Scene scene = test::make_plane_scene(z, 2.0 * z);
    const Capture c = capture(scene, {{"subpixel", "1e7"}}, 5, 0);
    double sum2 = 0, expected_var = 0;
    std::size_t n = 0;
    for (int v = 0; v < kK.height; ++v) {
      for (int u = 0; u < kK.width; ++u) {
        const std::size_t i = c.exact.index(u, v);
        if (!c.measured.valid[i]) continue;
        const double e = c.measured.depth[i] - c.exact.depth[i];
        sum2 += e * e;
        const double s = KinectV1Sensor::sigma_axial(c.exact.depth[i], incidence(c.exact, u, v));
        expected_var += s * s;
        ++n;
      }
    }
    const double measured = std::sqrt(sum2 / static_cast<double>(n));
    const double expected = std::sqrt(expected_var / static_cast<double>(n));
    std::printf("[kinect_v1] z=%.0f m, no quantisation: error std %.3f mm, Nguyen sigma_z %.3f mm\n", z,
                1e3 * measured, 1e3 * expected);
    EXPECT_NEAR(measured / expected, 1.0, 0.05) << "z=" << z;
  }
}

/// Mean number of invalid pixels per row over the central rows, and of those right of u = cx.
double mean_invalid_per_row(const Measurement& m, double* right_of_edge = nullptr) {
  std::size_t invalid = 0, right = 0, rows = 0;
  for (int v = 120; v < 360; ++v, ++rows) {
    for (int u = 0; u < kK.width; ++u) {
      if (m.valid[static_cast<std::size_t>(v * kK.width + u)]) continue;
      ++invalid;
      if (u > kK.cx) ++right;
    }
  }
  if (right_of_edge) *right_of_edge = static_cast<double>(right) / static_cast<double>(rows);
  return static_cast<double>(invalid) / static_cast<double>(rows);
}

// Projector at +x: a near plane over the right half (x > 0) at z1 in front of a background at z2
// hides from the projector the background points with -b (z2/z1 - 1) < X < 0, which the camera
// sees left of the edge: a band f b (1/z1 - 1/z2) px wide on the side away from the projector.
// A near plane over the left half casts its shadow where the camera cannot see.
TEST(SensorKinectV1, ProjectorShadowWidthAndSide) {
  const double z1 = 1.0, z2 = 2.0;
  const KinectV1Sensor reference;
  const double expected = kK.fx * reference.baseline() * (1.0 / z1 - 1.0 / z2);
  Scene right;
  add_plane(right, z2, -4, 4, -4, 4);
  add_plane(right, z1, 0, 2, -2, 2);
  Scene left;
  add_plane(left, z2, -4, 4, -4, 4);
  add_plane(left, z1, -2, 0, -2, 2);

  double right_of_edge = 0;
  const double exact_width = mean_invalid_per_row(capture(right, {{"lateral_scale", "0"}}).measured, &right_of_edge);
  EXPECT_NEAR(exact_width, expected, 1.0);
  EXPECT_EQ(right_of_edge, 0.0) << "the shadow must lie left of the edge (u = cx), away from the projector";
  // Lateral noise moves the band's borders by ~σ_L = 0.8 px: near-plane pixels next to the edge
  // sometimes sample the shadow (nearest lookup) and go invalid too.
  const double noisy_width = mean_invalid_per_row(capture(right).measured, &right_of_edge);
  EXPECT_NEAR(noisy_width, expected, 2.0);
  EXPECT_LT(right_of_edge, 1.0);
  const double other_side = mean_invalid_per_row(capture(left).measured);
  EXPECT_LT(other_side, 1.0);
  std::printf("[kinect_v1] shadow band: expected %.2f px, measured %.2f px (no lateral noise), %.2f px (with; "
              "%.2f px/row of it right of the edge), mirrored step %.2f px\n",
              expected, exact_width, noisy_width, right_of_edge, other_side);
}

// A plane through (0, 0, 2) whose normal makes 80° with the central ray.
TEST(SensorKinectV1, GrazingIncidenceInvalid) {
  const double a = 80.0 * std::numbers::pi / 180.0;
  const Vec3d c(0, 0, 2), t1(std::cos(a), 0, std::sin(a)), t2(0, 1, 0);
  Scene scene;
  add_quad(scene, c - 2 * t1 - 2 * t2, c + 2 * t1 - 2 * t2, c + 2 * t1 + 2 * t2, c - 2 * t1 + 2 * t2);
  const Capture cap = capture(scene);
  std::size_t at80 = 0, beyond_limit = 0, below70 = 0, below70_valid = 0;
  for (int v = 0; v < kK.height; ++v) {
    for (int u = 0; u < kK.width; ++u) {
      const std::size_t i = cap.exact.index(u, v);
      if (!(cap.exact.depth[i] > 0.5f && cap.exact.depth[i] < 4.f)) continue;
      const double theta = incidence(cap.exact, u, v) * 180.0 / std::numbers::pi;
      if (theta > 75.01) {
        ++beyond_limit;
        EXPECT_EQ(cap.measured.valid[i], 0) << "theta " << theta << " at " << u << "," << v;
      }
      if (std::abs(theta - 80.0) < 0.5) ++at80;
      if (theta < 70.0) {
        ++below70;
        below70_valid += cap.measured.valid[i];
      }
    }
  }
  EXPECT_GT(at80, 1000u);
  EXPECT_EQ(cap.measured.valid[cap.exact.index(320, 240)], 0);
  ASSERT_GT(below70, 1000u);
  EXPECT_GT(static_cast<double>(below70_valid), 0.95 * static_cast<double>(below70));
  std::printf("[kinect_v1] grazing: %zu px within 0.5 deg of 80 deg, %zu px beyond 75 deg all invalid\n", at80,
              beyond_limit);
}

TEST(SensorKinectV1, DarkSurfaceInvalid) {
  Scene dark;
  add_plane(dark, 1.5, -3, 3, -3, 3, 0.01f);
  EXPECT_EQ(count_valid(capture(dark).measured), 0u);
  Scene bright;
  add_plane(bright, 1.5, -3, 3, -3, 3, 0.5f);
  EXPECT_GT(count_valid(capture(bright).measured), kK.pixel_count() * 99 / 100);
}

TEST(SensorKinectV1, OutsideWorkingRangeInvalid) {
  EXPECT_EQ(count_valid(capture(test::make_plane_scene(0.4, 1.0)).measured), 0u);
  EXPECT_EQ(count_valid(capture(test::make_plane_scene(4.9, 10.0)).measured), 0u);
  EXPECT_GT(count_valid(capture(test::make_plane_scene(4.0, 10.0)).measured), kK.pixel_count() * 99 / 100);
  EXPECT_GT(count_valid(capture(test::make_plane_scene(0.6, 1.0)).measured), kK.pixel_count() * 99 / 100);
  // The limits are parameters.
  EXPECT_GT(count_valid(capture(test::make_plane_scene(4.9, 10.0), {{"max_depth", "6"}}).measured), 0u);
}

Scene step_scene_with_sphere() {
  Scene scene = test::make_sphere_scene({-0.3, 0.1, 1.2}, 0.2, 24, 48);
  add_plane(scene, 2.0, -4, 4, -4, 4);
  add_plane(scene, 1.0, 0.1, 2, -2, 2);
  return scene;
}

bool same(const Measurement& a, const Measurement& b) {
  return a.depth == b.depth && a.valid == b.valid && a.color == b.color;
}

TEST(SensorKinectV1, DeterministicPerSeedAndView) {
  const Scene scene = step_scene_with_sphere();
  const Measurement a = capture(scene, {}, 7, 0).measured;
  EXPECT_TRUE(same(a, capture(scene, {}, 7, 0).measured));
  EXPECT_NE(a.depth, capture(scene, {}, 7, 1).measured.depth);
  EXPECT_NE(a.depth, capture(scene, {}, 8, 0).measured.depth);
}

// Steps 4-5 and the colour registration look their quotients up per disparity step; with
// min_depth = 0 there is no table and every pixel divides. No depth here comes near 0.5 m, so
// the two must agree bit for bit (depth, validity and colour).
TEST(SensorKinectV1, DisparityTableEqualsDivision) {
  const Scene scene = step_scene_with_sphere();
  const Mat4d T_world_camera = look_at({0.3, -0.2, -0.5}, {0, 0, 1.5}, {0, -1, 0});
  const Capture table = capture(scene, {}, 13, 1, 0, T_world_camera);
  const Measurement divided = capture(scene, {{"min_depth", "0"}}, 13, 1, 0, T_world_camera).measured;
  EXPECT_GT(count_valid(table.measured), kK.pixel_count() / 2);
  float nearest = 1e9f;
  for (std::size_t i = 0; i < table.exact.size(); ++i)
    if (table.exact.depth[i] > 0.f) nearest = std::min(nearest, table.exact.depth[i]);
  ASSERT_GT(nearest, 0.6f);
  EXPECT_TRUE(same(table.measured, divided));
}

TEST(SensorKinectV1, IndependentOfThreadCount) {
  const Scene scene = step_scene_with_sphere();
  const Mat4d T_world_camera = look_at({0.3, -0.2, -0.5}, {0, 0, 1.5}, {0, -1, 0});
  const Measurement one = capture(scene, {}, 11, 2, 1, T_world_camera).measured;
  const Measurement two = capture(scene, {}, 11, 2, 2, T_world_camera).measured;
  EXPECT_TRUE(same(one, two));
  EXPECT_GT(count_valid(one), kK.pixel_count() / 2);
}

// Colour is a linear ramp in world x (albedo shading), so a correctly registered pixel has the
// colour of its own surface point; sampling the colour image without reprojection would be off
// by f * rgb_offset_x / z = 13 px, i.e. 0.012 in red.
TEST(SensorKinectV1, ColourRegisteredFromOffsetCamera) {
  Scene scene = test::make_plane_scene(1.0, 1.0);
  scene.meshes[0].colors = {{0.f, 0.2f, 0.5f, 1.f}, {1.f, 0.2f, 0.5f, 1.f}, {1.f, 0.2f, 0.5f, 1.f}, {0.f, 0.2f, 0.5f, 1.f}};
  const RayCaster caster(scene);
  RenderOptions options;
  options.shading = Shading::kAlbedo;
  const Frame exact = caster.render(kK, Mat4d::Identity(), options);
  const SensorContext context{caster, kK, Mat4d::Identity(), 3, 0, options};
  const Measurement m = KinectV1Sensor().measure(exact, context);
  const double shift = kK.fx * 0.025 / 1.0;
  double worst = 0;
  std::size_t checked = 0;
  for (int v = 0; v < kK.height; ++v) {
    for (int u = 0; u < kK.width; ++u) {
      const std::size_t i = exact.index(u, v);
      if (u < static_cast<int>(shift) - 1) {
        EXPECT_EQ(m.color[i], Vec3f::Zero()) << "u=" << u << " projects outside the colour camera";
        continue;
      }
      if (!m.valid[i] || u < static_cast<int>(shift) + 2 || u > kK.width - 2) continue;
      const double err = static_cast<double>((m.color[i] - exact.color[i]).cwiseAbs().maxCoeff());
      worst = std::max(worst, err);
      ++checked;
    }
  }
  EXPECT_GT(checked, kK.pixel_count() / 2);
  EXPECT_LT(worst, 2e-3);
  const Measurement from_ir = KinectV1Sensor(SensorParams{{"color_from_ir", "1"}}).measure(exact, context);
  EXPECT_EQ(from_ir.color, exact.color);
  std::printf("[kinect_v1] registered colour: max |error| %.5f over %zu px\n", worst, checked);
}

TEST(SensorKinectV1, ParametersAndErrors) {
  const KinectV1Sensor sensor(SensorParams{{"baseline", "0.08"}});
  EXPECT_EQ(sensor.name(), "kinect_v1");
  const nlohmann::json p = sensor.parameters();
  EXPECT_DOUBLE_EQ(p.at("baseline").get<double>(), 0.08);
  for (const char* key : {"min_depth", "max_depth", "max_incidence_deg", "min_albedo", "subpixel", "lateral_scale",
                          "axial_scale", "edge_threshold", "shadow_epsilon", "rgb_offset_x", "color_from_ir"})
    EXPECT_TRUE(p.contains(key)) << key;
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"baseline_m", "0.1"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"baseline", "abc"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"baseline", "0"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"min_depth", "5"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"max_incidence_deg", "90"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"subpixel", "-1"}}), Error);
  EXPECT_THROW(KinectV1Sensor(SensorParams{{"color_from_ir", "2"}}), Error);
}

}  // namespace
}  // namespace synthreg
