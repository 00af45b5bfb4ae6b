// Rigs, overlap and the sensor models of the foundation, in memory.
#include <gtest/gtest.h>

#include <cmath>

#include "synthreg/error.hpp"
#include "synthreg/generator/generate.hpp"
#include "synthreg/generator/overlap.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/noise/gaussian.hpp"
#include "synthreg/pose_io.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {
const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};
}

TEST(Overlap, TranslatedViewsOfAPlaneMatchTheFrustumAlgebra) {
  // Both cameras look down +z at the plane z = 2; the target is shifted by (tx, ty). A source
  // pixel u lands on target pixel u - fx·tx/z, so the seen fraction is (1 - Δu/W)(1 - Δv/H).
  const Scene scene = test::make_plane_scene(2.0, 20.0);
  const RayCaster caster(scene, 2);
  for (const auto& [tx, ty] : {std::pair{0.5, 0.0}, {0.3, 0.2}, {-0.8, 0.4}, {0.0, 0.0}}) {
    const Mat4d A = Mat4d::Identity();
    const Mat4d B = make_pose(Mat3d::Identity(), Vec3d(tx, ty, 0.0));
    const Frame fa = caster.render(kVga, A), fb = caster.render(kVga, B);
    const double du = kVga.fx * std::abs(tx) / 2.0, dv = kVga.fy * std::abs(ty) / 2.0;
    const double expected = (1.0 - du / kVga.width) * (1.0 - dv / kVga.height);
    const double got = view_overlap(kVga, fa.depth, A, fb.depth, B);
    EXPECT_NEAR(got, expected, 0.01 * expected) << tx << "," << ty;
    // And the reverse direction is symmetric for a pure translation of a fronto-parallel plane.
    EXPECT_NEAR(view_overlap(kVga, fb.depth, B, fa.depth, A), expected, 0.01 * expected);
  }
}

TEST(Overlap, OccludedPointsDoNotCount) {
  // A small occluder in front of the plane, seen only by the target: source pixels behind it
  // are hidden from the target, so the overlap drops below the frustum value.
  Scene scene = test::make_plane_scene(2.0, 20.0);
  scene.spheres.push_back({Vec3f(0.6f, 0.f, 1.0f), 0.3f, -1, 2});
  scene.instance_names.push_back("occluder");
  const RayCaster caster(scene, 2);
  const Mat4d A = Mat4d::Identity();
  const Mat4d B = make_pose(Mat3d::Identity(), Vec3d(0.6, 0.0, 0.0));
  const Frame fa = caster.render(kVga, A), fb = caster.render(kVga, B);
  const double plane_only = (1.0 - kVga.fx * 0.6 / 2.0 / kVga.width);
  EXPECT_LT(view_overlap(kVga, fa.depth, A, fb.depth, B), plane_only - 0.05);
}

TEST(Rig, RingLooksAtTheCentreFromOutsideAnObject) {
  const Scene scene = test::make_sphere_scene(Vec3d(1, 2, 3), 0.5, 20, 40);
  const RayCaster caster(scene, 1);
  RigSpec spec;
  spec.views = 12;
  const Rig rig = make_rig(spec, caster, kVga, 0);
  ASSERT_EQ(rig.T_world_camera.size(), 12u);
  const Vec3d c = scene.bounds().center();
  for (const Mat4d& T : rig.T_world_camera) {
    const Vec3d eye = T.topRightCorner<3, 1>();
    const Vec3d axis = T.block<3, 1>(0, 2);
    EXPECT_LT((axis - (c - eye).normalized()).norm(), 1e-9);  // optical axis through the centre
    EXPECT_GT((eye - c).norm(), 0.5);                          // outside the object
    EXPECT_NEAR((T.topLeftCorner<3, 3>().determinant()), 1.0, 1e-12);
    // The object fills the view: its bounding sphere just fits the vertical field of view.
    const Frame f = caster.render(kVga, T);
    std::size_t hit = 0;
    for (float d : f.depth) hit += d > 0.f;
    EXPECT_GT(hit, kVga.pixel_count() / 10);
  }
  const double fitted = scene.bounds().extent().norm() / 2 / std::sin(std::atan2(240.0, 525.0));
  EXPECT_NEAR(rig.description["radius"].get<double>(), fitted, 1e-9);
}

TEST(Rig, RingMovesInsideAnEnclosure) {
  // A closed box room 6 x 3 x 6 m seen from inside: the fitted radius would be outside the
  // walls, so the cameras move inside and every view sees the far wall.
  Scene scene;
  Mesh room;
  room.name = "room";
  room.instance_id = 1;
  const float x = 3.f, y = 1.5f, z = 3.f;
  room.positions = {{-x, -y, -z}, {x, -y, -z}, {x, y, -z}, {-x, y, -z}, {-x, -y, z}, {x, -y, z}, {x, y, z}, {-x, y, z}};
  room.indices = {0, 1, 2, 0, 2, 3, 4, 6, 5, 4, 7, 6, 0, 4, 5, 0, 5, 1, 3, 2, 6, 3, 6, 7, 0, 3, 7, 0, 7, 4, 1, 5, 6, 1, 6, 2};
  scene.meshes.push_back(room);
  scene.instance_names.push_back("room");
  const RayCaster caster(scene, 1);
  RigSpec spec;
  spec.views = 8;
  const Rig rig = make_rig(spec, caster, kVga, 0);
  EXPECT_TRUE(rig.description["inside_enclosure"].get<bool>());
  for (const Mat4d& T : rig.T_world_camera) {
    const Vec3d eye = T.topRightCorner<3, 1>();
    EXPECT_LT(std::abs(eye.x()), x);
    EXPECT_LT(std::abs(eye.z()), z);
    const Frame f = caster.render(kVga, T);
    for (float d : f.depth) ASSERT_GT(d, 0.f);  // walls everywhere
  }
}

TEST(Rig, SphereIsNearUniformAndPathIsSmoothAndSeeded) {
  const Scene scene = test::make_sphere_scene(Vec3d(0, 0, 0), 1.0, 20, 40);
  const RayCaster caster(scene, 1);
  RigSpec spec;
  spec.kind = "sphere";
  spec.views = 50;
  const Rig s = make_rig(spec, caster, kVga, 0);
  Vec3d mean = Vec3d::Zero();
  for (const Mat4d& T : s.T_world_camera) mean += T.topRightCorner<3, 1>().normalized();
  EXPECT_LT((mean / 50.0).norm(), 0.05);  // Fibonacci directions average to ~0

  spec.kind = "path";
  spec.views = 30;
  const Rig p1 = make_rig(spec, caster, kVga, 7), p2 = make_rig(spec, caster, kVga, 7), p3 = make_rig(spec, caster, kVga, 8);
  EXPECT_EQ(p1.T_world_camera, p2.T_world_camera);
  EXPECT_NE(p1.T_world_camera, p3.T_world_camera);
  const double r = p1.description["radius"].get<double>();
  for (std::size_t i = 1; i < p1.T_world_camera.size(); ++i) {
    const double step = (p1.T_world_camera[i].topRightCorner<3, 1>() - p1.T_world_camera[i - 1].topRightCorner<3, 1>()).norm();
    EXPECT_LT(step, 2.0 * 2.0 * M_PI * r / 29.0);  // no jumps: at most twice the mean arc step
  }
}

TEST(Rig, FileRigReadsTumAndLog) {
  test::TempDir dir("rigfile");
  const Scene scene = test::make_plane_scene(2.0, 5.0);
  const RayCaster caster(scene, 1);
  std::vector<Mat4d> poses = {Mat4d::Identity(), make_pose(Mat3d::Identity(), Vec3d(0.1, 0.2, 0.3))};
  write_log(dir / "p.log", poses);
  write_tum(dir / "p.txt", {{0.0, poses[0]}, {1.0, poses[1]}});
  RigSpec spec;
  spec.kind = "file";
  spec.file = dir / "p.log";
  EXPECT_EQ(make_rig(spec, caster, kVga, 0).T_world_camera, poses);
  spec.file = dir / "p.txt";
  EXPECT_EQ(make_rig(spec, caster, kVga, 0).T_world_camera.size(), 2u);
  spec.file = dir / "missing.txt";
  EXPECT_THROW((void)make_rig(spec, caster, kVga, 0), Error);
  spec.kind = "spiral";
  EXPECT_THROW((void)make_rig(spec, caster, kVga, 0), Error);
}

TEST(Sensor, GaussianNoiseHasTheDocumentedSigma) {
  // On a plane at z the residuals of the measurement are N(0, (a + b z^2)^2).
  const Scene scene = test::make_plane_scene(3.0, 50.0);
  const RayCaster caster(scene, 2);
  const auto sensor = make_sensor_model("gaussian", {{"a", "0.002"}, {"b", "0.003"}});
  const CapturedView v = capture_view(caster, *sensor, kVga, Mat4d::Identity(), {}, 11, 0);
  double s = 0, s2 = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < v.exact.size(); ++i) {
    ASSERT_TRUE(v.measured.valid[i]);
    const double r = v.measured.depth[i] - v.exact.depth[i];
    s += r;
    s2 += r * r;
    ++n;
  }
  const double sigma = 0.002 + 0.003 * 9.0;
  const double mean = s / double(n), sd = std::sqrt(s2 / double(n) - mean * mean);
  EXPECT_NEAR(mean, 0.0, 5 * sigma / std::sqrt(double(n)));
  EXPECT_NEAR(sd, sigma, 5 * sigma / std::sqrt(2.0 * double(n)));
  // Same seed and view: the same measurement; another view: different noise.
  const CapturedView again = capture_view(caster, *sensor, kVga, Mat4d::Identity(), {}, 11, 0);
  const CapturedView other = capture_view(caster, *sensor, kVga, Mat4d::Identity(), {}, 11, 1);
  EXPECT_EQ(v.measured.depth, again.measured.depth);
  EXPECT_NE(v.measured.depth, other.measured.depth);
  EXPECT_THROW((void)make_sensor_model("gaussian", {{"sigma", "1"}}), Error);
  EXPECT_THROW((void)make_sensor_model("gaussian", {{"a", "abc"}}), Error);
  EXPECT_THROW((void)make_sensor_model("kinect_v9"), Error);
}

TEST(Capture, MeasurementCloudBackProjectsTheDepth) {
  const Scene scene = test::make_plane_scene(2.0, 50.0);
  const RayCaster caster(scene, 1);
  const auto sensor = make_sensor_model("ideal");
  const PinholeIntrinsics k{64, 48, 50.0, 50.0, 31.5, 23.5};
  const CapturedView v = capture_view(caster, *sensor, k, Mat4d::Identity(), {}, 0, 0);
  const PointCloud c = measurement_cloud(k, v);
  ASSERT_EQ(c.size(), k.pixel_count());
  // Raster order: point i is pixel (i % w, i / w), at z = 2 on its ray.
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Vec3d expected = k.ray_z1(double(i % 64), double(i / 64)) * 2.0;
    ASSERT_LT((c.points[i].cast<double>() - expected).norm(), 1e-6);
    ASSERT_NEAR(c.normals[i].z(), -1.f, 1e-6f);
  }
}
