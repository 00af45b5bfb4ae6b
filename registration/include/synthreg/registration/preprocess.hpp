#pragma once
// Cloud preprocessing before registration: voxel downsampling, kNN-PCA normals, GICP local
// surface covariances, Barnwal et al.'s plane-fit noise filter, statistical outlier removal and
// cropping. Every function is deterministic (same input → same output, any thread count) and
// keeps every attribute the input carries (colours, intensities, pixel indices, ...).
#include <cstddef>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/registration/cloud.hpp"

namespace synthreg::reg {

/// The points at `indices`, in that order, with all their attributes.
[[nodiscard]] Cloud select(const Cloud& cloud, const std::vector<std::size_t>& indices);

/// One point per occupied voxel of edge `voxel_size` (m): the centroid of its points, with
/// averaged colours, intensities and covariances, and the re-normalised mean normal. Voxels
/// come out sorted by integer key (x, then y, then z), so the result does not depend on input
/// order. `pixels` keeps the pixel of the voxel's first point. voxel_size <= 0 returns a copy.
[[nodiscard]] Cloud voxel_downsample(const Cloud& cloud, double voxel_size);

/// Unit normals by PCA of each point's k nearest neighbours (itself included): the eigenvector
/// of the smallest eigenvalue of their covariance, flipped to face `viewpoint` (the sensor
/// origin; the camera frame's origin for clouds in camera coordinates). Points with fewer than
/// 3 neighbours get the direction toward the viewpoint.
void estimate_normals(Cloud& cloud, int k = 20, const Vec3d& viewpoint = Vec3d::Zero());

/// GICP local-surface covariances (Segal et al. 2009, Sec. III-B; as small_gicp / Open3D):
/// the covariance of the k nearest neighbours with its eigenvalues replaced by (1, 1, ε),
/// i.e. a unit disc in the local plane and ε along its normal.
void estimate_covariances(Cloud& cloud, int k = 20, double epsilon = 1e-3);

/// The same regularised covariance built from existing normals: R·diag(ε, 1, 1)·Rᵀ with R's
/// first column the normal (Open3D's GeneralizedICP does this when a cloud has normals).
void covariances_from_normals(Cloud& cloud, double epsilon = 1e-3);

/// Barnwal et al.'s CloudCompare-style noise filter (CloudCompare "Noise filter", ccFilterByValue /
/// CCCoreLib::CloudSamplingTools::noiseFilter): fit a least-squares plane to each point's
/// neighbours (within `radius`, or the k nearest when radius <= 0) and drop the point if its
/// distance to that plane exceeds the bound — relative: error · σ, σ the standard deviation of
/// the neighbours' signed distances to their plane; absolute: `error` m. The point itself is
/// left out of the fit and of σ, so an outlier can neither tilt the plane toward itself nor
/// inflate the σ that judges it.
struct NoiseFilterOptions {
  double radius = 0.0;          ///< m; > 0 selects a radius neighbourhood
  int k = 6;                    ///< neighbours when radius <= 0 (CloudCompare's default)
  bool relative = true;
  double error = 1.0;           ///< n·σ when relative, m otherwise
  bool remove_isolated = true;  ///< drop points with fewer than 3 neighbours (no plane)
};
[[nodiscard]] Cloud noise_filter(const Cloud& cloud, const NoiseFilterOptions& options = {});

/// Statistical outlier removal with Open3D's semantics (remove_statistical_outlier): d_i is the
/// mean distance of point i to its `nb_neighbors` nearest points (itself included, as Open3D's
/// search returns it); a point is an outlier if d_i > mean(d) + std_ratio · std(d) (sample
/// standard deviation). Difference: Open3D also drops points whose d_i is exactly 0 (a point
/// whose neighbours are all duplicates of it); we keep them.
[[nodiscard]] Cloud statistical_outlier_removal(const Cloud& cloud, int nb_neighbors = 20, double std_ratio = 2.0);

/// Points inside the closed box [box.lo, box.hi].
[[nodiscard]] Cloud crop(const Cloud& cloud, const Aabb& box);

/// Drops points with a non-finite position (and their attributes).
[[nodiscard]] Cloud remove_non_finite(const Cloud& cloud);

}  // namespace synthreg::reg
