// Clouds from dataset views: back-projection against analytic geometry and against the
// generator's exact range images, the per-point sensor covariance against the published
// noise formulas (written out here, independently of src/sensor_noise.cpp), voxel_select.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "synthreg/dataset.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/sensor_noise.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::reg;

namespace {

const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";

void synthgen(const std::string& args) {
  const std::string cmd = std::string(SYNTHREG_SYNTHGEN) + " " + kRoom.string() + " -q " + args;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

PinholeIntrinsics small_camera() {
  PinholeIntrinsics k;
  k.width = 64;
  k.height = 48;
  k.fx = k.fy = 52.5;
  k.cx = 31.5;
  k.cy = 23.5;
  return k;
}

}  // namespace

TEST(CloudFromView, FrontalPlaneLandsOnThePlaneWithNguyenCovariance) {
  const PinholeIntrinsics k = small_camera();
  const double z0 = static_cast<double>(1.7f);  // the depth image holds floats
  std::vector<float> depth(k.pixel_count(), static_cast<float>(z0));
  depth[5] = 0.f;                          // a hole
  depth[7] = std::nanf("");                // a NaN pixel is no measurement
  std::vector<std::uint8_t> rgb(3 * k.pixel_count(), 128);
  DepthNoise noise;
  noise.model = "kinect_v1";
  noise.floor = 0.0;
  const Cloud c = cloud_from_depth(depth, rgb, k, noise);
  ASSERT_EQ(c.size(), k.pixel_count() - 2);
  c.validate("test");
  for (std::size_t a = 0; a < c.size(); ++a) {
    const std::size_t i = c.pixels[a];
    const int u = static_cast<int>(i % 64), v = static_cast<int>(i / 64);
    const Vec3d& p = c.points[a];
    EXPECT_NEAR(p.z(), z0, 1e-6);  // on the plane z = z0
    EXPECT_NEAR(p.x(), (u - 31.5) / 52.5 * z0, 1e-6);
    EXPECT_NEAR(p.y(), (v - 23.5) / 52.5 * z0, 1e-6);
    // Incidence on the plane z = z0 (normal −z): the ray's angle to the optical axis.
    const Vec3d ray((u - 31.5) / 52.5, (v - 23.5) / 52.5, 1.0);
    // Pixel 6 lies between the hole and the NaN: no horizontal neighbour, so θ falls back to 0.
    const double theta = i == 6 ? 0.0 : std::acos(1.0 / ray.norm());
    const double g = theta / (std::numbers::pi / 2 - theta);
    const double sigma_z = 0.0012 + 0.0019 * (z0 - 0.4) * (z0 - 0.4) + 0.0001 / std::sqrt(z0) * g * g;  // Nguyen 2012
    const Vec3d r = ray.normalized();
    // Along the ray a z error δz moves the point by δz·|ray|.
    EXPECT_NEAR(r.dot(c.covariances[a] * r), sigma_z * sigma_z * ray.squaredNorm(), 1e-12) << u << "," << v;
    const double sigma_l = z0 * (0.8 + 0.035 * theta / (std::numbers::pi / 2 - theta)) / 52.5;
    const Vec3d perp = r.cross(Vec3d::UnitX()).normalized();
    EXPECT_NEAR(perp.dot(c.covariances[a] * perp), sigma_l * sigma_l, 1e-12);
    EXPECT_NEAR(c.colors[a].x(), 0.2158605f, 1e-5f);  // sRGB 128 → linear
  }
}

TEST(CloudFromView, SensorFormulas) {
  EXPECT_NEAR(kinect_v1_sigma_axial(2.0, 0.0), 0.0012 + 0.0019 * 1.6 * 1.6, 1e-15);
  EXPECT_NEAR(tof_fankhauser_sigma(2.0, 0.0), 1e-3 * (1.5 - 1.0 + 1.2), 1e-15);
  EXPECT_NEAR(gaussian_sigma(0.001, 0.002, 3.0), 0.019, 1e-15);
  const DepthNoise ideal = depth_noise_from_manifest({{"model", "ideal"}}, 1000.0);
  EXPECT_NEAR(ideal.sigma_axial(3.0, 0.3), 0.001 / std::sqrt(12.0), 1e-15);  // PNG quantisation only
  const DepthNoise gauss = depth_noise_from_manifest({{"model", "gaussian"}, {"parameters", {{"a", 0.002}, {"b", 0.001}}}}, 1000.0);
  EXPECT_NEAR(gauss.sigma_axial(2.0, 0.0), 0.006, 1e-15);
}

TEST(CloudFromView, DatasetViewMatchesExactGeometryAndPly) {
  test::TempDir dir("cloud_from_view");
  synthgen("--views 2 --width 80 --height 60 --sensor ideal -o " + (dir / "ds").string());
  const Dataset ds = open_dataset(dir / "ds");
  const Cloud c = cloud_from_view(ds, 1);
  ASSERT_GT(c.size(), 1000u);
  const std::vector<float> exact = read_exact_depth(ds, 1);
  const ImageData<float> range = read_image_float(ds.view(1).gt_range);
  const PinholeIntrinsics& k = ds.intrinsics;
  for (std::size_t a = 0; a < c.size(); ++a) {
    const std::size_t i = c.pixels[a];
    ASSERT_GT(exact[i], 0.f);
    // Ideal sensor: the measured depth is the exact one rounded to the PNG unit.
    EXPECT_LE(std::abs(c.points[a].z() - exact[i]), 0.5 / ds.depth_scale + 1e-6);
    // The exact depth back-projected with our intrinsics lies at the exact ray length: the
    // pixel-centre convention of the renderer and of cloud_from_view agree.
    const int u = static_cast<int>(i % static_cast<std::size_t>(k.width)), v = static_cast<int>(i / static_cast<std::size_t>(k.width));
    const Vec3d p_exact = static_cast<double>(exact[i]) * k.ray_z1(u, v);
    EXPECT_NEAR(p_exact.norm(), range.pixels[i], 2e-5 * range.pixels[i]);
    // Direction: the point lies on the pixel's ray.
    EXPECT_LT((c.points[a].normalized() - p_exact.normalized()).norm(), 1e-9);
  }
  // The dataset's own PLY of the same measurement holds the same points.
  const Cloud ply = cloud_from_ply(ds.view(1).cloud);
  ASSERT_EQ(ply.size(), c.size());
  // (The PLY holds the sensor's float depth, the PNG its rounding to the unit.)
  for (std::size_t a = 0; a < c.size(); ++a)
    EXPECT_LT((ply.points[a] - c.points[a]).norm(), (0.5 / ds.depth_scale + 1e-6) * c.points[a].norm() / c.points[a].z());
  EXPECT_EQ(ply.colors.size(), ply.size());
  // The ideal sensor's covariance along the ray is the PNG quantisation carried along it.
  const Vec3d& p = c.points[0];
  const Vec3d r = p.normalized();
  const double along = std::sqrt(r.dot(c.covariances[0] * r));
  EXPECT_NEAR(along, 0.001 / std::sqrt(12.0) * p.norm() / p.z(), 1e-9);
}

TEST(CloudFromView, NoiseModelComesFromTheManifest) {
  test::TempDir dir("cloud_from_view_kinect");
  synthgen("--views 2 --width 64 --height 48 --sensor kinect_v1 --sensor-param axial_scale=2 -o " + (dir / "ds").string());
  const Dataset ds = open_dataset(dir / "ds");
  const DepthNoise n = dataset_depth_noise(ds);
  EXPECT_EQ(n.model, "kinect_v1");
  EXPECT_EQ(n.axial_scale, 2.0);
  EXPECT_NEAR(n.sigma_axial(2.0, 0.0), 2.0 * (0.0012 + 0.0019 * 1.6 * 1.6), 1e-15);
}

TEST(CloudFromView, VoxelSelectKeepsRealSamples) {
  Cloud c;
  for (int i = 0; i < 1000; ++i) {
    c.points.emplace_back(0.001 * i, 0.0005 * (i % 7), 1.0);
    c.pixels.push_back(static_cast<std::size_t>(i));
    c.covariances.push_back(Mat3d::Identity() * i);
  }
  const Cloud d = voxel_select(c, 0.05);
  ASSERT_GT(d.size(), 15u);
  ASSERT_LT(d.size(), 30u);
  for (std::size_t a = 0; a < d.size(); ++a) {
    const std::size_t i = d.pixels[a];
    EXPECT_EQ(d.points[a], c.points[i]);
    EXPECT_EQ(d.covariances[a](0, 0), static_cast<double>(i));
    if (a > 0) {
      EXPECT_GT(d.pixels[a], d.pixels[a - 1]);
    }
  }
}
