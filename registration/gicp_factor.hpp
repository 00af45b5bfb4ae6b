#pragma once
// The Generalized-ICP plane-to-plane factor (Segal, Haehnel, Thrun 2009), shared by gicp.cpp
// and color6d_gicp.cpp: for a match (p, q) with covariances C_p, C_q, the residual
// r = R·p + t − q is weighted by Ω = (C_q + R·C_p·Rᵀ)⁻¹ (Segal eq. (2)), so the cost is
// Σ w·rᵀΩr; its Jacobian for the left increment about the anchor c is J = [−[p' − c]× | I].
// Private to registration/.
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

/// Adds one GICP match to `sum`. p = R·p_source + t (current), Rcov = R·C_p·Rᵀ.
inline void add_gicp_term(const Vec3d& p, const Vec3d& q, const Mat3d& source_cov_rotated, const Mat3d& target_cov,
                          const Vec3d& anchor, double w, double squared_distance, LinearSystem& sum) {
  const Mat3d omega = (target_cov + source_cov_rotated).inverse();
  const Vec3d r = p - q;
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = -skew(p - anchor);
  J.rightCols<3>().setIdentity();
  const Eigen::Matrix<double, 6, 3> JtO = J.transpose() * omega;
  sum.H.noalias() += w * JtO * J;
  sum.b.noalias() += w * JtO * r;
  sum.cost += w * r.dot(omega * r);
  sum.squared_error += squared_distance;
  ++sum.inliers;
}

}  // namespace synthreg::reg
