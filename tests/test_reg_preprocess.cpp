// Preprocessing against analytic truth: voxel grid on a known lattice, PCA normals of a plane and
// a sphere (and their orientation toward the viewpoint), GICP covariances, statistical outlier
// removal and the plane-fit noise filter removing planted outliers, cropping.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "synthreg/registration/preprocess.hpp"

namespace synthreg::reg {
namespace {

Cloud lattice(int n, double step, const Vec3d& origin) {
  Cloud c;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        c.points.push_back(origin + step * Vec3d(i, j, k));
        c.colors.emplace_back(float(i) / float(n), 0.5f, 0.25f);
      }
  return c;
}

TEST(RegPreprocess, VoxelGridOnKnownLattice) {
  // A 0.01 m lattice of 8³ points offset by half a step into 0.04 m voxels: every voxel holds
  // exactly 4³ points and its centroid is the voxel's centre of those points.
  const Cloud c = lattice(8, 0.01, Vec3d(0.0025, 0.0025, 0.0025));
  const Cloud d = voxel_downsample(c, 0.04);
  ASSERT_EQ(d.size(), 8u);
  ASSERT_EQ(d.colors.size(), 8u);
  for (std::size_t v = 0; v < d.size(); ++v) {
    const Vec3d key = (d.points[v] / 0.04).array().floor();
    const Vec3d expected = 0.04 * key + Vec3d::Constant(0.0025 + 0.015);
    EXPECT_LT((d.points[v] - expected).norm(), 1e-12);
  }
  // Sorted by voxel key x, then y, then z; the first voxel's mean colour is the mean of i/8, i<4.
  EXPECT_LT(d.points[0].x(), d.points[7].x());
  EXPECT_NEAR(d.colors[0].x(), (0 + 1 + 2 + 3) / 4.0 / 8.0, 1e-6);
  // Input order does not matter.
  Cloud shuffled = c;
  std::mt19937 rng(2);
  std::vector<std::size_t> perm(c.size());
  for (std::size_t i = 0; i < perm.size(); ++i) perm[i] = i;
  std::shuffle(perm.begin(), perm.end(), rng);
  const Cloud d2 = voxel_downsample(select(c, perm), 0.04);
  ASSERT_EQ(d2.size(), d.size());
  for (std::size_t v = 0; v < d.size(); ++v) EXPECT_LT((d2.points[v] - d.points[v]).norm(), 1e-15);
  EXPECT_EQ(voxel_downsample(c, 0.0).size(), c.size());
}

TEST(RegPreprocess, NormalsOfPlaneAndSphereFaceTheViewpoint) {
  Cloud plane;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3d n_true = Vec3d(0.2, -0.3, 1.0).normalized();
  const Vec3d a = n_true.unitOrthogonal(), b = n_true.cross(a);
  for (int i = 0; i < 2000; ++i) plane.points.push_back(Vec3d(0, 0, 2) + u(rng) * a + u(rng) * b);
  estimate_normals(plane, 20, Vec3d::Zero());  // viewpoint below the plane: normals point down
  for (const Vec3d& n : plane.normals) EXPECT_LT((n + n_true).norm(), 1e-9);

  Cloud sphere;
  const Vec3d centre(0.3, -0.2, 3.0);
  for (int k = 0; k < 4000; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / 4000.0, phi = k * M_PI * (3.0 - std::sqrt(5.0));
    sphere.points.push_back(centre + 0.5 * Vec3d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z));
  }
  const Vec3d viewpoint = centre;  // from inside: every normal points inward
  estimate_normals(sphere, 10, viewpoint);
  double worst = 0.0;
  for (std::size_t i = 0; i < sphere.size(); ++i) {
    const Vec3d inward = (centre - sphere.points[i]).normalized();
    worst = std::max(worst, std::acos(std::clamp(sphere.normals[i].dot(inward), -1.0, 1.0)));
  }
  EXPECT_LT(worst * 180.0 / M_PI, 2.0);
}

TEST(RegPreprocess, CovariancesAreThinDiscsAlongTheSurface) {
  Cloud plane;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j) plane.points.emplace_back(0.01 * i, 0.01 * j, 1.0);
  estimate_covariances(plane, 20, 1e-3);
  for (const Mat3d& C : plane.covariances) {
    EXPECT_NEAR(C(2, 2), 1e-3, 1e-9);
    EXPECT_NEAR(C(0, 0), 1.0, 1e-9);
    EXPECT_NEAR(C(1, 1), 1.0, 1e-9);
  }
  plane.normals.assign(plane.size(), Vec3d::UnitZ());
  Cloud from_normals = plane;
  covariances_from_normals(from_normals, 1e-3);
  EXPECT_LT((from_normals.covariances[0] - plane.covariances[0]).norm(), 1e-9);
}

Cloud noisy_plane_with_outliers(std::set<std::size_t>& outliers) {
  Cloud c;
  std::mt19937 rng(8);
  std::normal_distribution<double> noise(0.0, 0.0005);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) c.points.emplace_back(0.01 * i, 0.01 * j, noise(rng));
  for (std::size_t i = 37; i < c.size(); i += 97) {
    c.points[i].z() += (i % 2 ? 0.05 : -0.04);
    outliers.insert(i);
  }
  return c;
}

TEST(RegPreprocess, StatisticalOutlierRemovalDropsPlantedOutliers) {
  std::set<std::size_t> outliers;
  Cloud c = noisy_plane_with_outliers(outliers);
  // Far-away isolated points are what SOR finds.
  for (int k = 0; k < 10; ++k) c.points.emplace_back(0.3 + 0.5 * k, 2.0, 1.0 + 0.3 * k);
  const Cloud kept = statistical_outlier_removal(c, 20, 2.0);
  for (const Vec3d& p : kept.points) EXPECT_LT(p.y(), 1.0);
  EXPECT_GE(kept.size(), 3600u - 100u);
}

TEST(RegPreprocess, NoiseFilterRemovesPointsOffThePlane) {
  std::set<std::size_t> outliers;
  const Cloud c = noisy_plane_with_outliers(outliers);
  for (bool use_radius : {false, true}) {
    NoiseFilterOptions o;
    o.radius = use_radius ? 0.025 : 0.0;
    o.k = 12;
    o.relative = false;
    o.error = 0.01;
    const Cloud kept = noise_filter(c, o);
    for (const Vec3d& p : kept.points) EXPECT_LT(std::abs(p.z()), 0.01);
    EXPECT_EQ(kept.size(), c.size() - outliers.size()) << (use_radius ? "radius" : "knn");
    o.relative = true;
    o.error = 3.0;
    const Cloud rel = noise_filter(c, o);
    for (const Vec3d& p : rel.points) EXPECT_LT(std::abs(p.z()), 0.01);
    EXPECT_GT(rel.size(), c.size() * 8 / 10);
  }
}

TEST(RegPreprocess, CropKeepsTheClosedBox) {
  const Cloud c = lattice(5, 0.1, Vec3d::Zero());
  Aabb box;
  box.lo = Vec3d(0.1, 0.1, 0.1);
  box.hi = Vec3d::Constant(0.3 + 1e-9);  // 3 · 0.1 rounds above 0.3
  const Cloud kept = crop(c, box);
  EXPECT_EQ(kept.size(), 27u);
  EXPECT_EQ(kept.colors.size(), 27u);
}

}  // namespace
}  // namespace synthreg::reg
