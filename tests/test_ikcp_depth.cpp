// IKCP depth refinement (Algorithm 2) under simulated sensor noise with exact poses: the refined
// depth's RMSE against the exact depth (read_exact_depth) on the pixels both views see must be
// lower than the measured depth's, and no view may get worse by more than 1 %.
#include <gtest/gtest.h>

#include <cmath>

#include "synthreg/color.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/depth_refine.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::reg;

namespace {

struct Rmse {
  double input = 0.0, refined = 0.0;
  std::size_t pixels = 0;
};

/// RMSE over pixels valid in the measurement and the exact depth whose refined value changed
/// or could have (every valid pixel is counted: unchanged pixels count with their input error).
Rmse depth_rmse(const std::vector<float>& measured, const std::vector<float>& refined, const std::vector<float>& exact,
                const std::vector<std::uint8_t>& overlap) {
  Rmse r;
  for (std::size_t i = 0; i < measured.size(); ++i) {
    if (!(measured[i] > 0.f) || !(exact[i] > 0.f) || !overlap[i]) continue;
    const double a = measured[i] - exact[i], b = refined[i] - exact[i];
    if (std::abs(a) > 0.1) continue;  // a flying pixel or mixed return is no depth error to refine
    r.input += a * a;
    r.refined += b * b;
    ++r.pixels;
  }
  r.input = std::sqrt(r.input / static_cast<double>(r.pixels));
  r.refined = std::sqrt(r.refined / static_cast<double>(r.pixels));
  return r;
}

void check_sensor(const std::string& sensor) {
  test::TempDir dir("ikcp_depth_" + sensor);
  const fs::path room = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";
  const std::string cmd = std::string(SYNTHREG_SYNTHGEN) + " " + room.string() + " -q --views 8 --width 160 --height 120 --sensor " +
                          sensor + " -o " + (dir / "ds").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Dataset ds = open_dataset(dir / "ds");
  std::vector<DepthView> views(2);
  std::vector<std::vector<float>> exact(2);
  for (std::size_t v = 0; v < 2; ++v) {
    views[v].measured = read_measured_depth(ds, v);
    views[v].depth = views[v].measured;
    const std::vector<std::uint8_t> rgb = read_color(ds, v);
    views[v].color.resize(views[v].measured.size());
    for (std::size_t i = 0; i < views[v].color.size(); ++i)
      views[v].color[i] = Vec3f(srgb8_to_linear(rgb[3 * i]), srgb8_to_linear(rgb[3 * i + 1]), srgb8_to_linear(rgb[3 * i + 2]));
    views[v].T_world_camera = ds.views[v].T_world_camera;  // exact poses
    exact[v] = read_exact_depth(ds, v);
  }
  const DepthNoise noise = dataset_depth_noise(ds);
  const DepthRefineOptions options = depth_refine_options("ikcp_k10", {});
  refine_depths(views, ds.intrinsics, noise, options);
  // Overlap: pixels whose exact point is within 1 cm of the other view's exact surface,
  // computed here from the exact depth (independent of the method's own matching).
  for (std::size_t v = 0; v < 2; ++v) {
    const std::size_t o = 1 - v;
    DepthView exact_other;
    exact_other.measured = exact_other.depth = exact[o];
    exact_other.T_world_camera = views[o].T_world_camera;
    const Cloud other = transformed(cloud_from_depth(exact[o], {}, ds.intrinsics, noise), exact_other.T_world_camera);
    const KdTree tree(other.points);
    std::vector<std::uint8_t> overlap(exact[v].size(), 0);
    for (int y = 0; y < ds.intrinsics.height; ++y)
      for (int x = 0; x < ds.intrinsics.width; ++x) {
        const std::size_t i = static_cast<std::size_t>(y * ds.intrinsics.width + x);
        if (!(exact[v][i] > 0.f)) continue;
        const Mat4d& T = views[v].T_world_camera;
        const Vec3d p = T.topLeftCorner<3, 3>() * (exact[v][i] * ds.intrinsics.ray_z1(x, y)) + T.topRightCorner<3, 1>();
        std::size_t j = 0;
        double d2 = 0;
        overlap[i] = tree.nearest(p, j, d2) && d2 < 1e-4;
      }
    const Rmse r = depth_rmse(views[v].measured, views[v].depth, exact[v], overlap);
    std::printf("[ %s view %zu ] overlapping pixels %zu: depth RMSE %.3f mm -> %.3f mm\n", sensor.c_str(), v, r.pixels,
                1e3 * r.input, 1e3 * r.refined);
    ASSERT_GT(r.pixels, 500u);
    EXPECT_LT(r.refined, r.input) << sensor << " view " << v;
    EXPECT_LT(r.refined, 1.01 * r.input) << sensor << " view " << v;
  }
}

}  // namespace

TEST(IkcpDepth, RefinementLowersDepthErrorUnderTof) { check_sensor("tof"); }
TEST(IkcpDepth, RefinementLowersDepthErrorUnderKinectV1) { check_sensor("kinect_v1"); }
