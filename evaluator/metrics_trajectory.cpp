#include "synthreg/eval/trajectory_metrics.hpp"

#include <Eigen/SVD>
#include <cmath>

#include "synthreg/error.hpp"
#include "synthreg/eval/pose_metrics.hpp"
#include "synthreg/eval/statistics.hpp"

namespace synthreg::eval {

Mat4d umeyama(const std::vector<Vec3d>& src, const std::vector<Vec3d>& dst, bool with_scale) {
  const std::size_t n = src.size();
  if (n < 3 || dst.size() != n) throw Error("umeyama: needs at least 3 corresponding points");
  Vec3d mu_src = Vec3d::Zero(), mu_dst = Vec3d::Zero();
  for (std::size_t i = 0; i < n; ++i) mu_src += src[i], mu_dst += dst[i];
  mu_src /= static_cast<double>(n), mu_dst /= static_cast<double>(n);
  Mat3d sigma = Mat3d::Zero();  // Σ_xy = (1/n) Σ (y − μy)(x − μx)ᵀ, eq. 38
  double var_src = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sigma += (dst[i] - mu_dst) * (src[i] - mu_src).transpose();
    var_src += (src[i] - mu_src).squaredNorm();
  }
  sigma /= static_cast<double>(n), var_src /= static_cast<double>(n);
  const Eigen::JacobiSVD<Mat3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3d sv = svd.singularValues();
  if (!(sv(1) > 1e-12 * std::max(1.0, sv(0)))) throw Error("umeyama: the points are (nearly) collinear; the alignment is not determined");
  Mat3d S = Mat3d::Identity();  // eq. 39/43: reflection guard
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) S(2, 2) = -1;
  const Mat3d R = svd.matrixU() * S * svd.matrixV().transpose();
  const double scale = with_scale ? (sv.asDiagonal() * S).trace() / var_src : 1.0;  // eq. 42
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = scale * R;
  T.topRightCorner<3, 1>() = mu_dst - scale * R * mu_src;  // eq. 41
  return T;
}

TrajectoryErrors trajectory_errors(const std::vector<Mat4d>& gt, const std::vector<Mat4d>& est, Alignment alignment,
                                   double success_rte_m, double success_rre_deg) {
  const std::size_t n = gt.size();
  if (n < 2 || est.size() != n) throw Error("trajectory: needs the same number (>= 2) of estimated and true poses");
  TrajectoryErrors e;
  e.views = n;
  Mat4d T_align = Mat4d::Identity();  // maps the estimate's world into the true world
  if (alignment == Alignment::umeyama_se3) {
    std::vector<Vec3d> src, dst;
    for (std::size_t i = 0; i < n; ++i) src.push_back(est[i].topRightCorner<3, 1>()), dst.push_back(gt[i].topRightCorner<3, 1>());
    T_align = umeyama(src, dst, false);
    e.alignment = "umeyama_se3";
  } else {
    T_align = gt[0] * rigid_inverse(est[0]);
    e.alignment = "anchor_view_0";
  }
  e.T_align = T_align;
  double sum_sq = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const Mat4d aligned = T_align * est[i];
    const double pe = (aligned.topRightCorner<3, 1>() - gt[i].topRightCorner<3, 1>()).norm();
    e.view_position_error_m.push_back(pe);
    e.view_rotation_error_deg.push_back(rre_deg(gt[i].topLeftCorner<3, 3>(), aligned.topLeftCorner<3, 3>()));
    sum_sq += pe * pe;
  }
  e.ate_rmse_m = std::sqrt(sum_sq / static_cast<double>(n));
  e.ate_mean_m = mean(e.view_position_error_m);
  e.ate_median_m = quantile(e.view_position_error_m, 0.5);
  e.ate_std_m = std_dev(e.view_position_error_m);
  e.ate_max_m = *std::max_element(e.view_position_error_m.begin(), e.view_position_error_m.end());
  e.rot_mean_deg = mean(e.view_rotation_error_deg);
  e.rot_median_deg = quantile(e.view_rotation_error_deg, 0.5);
  e.rot_max_deg = *std::max_element(e.view_rotation_error_deg.begin(), e.view_rotation_error_deg.end());

  // RPE, delta = 1 frame, evo's convention: E = inv(inv(G_i)·G_{i+1}) · (inv(P_i)·P_{i+1}).
  double rpe_sq = 0, rpe_rot = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const Mat4d rel_gt = rigid_inverse(gt[i]) * gt[i + 1];
    const Mat4d rel_est = rigid_inverse(est[i]) * est[i + 1];
    const Mat4d E = rigid_inverse(rel_gt) * rel_est;
    rpe_sq += E.topRightCorner<3, 1>().squaredNorm();
    rpe_rot += rotation_angle(E.topLeftCorner<3, 3>()) * 180.0 / 3.14159265358979323846;
  }
  e.rpe_trans_rmse_m = std::sqrt(rpe_sq / static_cast<double>(n - 1));
  e.rpe_rot_mean_deg = rpe_rot / static_cast<double>(n - 1);

  // Gauge-free: every pair i < j, T_ij = inv(T_j)·T_i (view i into view j), as a pairwise problem.
  std::vector<double> rre, rte;
  std::size_t ok = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const Mat4d g = rigid_inverse(gt[j]) * gt[i];
      const Mat4d s = rigid_inverse(est[j]) * est[i];
      rre.push_back(rre_deg(g.topLeftCorner<3, 3>(), s.topLeftCorner<3, 3>()));
      rte.push_back(rte_m(g, s));
      if (rte.back() < success_rte_m && rre.back() < success_rre_deg) ++ok;
    }
  e.pairs = rre.size();
  e.pair_rre_median_deg = quantile(rre, 0.5);
  e.pair_rte_median_m = quantile(rte, 0.5);
  e.pair_rre_mean_deg = mean(rre);
  e.pair_rte_mean_m = mean(rte);
  e.pair_success_rate = static_cast<double>(ok) / static_cast<double>(e.pairs);
  return e;
}

}  // namespace synthreg::eval
