#pragma once
// Multi-view trajectory errors (docs/evaluation.md "Multi-view"). Poses are camera-to-world
// T_world_camera, estimate and ground truth indexed by view.
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg::eval {

/// Least-squares similarity (Umeyama 1991, eqs. 40-42) with dst ≈ s·R·src + t; with
/// `with_scale` false, s = 1 (SE(3)). Returns the 4×4 [sR t; 0 1]. Throws synthreg::Error
/// for fewer than 3 points or a degenerate covariance.
[[nodiscard]] Mat4d umeyama(const std::vector<Vec3d>& src, const std::vector<Vec3d>& dst, bool with_scale);

enum class Alignment { umeyama_se3, anchor };

struct TrajectoryErrors {
  std::string alignment;              ///< "umeyama_se3" or "anchor_view_0"
  std::size_t views = 0;
  double ate_rmse_m = 0, ate_mean_m = 0, ate_median_m = 0, ate_std_m = 0, ate_max_m = 0;
  double rot_mean_deg = 0, rot_median_deg = 0, rot_max_deg = 0;  ///< per-view rotation error after alignment
  double rpe_trans_rmse_m = 0, rpe_rot_mean_deg = 0;             ///< consecutive views (delta = 1 frame, evo convention)
  std::size_t pairs = 0;                                         ///< gauge-free: all view pairs i < j
  double pair_rre_median_deg = 0, pair_rte_median_m = 0, pair_rre_mean_deg = 0, pair_rte_mean_m = 0;
  double pair_success_rate = 0;
  std::vector<double> view_position_error_m, view_rotation_error_deg;
  Mat4d T_align = Mat4d::Identity();  ///< the alignment used: maps the estimate's world into the true world
};

/// All trajectory errors. `gt` and `est` have the same length (>= 2; >= 3 for Umeyama).
[[nodiscard]] TrajectoryErrors trajectory_errors(const std::vector<Mat4d>& gt, const std::vector<Mat4d>& est, Alignment alignment,
                                                 double success_rte_m, double success_rre_deg);

}  // namespace synthreg::eval
