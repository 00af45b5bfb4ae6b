// regeval's metrics against hand-computed values and brute-force oracles (docs/evaluation.md).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <random>

#include "synthreg/error.hpp"
#include "synthreg/eval/cloud_metrics.hpp"
#include "synthreg/eval/depth_metrics.hpp"
#include "synthreg/eval/pose_metrics.hpp"
#include "synthreg/eval/recon_metrics.hpp"
#include "synthreg/eval/statistics.hpp"
#include "synthreg/eval/trajectory_metrics.hpp"

using namespace synthreg;
using namespace synthreg::eval;

namespace {

Mat3d axis_angle(double deg, Vec3d axis) {
  return Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()).toRotationMatrix();
}

std::vector<Vec3d> random_points(std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<Vec3d> p(n);
  for (Vec3d& x : p) x = Vec3d(u(rng), u(rng), 3.0 + u(rng));
  return p;
}

}  // namespace

TEST(EvalPose, RreMatchesKnownAnglesToOnePartInABillion) {
  const Mat3d R_gt = axis_angle(37.0, Vec3d(0.3, -1.0, 0.4));
  for (double deg : {0.001, 1.0, 90.0, 179.9}) {
    for (const Vec3d& axis : {Vec3d(0, 0, 1), Vec3d(1, 2, -3)}) {
      const Mat3d R_est = R_gt * axis_angle(deg, axis);
      EXPECT_NEAR(rre_deg(R_gt, R_est), deg, 1e-9 * deg) << deg;
      EXPECT_NEAR(rre_deg(R_est, R_gt), deg, 1e-9 * deg) << deg;
    }
  }
  EXPECT_EQ(rre_deg(R_gt, R_gt), 0.0);  // identical matrices: exactly 0
}

TEST(EvalPose, RteIsTheTranslationDifference) {
  Mat4d A = Mat4d::Identity(), B = Mat4d::Identity();
  A.topRightCorner<3, 1>() = Vec3d(1, 2, 3);
  B.topRightCorner<3, 1>() = Vec3d(1.3, 2.4, 3);
  EXPECT_NEAR(rte_m(A, B), 0.5, 1e-15);
  EXPECT_EQ(rte_m(A, A), 0.0);
}

TEST(EvalPose, CheckRigidRepairsSmallDefectsAndRejectsLargeOnes) {
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = axis_angle(20, Vec3d(1, 1, 0));
  EXPECT_FALSE(check_rigid(T).repaired);
  EXPECT_TRUE(check_rigid(T).valid);
  Mat4d small = T;
  small(0, 0) += 1e-4;
  const RigidCheck s = check_rigid(small);
  EXPECT_TRUE(s.valid);
  EXPECT_TRUE(s.repaired);
  EXPECT_GT(s.defect, 1e-4);  // first order: 1e-4 · ‖e0 r0ᵀ + r0 e0ᵀ‖_F, between 1 and 2 × 1e-4
  EXPECT_LT(s.defect, 2.1e-4);
  const Mat3d R = s.T.topLeftCorner<3, 3>();
  EXPECT_LT((R.transpose() * R - Mat3d::Identity()).norm(), 1e-12);
  Mat4d big = T;
  big(0, 1) += 0.3;
  EXPECT_FALSE(check_rigid(big).valid);
  Mat4d nan = T;
  nan(1, 3) = std::nan("");
  EXPECT_FALSE(check_rigid(nan).valid);
  Mat4d reflection = T;
  reflection.col(0) *= -1;
  EXPECT_FALSE(check_rigid(reflection).valid);
}

TEST(EvalCloud, PureTranslationGivesExactRmseAndMae) {
  const SourcePoints s = make_source_points(random_points(1000, 1));
  Mat4d T_gt = Mat4d::Identity(), T_est = Mat4d::Identity();
  T_est.topRightCorner<3, 1>() = Vec3d(0.3, -0.4, 0);
  const CloudErrors e = cloud_errors(s, T_gt, T_est);
  EXPECT_DOUBLE_EQ(e.rmse_m, 0.5);
  EXPECT_DOUBLE_EQ(e.mae_m, 0.5);
  const CloudErrors zero = cloud_errors(s, T_est, T_est);
  EXPECT_EQ(zero.rmse_m, 0.0);
  EXPECT_EQ(zero.fontana_err, 0.0);
}

TEST(EvalCloud, RotationAboutZGivesHandComputedRmse) {
  // (±1, 0, 0) turned 90° about z move by sqrt(2) each; (0, 0, ±1) do not move.
  const SourcePoints s = make_source_points({{1, 0, 0}, {-1, 0, 0}, {0, 0, 1}, {0, 0, -1}});
  Mat4d T_est = Mat4d::Identity();
  T_est.topLeftCorner<3, 3>() = axis_angle(90, Vec3d::UnitZ());
  const CloudErrors e = cloud_errors(s, Mat4d::Identity(), T_est);
  EXPECT_NEAR(e.rmse_m, std::sqrt((2.0 + 2.0) / 4.0), 1e-15);
  EXPECT_NEAR(e.mae_m, 2 * std::sqrt(2.0) / 4.0, 1e-15);
  EXPECT_NEAR(e.fontana_err, 2 * std::sqrt(2.0) / 4.0, 1e-15);  // every point at distance 1 from the centroid
}

TEST(EvalCloud, FontanaEqualsADirectComputation) {
  const std::vector<Vec3d> p = random_points(2000, 7);
  const SourcePoints s = make_source_points(p);
  Mat4d T_gt = Mat4d::Identity(), T_est = Mat4d::Identity();
  T_gt.topLeftCorner<3, 3>() = axis_angle(33, Vec3d(1, 0.2, 0.1));
  T_gt.topRightCorner<3, 1>() = Vec3d(0.5, -1, 2);
  T_est.topLeftCorner<3, 3>() = axis_angle(35, Vec3d(1, 0.25, 0.1));
  T_est.topRightCorner<3, 1>() = Vec3d(0.55, -1.1, 2.02);
  // Direct: a_i = T_gt p_i, b_i = T_est p_i, c = mean(a), mean ‖b − a‖ / ‖a − c‖.
  std::vector<Vec3d> a, b;
  Vec3d c = Vec3d::Zero();
  for (const Vec3d& x : p) {
    a.push_back(T_gt.topLeftCorner<3, 3>() * x + T_gt.topRightCorner<3, 1>());
    b.push_back(T_est.topLeftCorner<3, 3>() * x + T_est.topRightCorner<3, 1>());
    c += a.back();
  }
  c /= static_cast<double>(p.size());
  double f = 0, sq = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    f += (b[i] - a[i]).norm() / (a[i] - c).norm();
    sq += (b[i] - a[i]).squaredNorm();
  }
  const CloudErrors e = cloud_errors(s, T_gt, T_est);
  EXPECT_NEAR(e.fontana_err, f / static_cast<double>(p.size()), 1e-12 * e.fontana_err);
  EXPECT_NEAR(e.rmse_m, std::sqrt(sq / static_cast<double>(p.size())), 1e-12 * e.rmse_m);
}

TEST(EvalCloud, ThreeDMatchApproximationIsExactForTranslationAndHalvesRotationRmse) {
  const std::vector<Vec3d> pts = random_points(4000, 21);
  const SourcePoints s = make_source_points(pts);
  // Pure translation: p = ‖t‖², the exact squared RMSE.
  Mat4d T = Mat4d::Identity();
  T.topRightCorner<3, 1>() = Vec3d(0.03, -0.04, 0.12);
  EXPECT_NEAR(threedmatch_p(s, T, 0), 0.13 * 0.13, 1e-15);
  // Pure rotation by θ about z through the source origin: q_xyz = (0, 0, sin θ/2), so
  // p = sin²(θ/2)·mean(x² + y²), while the exact RMSE is 2·sin(θ/2)·sqrt(mean(x² + y²)):
  // the approximation's RMSE is exactly half (the missing lever-arm factor 2).
  const double theta = 3.0 * std::numbers::pi / 180.0;
  Mat4d R = Mat4d::Identity();
  R.topLeftCorner<3, 3>() = axis_angle(3.0, Vec3d(0, 0, 1));
  double r2 = 0;
  for (const Vec3d& p : pts) r2 += p.x() * p.x() + p.y() * p.y();
  r2 /= static_cast<double>(pts.size());
  EXPECT_NEAR(threedmatch_p(s, R, 0), std::pow(std::sin(theta / 2), 2) * r2, 1e-15);
  const double exact = cloud_errors(s, Mat4d::Identity(), R).rmse_m;
  EXPECT_NEAR(std::sqrt(threedmatch_p(s, R, 0)) / exact, 0.5, 1e-12);
  // The 5000-point cap strides evenly: 4000 points → all; a cap of 1000 uses every 4th.
  EXPECT_EQ(threedmatch_p(s, R, 5000), threedmatch_p(s, R, 0));
  double sub = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < pts.size(); i += 4, ++n) sub += std::pow(std::sin(theta / 2), 2) * (pts[i].x() * pts[i].x() + pts[i].y() * pts[i].y());
  EXPECT_NEAR(threedmatch_p(s, R, 1000), sub / static_cast<double>(n), 1e-15);
}

TEST(EvalCloud, FontanaExcludesAPointAtTheCentroid) {
  const SourcePoints s = make_source_points({{-1, 0, 0}, {1, 0, 0}, {0, 0, 0}});
  EXPECT_EQ(s.fontana_excluded, 1u);
  Mat4d T_est = Mat4d::Identity();
  T_est(1, 3) = 0.2;
  const CloudErrors e = cloud_errors(s, Mat4d::Identity(), T_est);
  EXPECT_TRUE(std::isfinite(e.fontana_err));
  EXPECT_NEAR(e.fontana_err, 0.2, 1e-15);  // the two others are at distance 1, each moved by 0.2
  EXPECT_NEAR(e.mae_m, 0.2, 1e-15);        // RMSE and MAE still use every point
}

TEST(EvalCloud, BackProjectionUsesThePixelCentreConvention) {
  PinholeIntrinsics k;
  k.width = 3, k.height = 2, k.fx = 2, k.fy = 4, k.cx = 1, k.cy = 0.5;
  const std::vector<float> depth{2, 0, 4, 1, 1, 0};
  const auto p = back_project(depth, k);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0], Vec3d(-1, -0.25, 2));  // u 0, v 0: z·((0 − 1)/2, (0 − 0.5)/4, 1)
  EXPECT_EQ(p[1], Vec3d(2, -0.5, 4));
  EXPECT_EQ(p[3], Vec3d(0, 0.125, 1));
  EXPECT_EQ(back_project(depth, k, 2).size(), 2u);
}

TEST(EvalTrajectory, UmeyamaRecoversAKnownSimilarityAndRigidMotion) {
  const std::vector<Vec3d> src = random_points(50, 3);
  const Mat3d R = axis_angle(71, Vec3d(0.2, 1, -0.5));
  const Vec3d t(1.5, -0.3, 2.2);
  for (const double s : {1.0, 2.5}) {
    std::vector<Vec3d> dst;
    for (const Vec3d& p : src) dst.push_back(s * R * p + t);
    const Mat4d T = umeyama(src, dst, s != 1.0);
    EXPECT_LT((T.topLeftCorner<3, 3>() - s * R).norm(), 1e-12);
    EXPECT_LT((T.topRightCorner<3, 1>() - t).norm(), 1e-12);
  }
}

TEST(EvalTrajectory, AGaugeShiftedExactTrajectoryHasZeroError) {
  std::vector<Mat4d> gt, est;
  Mat4d gauge = Mat4d::Identity();
  gauge.topLeftCorner<3, 3>() = axis_angle(40, Vec3d(0, 1, 0));
  gauge.topRightCorner<3, 1>() = Vec3d(3, 1, -2);
  for (int i = 0; i < 6; ++i) {
    Mat4d T = Mat4d::Identity();
    T.topLeftCorner<3, 3>() = axis_angle(15.0 * i, Vec3d(0, 1, 0.1));
    T.topRightCorner<3, 1>() = Vec3d(std::cos(i), 0.1 * i, std::sin(i));
    gt.push_back(T);
    est.push_back(gauge * T);
  }
  for (Alignment a : {Alignment::umeyama_se3, Alignment::anchor}) {
    const TrajectoryErrors e = trajectory_errors(gt, est, a, 0.6, 10);
    EXPECT_LT(e.ate_rmse_m, 1e-12);
    EXPECT_LT(e.rot_max_deg, 1e-10);
    EXPECT_LT(e.rpe_trans_rmse_m, 1e-12);
    EXPECT_LT(e.pair_rre_median_deg, 1e-10);
    EXPECT_EQ(e.pairs, 15u);
    EXPECT_EQ(e.pair_success_rate, 1.0);
  }
  // One view displaced by 0.1 m along x: anchor alignment keeps it, ATE RMSE = 0.1/sqrt(6).
  est[3](0, 3) += 0.1;
  const TrajectoryErrors e = trajectory_errors(gt, est, Alignment::anchor, 0.6, 10);
  Vec3d moved = rigid_inverse(gauge).topLeftCorner<3, 3>() * Vec3d(0.1, 0, 0);
  EXPECT_NEAR(e.ate_rmse_m, moved.norm() / std::sqrt(6.0), 1e-12);
}

TEST(EvalTrajectory, ReportsTheAlignmentItUsed) {
  std::vector<Mat4d> gt, est;
  Mat4d gauge = Mat4d::Identity();
  gauge.topLeftCorner<3, 3>() = axis_angle(25, Vec3d(1, 2, 3));
  gauge.topRightCorner<3, 1>() = Vec3d(-1, 4, 0.5);
  for (int i = 0; i < 5; ++i) {
    Mat4d T = Mat4d::Identity();
    T.topLeftCorner<3, 3>() = axis_angle(20.0 * i, Vec3d(0, 1, 0));
    T.topRightCorner<3, 1>() = Vec3d(std::cos(i), 0.2 * i, std::sin(i));
    gt.push_back(T);
    est.push_back(gauge * T);
  }
  for (Alignment a : {Alignment::umeyama_se3, Alignment::anchor})
    EXPECT_LT((trajectory_errors(gt, est, a, 0.6, 10).T_align - rigid_inverse(gauge)).norm(), 1e-12);
}

TEST(EvalRecon, VoxelMeansAndNearestDistancesEqualBruteForce) {
  const std::vector<Vec3d> p = random_points(3000, 11), q = random_points(500, 12);
  const double voxel = 0.37;
  // Brute force: Open3D's grid (origin = min − voxel/2), mean per occupied cell.
  Vec3d lo = p[0];
  for (const Vec3d& x : p) lo = lo.cwiseMin(x);
  std::map<std::array<long long, 3>, std::pair<Vec3d, int>> cells;
  for (const Vec3d& x : p) {
    const Vec3d r = (x - (lo - Vec3d::Constant(voxel / 2))) / voxel;
    const std::array<long long, 3> key{static_cast<long long>(std::floor(r.x())), static_cast<long long>(std::floor(r.y())),
                                       static_cast<long long>(std::floor(r.z()))};
    auto& c = cells.try_emplace(key, Vec3d::Zero(), 0).first->second;
    c.first += x, ++c.second;
  }
  const std::vector<Vec3d> down = voxel_downsample_mean(p, voxel);
  ASSERT_EQ(down.size(), cells.size());
  std::size_t k = 0;
  for (const auto& [key, c] : cells) EXPECT_LT((down[k++] - c.first / c.second).norm(), 1e-12);
  const std::vector<double> d = nearest_distances(q, p);
  for (std::size_t i = 0; i < q.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (const Vec3d& x : p) best = std::min(best, (x - q[i]).norm());
    EXPECT_DOUBLE_EQ(d[i], best) << i;
  }
}

TEST(EvalRecon, HalfPlaneLiftedByThreeMillimetresHasAnalyticScores) {
  // Truth: a 1 m × 1 m grid on z = 0, 1 cm pitch. Reconstruction: its half x <= 0.5 lifted by 3 mm.
  // Every reconstructed point's nearest truth point is straight below (accuracy 3 mm); a truth
  // point at x > 0.5 is sqrt((x − 0.5)² + 0.003²) from the reconstruction.
  std::vector<Vec3d> truth, recon;
  std::vector<double> comp;
  for (int i = 0; i <= 100; ++i)
    for (int j = 0; j <= 100; ++j) {
      const double x = 0.01 * i, y = 0.01 * j;
      truth.emplace_back(x, y, 0.0);
      if (i <= 50) recon.emplace_back(x, y, 0.003);
      comp.push_back(i <= 50 ? 0.003 : std::hypot(0.01 * (i - 50), 0.003));
    }
  ReconOptions o;
  o.tau_m = 0.025;
  o.voxel_m = 0;
  const ReconErrors e = recon_errors(recon, truth, o);
  EXPECT_EQ(e.points_recon, recon.size());
  EXPECT_EQ(e.points_gt, truth.size());
  EXPECT_NEAR(e.accuracy_mean_m, 0.003, 1e-12);
  EXPECT_NEAR(e.accuracy_median_m, 0.003, 1e-12);
  double comp_mean = 0, comp_sq = 0, below = 0;
  for (double c : comp) comp_mean += c, comp_sq += c * c, below += c < o.tau_m;
  comp_mean /= static_cast<double>(comp.size());
  EXPECT_NEAR(e.completeness_mean_m, comp_mean, 1e-12);
  EXPECT_NEAR(e.completeness_median_m, 0.003, 1e-12);  // 51 of 101 columns are at 3 mm
  EXPECT_NEAR(e.chamfer_l1_m, 0.5 * (0.003 + comp_mean), 1e-12);
  EXPECT_NEAR(e.chamfer_l2_m2, 0.003 * 0.003 + comp_sq / static_cast<double>(comp.size()), 1e-12);
  EXPECT_DOUBLE_EQ(e.precision, 1.0);
  EXPECT_DOUBLE_EQ(e.recall, 53.0 / 101.0);  // columns 0..50 and the two at 1 and 2 cm beyond
  EXPECT_DOUBLE_EQ(e.recall, below / static_cast<double>(comp.size()));
  EXPECT_NEAR(e.fscore, 2 * e.recall / (1 + e.recall), 1e-15);
  ASSERT_EQ(e.curve_tau_m.size(), 40u);
  EXPECT_DOUBLE_EQ(e.curve_recall[19], e.recall);          // the curve passes through τ
  EXPECT_DOUBLE_EQ(e.curve_precision[0], 0.0);             // τ/20 = 1.25 mm < 3 mm
  // The default voxel is τ/2, and an empty cloud is an error, not a crash.
  o.voxel_m = -1;
  EXPECT_DOUBLE_EQ(recon_errors(recon, truth, o).voxel_m, 0.0125);
  EXPECT_THROW((void)recon_errors({}, truth, o), Error);
  EXPECT_THROW((void)recon_errors(recon, {}, o), Error);
}

TEST(EvalStatistics, QuantileMeanStdFollowNumpy) {
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.75), 3.25);  // numpy.quantile([1,2,3,4], 0.75)
  EXPECT_DOUBLE_EQ(quantile({4, 1, 3, 2}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(quantile({5}, 0.95), 5);
  EXPECT_DOUBLE_EQ(quantile({1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 0.95), 9.55);
  EXPECT_DOUBLE_EQ(std_dev({1, 2, 3, 4}), std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(mean({1, 2, 3, 4}), 2.5);
  EXPECT_TRUE(std::isnan(quantile({}, 0.5)));
}

TEST(EvalStatistics, AverageRanksForTies) {
  const std::vector<double> r = average_ranks({5, 6, 7, 8, 7});
  EXPECT_EQ(r, (std::vector<double>{1, 2, 3.5, 5, 3.5}));
}

TEST(EvalStatistics, SpearmanHandComputed) {
  // Ties: ranks y = 1, 2, 3.5, 5, 3.5; Σdx·dy = 8, Σdx² = 10, Σdy² = 9.5 → ρ = 8/sqrt(95).
  const Spearman a = spearman({1, 2, 3, 4, 5}, {5, 6, 7, 8, 7});
  EXPECT_NEAR(a.rho, 8.0 / std::sqrt(95.0), 1e-15);
  EXPECT_NEAR(a.p_value, 0.08858700531354381, 1e-12);  // scipy 1.10.1 spearmanr, same input
  // No ties: Σd² = 10, ρ = 1 − 6·10/(7·48).
  const Spearman b = spearman({1, 2, 3, 4, 5, 6, 7}, {2, 1, 4, 3, 7, 5, 6});
  EXPECT_NEAR(b.rho, 1.0 - 60.0 / 336.0, 1e-15);
  EXPECT_NEAR(b.p_value, 0.023448808345691505, 1e-12);  // scipy 1.10.1
  const Spearman c = spearman({1, 2, 3}, {10, 20, 30});
  EXPECT_DOUBLE_EQ(c.rho, 1.0);
  EXPECT_EQ(c.p_value, 0.0);
  EXPECT_TRUE(std::isnan(spearman({1, 2, 3}, {4, 4, 4}).rho));  // constant input, as scipy
  const Spearman d = spearman({1, 2, std::nan(""), 4}, {1, 3, 2, 2});
  EXPECT_EQ(d.n, 3u);
}

TEST(EvalStatistics, IncompleteBetaAndStudentTClosedForms) {
  EXPECT_NEAR(incomplete_beta(1, 1, 0.3), 0.3, 1e-15);
  EXPECT_NEAR(incomplete_beta(2.5, 1, 0.4), std::pow(0.4, 2.5), 1e-15);
  EXPECT_NEAR(incomplete_beta(3.7, 3.7, 0.5), 0.5, 1e-14);
  for (double t : {0.1, 1.0, 2.5, 30.0}) {
    EXPECT_NEAR(student_t_two_sided_p(t, 1), 1 - 2 / std::numbers::pi * std::atan(t), 1e-14) << t;  // Cauchy
    EXPECT_NEAR(student_t_two_sided_p(t, 2), 1 - t / std::sqrt(2 + t * t), 1e-14) << t;
  }
}

TEST(EvalDepth, TinyImageHandComputed) {
  // Pixels: (g 1, d 1.25), (g 2, d 1.5), gt invalid, prediction invalid.
  const std::vector<float> gt{1, 2, 0, 4}, pred{1.25f, 1.5f, 5, 0};
  const DepthErrors e = depth_errors(pred, gt, {0.1, 100});
  EXPECT_EQ(e.pixels, 2u);
  EXPECT_EQ(e.gt_pixels, 3u);
  EXPECT_DOUBLE_EQ(e.coverage, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(e.abs_rel, 0.25);
  EXPECT_DOUBLE_EQ(e.sq_rel, (0.0625 / 1 + 0.25 / 2) / 2);
  EXPECT_DOUBLE_EQ(e.sq_rel_kitti, (0.0625 + 0.0625) / 2);
  EXPECT_DOUBLE_EQ(e.rmse, std::sqrt((0.0625 + 0.25) / 2));
  EXPECT_DOUBLE_EQ(e.mae, 0.375);
  const double l1 = std::log(1.25), l2 = std::log(0.75);
  EXPECT_NEAR(e.rmse_log, std::sqrt((l1 * l1 + l2 * l2) / 2), 1e-15);
  EXPECT_NEAR(e.silog, std::sqrt((l1 * l1 + l2 * l2) / 2 - std::pow((l1 + l2) / 2, 2)), 1e-15);
  EXPECT_NEAR(e.irmse, std::sqrt((0.04 + 1.0 / 36.0) / 2), 1e-15);
  EXPECT_NEAR(e.imae, (0.2 + 1.0 / 6.0) / 2, 1e-15);
  EXPECT_EQ(e.delta1, 0.0);  // ratio 1.25 is not < 1.25 (strict)
  EXPECT_EQ(e.delta2, 1.0);
  EXPECT_EQ(e.delta3, 1.0);
  EXPECT_DOUBLE_EQ(fraction_improved(pred, {1.5f, 1.9f, 1, 1}, gt, {0.1, 100}), 0.5);
  const DepthErrors none = depth_errors({0, 0, 0, 0}, gt, {0.1, 100});
  EXPECT_EQ(none.pixels, 0u);
  EXPECT_TRUE(std::isnan(none.rmse));
}

// --depth-overlap's mask on an analytic pair: two cameras 0.45 m apart along x, both looking at
// the plane z = 2 (f = 30 px, so the shift is 0.45 · 30 / 2 = 6.75 px, no rounding ties). View 0's
// pixel u lands at u − 6.75 in view 1, rounded to the nearest pixel: seen iff u ≥ 7; view 1's
// pixel u lands at u + 6.75: seen iff u ≤ 32 (width 40). A nearer surface (z = 1) in view 1's columns 10–14 hides
// view 0's columns 17–21 and is itself seen by nobody. A view that sees nothing (all holes) adds
// nothing and has an empty mask.
TEST(EvalDepth, SeenByOtherViewsIsTheAnalyticOverlapWithOcclusion) {
  PinholeIntrinsics k;
  k.width = 40, k.height = 30, k.fx = k.fy = 30.0, k.cx = 19.5, k.cy = 14.5;
  std::vector<std::vector<float>> depth(3, std::vector<float>(k.pixel_count(), 2.0f));
  for (int v = 0; v < k.height; ++v)
    for (int u = 10; u < 15; ++u) depth[1][static_cast<std::size_t>(v * k.width + u)] = 1.0f;
  std::fill(depth[2].begin(), depth[2].end(), 0.0f);
  std::vector<Mat4d> poses(3, Mat4d::Identity());
  poses[1](0, 3) = 0.45;
  poses[2](0, 3) = -3.0;
  const std::vector<std::uint8_t> m0 = seen_by_other_views(k, depth, poses, 0), m1 = seen_by_other_views(k, depth, poses, 1),
                                  m2 = seen_by_other_views(k, depth, poses, 2);
  std::size_t mismatches = 0, seen0 = 0;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * k.width + u);
      const bool want0 = u >= 7 && !(u >= 17 && u <= 21);
      const bool want1 = u <= 32 && !(u >= 10 && u <= 14);
      mismatches += (m0[i] != 0) != want0;
      mismatches += (m1[i] != 0) != want1;
      mismatches += m2[i] != 0;
      seen0 += m0[i];
    }
  EXPECT_EQ(mismatches, 0u);
  EXPECT_EQ(seen0, static_cast<std::size_t>((40 - 7 - 5) * 30));
  // Wrong shapes are errors, not out-of-range reads.
  EXPECT_THROW((void)seen_by_other_views(k, depth, {poses[0], poses[1]}, 0), synthreg::Error);
  EXPECT_THROW((void)seen_by_other_views(k, depth, poses, 3), synthreg::Error);
  depth[1].pop_back();
  EXPECT_THROW((void)seen_by_other_views(k, depth, poses, 0), synthreg::Error);
}
