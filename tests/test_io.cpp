// File formats and small utilities: poses, PLY, RNG, colour, intrinsics presets.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "synthreg/camera.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/rng.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {
Mat4d some_pose(double a) {
  return make_pose(Eigen::AngleAxisd(a, Vec3d(1, 2, 3).normalized()).toRotationMatrix(), Vec3d(a, -2 * a, 0.5));
}
void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }
}  // namespace

TEST(PoseIo, TumAndLogRoundTripExactly) {
  test::TempDir dir("poseio");
  std::vector<StampedPose> poses;
  std::vector<Mat4d> mats;
  for (int i = 0; i < 5; ++i) {
    poses.push_back({double(i), some_pose(0.3 * i + 0.1)});
    mats.push_back(some_pose(0.7 * i - 1.0));
  }
  write_tum(dir / "gt.txt", poses);
  write_log(dir / "t.log", mats);
  const auto tum = read_tum(dir / "gt.txt");
  const auto log = read_log(dir / "t.log");
  ASSERT_EQ(tum.size(), 5u);
  ASSERT_EQ(log.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT((tum[static_cast<std::size_t>(i)].T_world_camera - poses[static_cast<std::size_t>(i)].T_world_camera).norm(), 1e-14);
    EXPECT_EQ(log[static_cast<std::size_t>(i)], mats[static_cast<std::size_t>(i)]);  // shortest round-trip formatting is exact
  }
}

TEST(PoseIo, BadFilesNameTheLine) {
  test::TempDir dir("posebad");
  write(dir / "a.txt", "# c\n0 1 2 3 0 0 0 1\n1 2 3\n");
  try {
    (void)read_tum(dir / "a.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
  write(dir / "b.txt", "0 1 2 3 0 0 0 0\n");  // zero quaternion
  EXPECT_THROW((void)read_tum(dir / "b.txt"), Error);
  write(dir / "c.txt", "0 nan 2 3 0 0 0 1\n");
  EXPECT_THROW((void)read_tum(dir / "c.txt"), Error);
  write(dir / "d.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n");  // 4 lines, not 5
  EXPECT_THROW((void)read_log(dir / "d.log"), Error);
  write(dir / "e.log", "0 0 1\n2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");  // not a rotation
  EXPECT_THROW((void)read_log(dir / "e.log"), Error);
  EXPECT_THROW((void)read_tum(dir / "missing.txt"), Error);
}

TEST(Geometry, QuaternionAndAngleAgreeWithEigen) {
  for (double a : {1e-9, 1e-4, 0.3, 1.5, 3.0, 3.14159}) {
    const Mat4d T = some_pose(a);
    const auto q = rotation_to_quaternion_xyzw(T);
    EXPECT_GE(q[3], 0.0);
    EXPECT_LT((quaternion_xyzw_to_rotation(q[0], q[1], q[2], q[3]) - T.topLeftCorner<3, 3>()).norm(), 1e-12);
    EXPECT_NEAR(rotation_angle(T.topLeftCorner<3, 3>()), a, 1e-12 + 1e-9 * a);
  }
  const Mat4d T = some_pose(0.4);
  EXPECT_LT((rigid_inverse(T) * T - Mat4d::Identity()).norm(), 1e-14);
  // look_at: optical axis (z) toward the target, x right when y is up in the world.
  const Mat4d L = look_at(Vec3d(0, 0, -3), Vec3d(0, 0, 0), Vec3d(0, 1, 0));
  EXPECT_LT((L.block<3, 1>(0, 2) - Vec3d(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((L.block<3, 1>(0, 1) - Vec3d(0, -1, 0)).norm(), 1e-15);  // image y is down
  EXPECT_NEAR((L.topLeftCorner<3, 3>().determinant()), 1.0, 1e-15);
}

TEST(Ply, BinaryRoundTripAndAsciiRead) {
  test::TempDir dir("ply");
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.points.emplace_back(0.01f * static_cast<float>(i), -0.5f * static_cast<float>(i), 3.f);
    c.normals.emplace_back(0.f, 0.f, -1.f);
    c.colors.push_back({static_cast<std::uint8_t>(i), 7, 200});
  }
  write_ply(dir / "c.ply", c);
  const PointCloud r = read_ply(dir / "c.ply");
  ASSERT_EQ(r.size(), 100u);
  EXPECT_EQ(r.points, c.points);
  EXPECT_EQ(r.normals, c.normals);
  EXPECT_EQ(r.colors, c.colors);
  write(dir / "a.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nend_header\n1 2 3\n4 5 6\n");
  const PointCloud a = read_ply(dir / "a.ply");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a.points[1], Vec3f(4, 5, 6));
  write(dir / "t.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc");
  EXPECT_THROW((void)read_ply(dir / "t.ply"), Error);
  write(dir / "n.ply", "not a ply");
  EXPECT_THROW((void)read_ply(dir / "n.ply"), Error);
}

TEST(Rng, KeyedDrawsAreReproducibleAndIndependent) {
  const KeyedRng a(42, 3, RngStream::kDepthNoise), b(42, 3, RngStream::kDepthNoise);
  const KeyedRng other_view(42, 4, RngStream::kDepthNoise), other_stream(42, 3, RngStream::kDropout);
  EXPECT_EQ(a.uniform(12345), b.uniform(12345));
  EXPECT_NE(a.uniform(12345), other_view.uniform(12345));
  EXPECT_NE(a.uniform(12345), other_stream.uniform(12345));
  // Moments of 200k normals: mean 0 ± 5σ/√n, variance 1 ± 5·√(2/n).
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  for (int i = 0; i < n; ++i) {
    const double x = a.normal(static_cast<std::uint64_t>(i));
    s += x;
    s2 += x * x;
    u += a.uniform(static_cast<std::uint64_t>(i), 1);
  }
  EXPECT_NEAR(s / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(u / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
}

TEST(Rng, PhiloxMatchesTheRandom123KnownAnswer) {
  // Known-answer test from Random123's kat_vectors: philox4x32_10, counter and key all ones (0xffffffff).
  const auto out = philox4x32({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}, {0xffffffffu, 0xffffffffu});
  EXPECT_EQ(out[0], 0x408f276du);
  EXPECT_EQ(out[1], 0x41c83b0eu);
  EXPECT_EQ(out[2], 0xa20bc7c6u);
  EXPECT_EQ(out[3], 0x6d5451fdu);
  const auto zero = philox4x32({0, 0, 0, 0}, {0, 0});
  EXPECT_EQ(zero[0], 0x6627e8d5u);
  EXPECT_EQ(zero[1], 0xe169c58du);
  EXPECT_EQ(zero[2], 0xbc57ac4cu);
  EXPECT_EQ(zero[3], 0x9b00dbd8u);
}

TEST(Color, SrgbRoundTripsEveryByte) {
  for (int i = 0; i < 256; ++i) EXPECT_EQ(linear_to_srgb8(srgb8_to_linear(static_cast<std::uint8_t>(i))), i);
  EXPECT_NEAR(srgb_to_linear(0.5f), 0.21404f, 1e-5f);  // IEC 61966-2-1
  EXPECT_EQ(linear_to_srgb8(NAN), 0);
  EXPECT_EQ(linear_to_srgb8(2.f), 255);
}

TEST(Camera, PresetsAndValidation) {
  const PinholeIntrinsics k = camera_preset("kinect_v1");
  EXPECT_EQ(k.width, 640);
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_EQ(camera_preset("kinect_v2").width, 512);
  EXPECT_EQ(camera_preset("realsense_d435").width, 1280);
  EXPECT_THROW((void)camera_preset("nope"), Error);
  // Pixel centre convention: the ray of (cx, cy) is the optical axis; projection inverts ray_z1.
  const Vec3d p = k.ray_z1(100, 200) * 2.5;
  EXPECT_LT((k.project(p) - Vec2d(100, 200)).norm(), 1e-12);
}
