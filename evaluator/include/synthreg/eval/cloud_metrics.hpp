#pragma once
// Point-based errors of a pairwise estimate over the exact source points (docs/evaluation.md):
// RMSE, MAE and the Fontana et al. 2021 scaled error. The points of one source view are
// prepared once (SourcePoints) and shared by every problem that registers that view.
#include <cstddef>
#include <vector>

#include "synthreg/camera.hpp"
#include "synthreg/geometry.hpp"

namespace synthreg::eval {

/// The exact source points of a view in its camera frame, structure of arrays, with what the
/// Fontana error needs precomputed: the centroid and 1/‖p − c‖ (0 for an excluded point).
struct SourcePoints {
  std::vector<double> x, y, z;
  std::vector<double> inv_radius;     ///< 1/‖p_i − c‖, or 0 if ‖p_i − c‖ < fontana epsilon
  Vec3d centroid = Vec3d::Zero();
  std::size_t fontana_excluded = 0;   ///< points closer than epsilon to the centroid
  std::size_t fontana_used = 0;
  [[nodiscard]] std::size_t size() const { return x.size(); }
};

/// Builds SourcePoints from points given in the source frame. The centroid is computed in
/// double after shifting by the first point (numerical stability for large coordinates);
/// points within `epsilon_rel` × bounding-box diagonal of it are excluded from the Fontana mean.
[[nodiscard]] SourcePoints make_source_points(const std::vector<Vec3d>& points, double epsilon_rel = 1e-9);

/// Back-projects an exact z-depth image (raster order, 0 = no surface) with the intrinsics:
/// p = z · ((u − cx)/fx, (v − cy)/fy, 1). `stride` > 1 keeps every stride-th valid pixel in
/// raster order (a deterministic subsample; 1 = all points).
[[nodiscard]] std::vector<Vec3d> back_project(const std::vector<float>& depth, const PinholeIntrinsics& k, std::size_t stride = 1);

struct CloudErrors {
  double rmse_m = 0.0;       ///< sqrt(mean ‖T_est·p − T_gt·p‖²)
  double mae_m = 0.0;        ///< mean ‖T_est·p − T_gt·p‖
  double fontana_err = 0.0;  ///< mean ‖T_est·p − T_gt·p‖ / ‖T_gt·p − c‖ over the non-excluded points
};

/// 3DMatch's approximate squared RMSE (mrComputeTransformationError): p = erᵀ·Σ·er / Σ(0,0)
/// with er = [t; q_xyz] of T_delta = T_gt⁻¹·T_est (w ≥ 0) and the information matrix
/// Σ = Σ_i G_iᵀG_i, G_i = [I | −[p_i]×] over the points (source frame), in [t; r] order without
/// the lever-arm factor 2, as GeoTransformer builds gt.info; that is p = mean ‖t + q_xyz × p_i‖².
/// It underestimates the rotational part by about 4× in p (2× in RMSE); docs/evaluation.md.
/// At most `max_points` points are used (even raster-order stride; 3DMatch caps at 5000).
[[nodiscard]] double threedmatch_p(const SourcePoints& points, const Mat4d& T_delta, std::size_t max_points = 5000);

/// Errors of T_est against T_gt over the points. NaN for an empty cloud.
[[nodiscard]] CloudErrors cloud_errors(const SourcePoints& points, const Mat4d& T_gt, const Mat4d& T_est);
/// The same for several estimates in one pass over the points (the estimate and the initial guess).
[[nodiscard]] std::vector<CloudErrors> cloud_errors(const SourcePoints& points, const Mat4d& T_gt, const std::vector<Mat4d>& T_est);

}  // namespace synthreg::eval
