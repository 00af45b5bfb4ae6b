#pragma once
// Reconstruction quality of a fused multi-view cloud against the exact surface the views saw
// (docs/evaluation.md "Reconstruction"): accuracy, completeness, Chamfer distances and
// precision / recall / F-score at τ, as Tanks and Temples defines them.
#include <cstddef>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg::eval {

struct ReconOptions {
  double tau_m = 0.02;     ///< distance threshold of precision / recall (strict <)
  double voxel_m = -1.0;   ///< voxel size both clouds are downsampled to first; < 0: τ/2 (T&T), 0: none
};

struct ReconErrors {
  double tau_m = 0, voxel_m = 0;
  std::size_t points_recon = 0, points_gt = 0;   ///< after downsampling
  double accuracy_mean_m = 0, accuracy_median_m = 0;          ///< NN distance reconstruction → truth
  double completeness_mean_m = 0, completeness_median_m = 0;  ///< NN distance truth → reconstruction
  double chamfer_l1_m = 0;   ///< (accuracy_mean + completeness_mean) / 2
  double chamfer_l2_m2 = 0;  ///< mean d²(r→g) + mean d²(g→r) (the pytorch3d convention)
  double precision = 0, recall = 0, fscore = 0;  ///< fractions with NN distance < τ; F = 2PR/(P+R)
  /// Cumulative curves: precision and recall at thresholds curve_tau_m (τ/20 … 2τ in steps of τ/20).
  std::vector<double> curve_tau_m, curve_precision, curve_recall;
};

/// Open3D's VoxelDownSample: voxel indices floor((p − (min − voxel/2)) / voxel), one point per
/// occupied voxel at the mean of its points, in increasing voxel-index order.
[[nodiscard]] std::vector<Vec3d> voxel_downsample_mean(const std::vector<Vec3d>& points, double voxel);

/// Distance from every query point to its nearest point of `reference` (KD-tree; exact).
[[nodiscard]] std::vector<double> nearest_distances(const std::vector<Vec3d>& query, const std::vector<Vec3d>& reference);

/// All metrics of `recon` against `truth`, both in the same (true world) frame. Throws
/// synthreg::Error if either cloud is empty.
[[nodiscard]] ReconErrors recon_errors(const std::vector<Vec3d>& recon, const std::vector<Vec3d>& truth, const ReconOptions& options);

}  // namespace synthreg::eval
