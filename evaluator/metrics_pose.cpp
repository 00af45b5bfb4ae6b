#include "synthreg/eval/pose_metrics.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <numbers>

namespace synthreg::eval {

double rre_deg(const Mat3d& R_gt, const Mat3d& R_est) {
  return rotation_angle(R_gt.transpose() * R_est) * (180.0 / std::numbers::pi);
}

double rte_m(const Mat4d& T_gt, const Mat4d& T_est) {
  return (T_est.topRightCorner<3, 1>() - T_gt.topRightCorner<3, 1>()).norm();
}

RigidCheck check_rigid(const Mat4d& T, double tolerance, double repair_limit) {
  RigidCheck out;
  out.T = T;
  out.T.row(3) << 0, 0, 0, 1;
  if (!T.topRows<3>().allFinite()) {
    out.valid = false;
    out.defect = std::numeric_limits<double>::quiet_NaN();
    out.reason = "the matrix has a non-finite entry";
    return out;
  }
  const Mat3d R = T.topLeftCorner<3, 3>();
  out.defect = (R.transpose() * R - Mat3d::Identity()).norm();
  if (R.determinant() <= 0) {
    out.valid = false;
    out.reason = "the rotation is a reflection or singular (det = " + std::to_string(R.determinant()) + ")";
    return out;
  }
  if (out.defect <= tolerance) return out;
  if (out.defect > repair_limit) {
    out.valid = false;
    out.reason = "the rotation is not orthonormal (defect |R^T R - I| = " + std::to_string(out.defect) + " > " + std::to_string(repair_limit) + ")";
    return out;
  }
  const Eigen::JacobiSVD<Mat3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  out.T.topLeftCorner<3, 3>() = svd.matrixU() * svd.matrixV().transpose();
  out.repaired = true;
  return out;
}

}  // namespace synthreg::eval
