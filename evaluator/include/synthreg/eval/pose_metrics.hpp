#pragma once
// Pose errors of an estimated rigid transform against the exact one (docs/evaluation.md
// "Pairwise metrics"). Every transform maps source coordinates into target coordinates.
#include <string>

#include "synthreg/geometry.hpp"

namespace synthreg::eval {

/// Relative rotation error in degrees: the angle of R_gtᵀ·R_est by the atan2 form
/// (rotation_angle), precise near 0° and 180°, unlike acos((tr − 1)/2).
[[nodiscard]] double rre_deg(const Mat3d& R_gt, const Mat3d& R_est);
/// Relative translation error in metres: ‖t_est − t_gt‖ (= ‖t(T_gt⁻¹·T_est)‖).
[[nodiscard]] double rte_m(const Mat4d& T_gt, const Mat4d& T_est);

/// The outcome of checking (and, when the defect is small, repairing) a 3×4 estimate.
struct RigidCheck {
  Mat4d T = Mat4d::Identity();  ///< the estimate, re-orthonormalised if `repaired`
  double defect = 0.0;          ///< ‖RᵀR − I‖_F of the estimate as written
  bool repaired = false;        ///< projected onto SO(3) by SVD
  bool valid = true;            ///< false: not finite, a reflection, or a defect above `repair_limit`
  std::string reason;           ///< why it is not valid
};

/// Checks a transform as a method wrote it. A defect above `tolerance` (default 1e-6) but at most
/// `repair_limit` is repaired by the SVD projection R = U·Vᵀ (closest rotation in Frobenius
/// norm) and flagged; a larger defect, det R < 0 or a non-finite entry makes it invalid.
[[nodiscard]] RigidCheck check_rigid(const Mat4d& T, double tolerance = 1e-6, double repair_limit = 1e-2);

}  // namespace synthreg::eval
