// IKCP pose refinement (Algorithm 1, docs/ikcp.md) on analytic clouds with a known transform:
// forward, inverse and shifted problems, the K = 1 / σ_c → ∞ limit against an independent
// sensor-covariance GICP written here, thread determinism, and degenerate input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <random>

#include "synthreg/error.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/registration/kdtree.hpp"

using namespace synthreg;
using namespace synthreg::reg;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Mat4d pose(double rx, double ry, double rz, const Vec3d& t) {
  const Mat3d R = (Eigen::AngleAxisd(rz, Vec3d::UnitZ()) * Eigen::AngleAxisd(ry, Vec3d::UnitY()) *
                   Eigen::AngleAxisd(rx, Vec3d::UnitX())).toRotationMatrix();
  return make_pose(R, t);
}

double rre_deg(const Mat4d& a, const Mat4d& b) {
  return rotation_angle(a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>()) / kDeg;
}
double rte_m(const Mat4d& a, const Mat4d& b) { return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm(); }

Vec3f pattern(const Vec3d& w) {
  // A smooth colour field on the world surfaces (linear RGB).
  return {static_cast<float>(0.5 + 0.4 * std::sin(3.0 * w.x())), static_cast<float>(0.5 + 0.4 * std::cos(2.0 * w.z())),
          static_cast<float>(0.5 + 0.3 * std::sin(2.5 * w.y() + w.x()))};
}

/// A room corner seen from a camera at the origin looking down +z (world = this frame): floor
/// y = 1, back wall z = 3.5, side wall x = −1.6, and a sphere. Samples on a grid of `step`
/// shifted by `offset` (so two clouds never share samples), then mapped by T_frame_world
/// into the cloud's own frame; covariances are sensor covariances of a camera at that frame's
/// origin (σ_a = 1 mm, σ_l = 0.5 mm).
Cloud corner_cloud(double step, double offset, const Mat4d& T_frame_world) {
  Cloud c;
  const auto add = [&](const Vec3d& w, const Vec3d& n) {
    c.points.push_back(w);
    c.normals.push_back(n);
    c.colors.push_back(pattern(w));
  };
  for (double x = -1.6 + offset; x < 1.6; x += step)
    for (double z = 1.0 + offset; z < 3.5; z += step) add({x, 1.0, z}, {0, -1, 0});
  for (double x = -1.6 + offset; x < 1.6; x += step)
    for (double y = -1.0 + offset; y < 1.0; y += step) add({x, y, 3.5}, {0, 0, -1});
  for (double z = 1.0 + offset; z < 3.5; z += step)
    for (double y = -1.0 + offset; y < 1.0; y += step) add({-1.6, y, z}, {1, 0, 0});
  const Vec3d centre(0.6, 0.5, 2.5);
  const double r = 0.4;
  const int rings = static_cast<int>(std::numbers::pi * r / step);
  for (int i = 0; i < rings; ++i) {
    const double th = (i + 0.5 + offset / step) * std::numbers::pi / rings;
    const int seg = std::max(3, static_cast<int>(2 * std::numbers::pi * r * std::sin(th) / step));
    for (int s = 0; s < seg; ++s) {
      const double ph = (s + offset / step) * 2 * std::numbers::pi / seg;
      const Vec3d n(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      if (n.z() > 0.3) continue;  // the back side faces away from the camera
      add(centre + r * n, n);
    }
  }
  c = transformed(c, T_frame_world);
  c.covariances.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Vec3d& p = c.points[i];
    c.covariances[i] = sensor_covariance(p / p.z(), 0.001, 0.0005);
  }
  return c;
}

struct Pair {
  Cloud source, target;
  Mat4d T_gt;  // target ← source
};

Pair make_pair() {
  Pair p;
  const Mat4d T_target_world = pose(2 * kDeg, -8 * kDeg, 1 * kDeg, Vec3d(0.15, -0.02, 0.1));
  p.source = corner_cloud(0.03, 0.0, Mat4d::Identity());
  p.target = corner_cloud(0.03, 0.013, T_target_world);
  p.T_gt = T_target_world;
  return p;
}

IkcpOptions fast_options(int k) {
  IkcpOptions o = ikcp_options("ikcp_k" + std::to_string(k), {});
  return o;
}

const Pair& pair() {
  static const Pair p = make_pair();
  return p;
}

}  // namespace

// The acceptance: from <= 10 deg / 0.2 m (rotations about the target camera, so scene
// points move up to ~0.6 m) every preset converges to < 0.05 deg / 1 mm. Needs the annealed
// gate and scale of docs/ikcp.md steps 1-2.
TEST(Ikcp, ConvergesFromPerturbationsForwardInverseShifted) {
  const Pair& p = pair();
  const std::vector<Mat4d> perturbations = {pose(10 * kDeg, 0, 0, Vec3d(0.2, 0, 0)), pose(0, -7 * kDeg, 5 * kDeg, Vec3d(0, 0.1, -0.15)),
                                            pose(-4 * kDeg, 6 * kDeg, -6 * kDeg, Vec3d(-0.1, -0.1, 0.1))};
  for (int k : {1, 5, 10}) {
    const IkcpOptions o = fast_options(k);
    for (const Mat4d& dT : perturbations) {
      // Forward.
      RegistrationResult r = ikcp_align(p.source, p.target, dT * p.T_gt, o);
      ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
      EXPECT_LT(rre_deg(r.T_target_source, p.T_gt), 0.05) << "k=" << k;
      EXPECT_LT(rte_m(r.T_target_source, p.T_gt), 1e-3) << "k=" << k;
      EXPECT_FALSE(r.log.empty());
      // Inverse: target onto source.
      const Mat4d T_inv = rigid_inverse(p.T_gt);
      r = ikcp_align(p.target, p.source, dT * T_inv, o);
      ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
      EXPECT_LT(rre_deg(r.T_target_source, T_inv), 0.05) << "inverse k=" << k;
      EXPECT_LT(rte_m(r.T_target_source, T_inv), 1e-3) << "inverse k=" << k;
    }
    // Shifted: the whole target moved far away (1 km); the problem, guess included, moves with
    // it (shift · dT · T_gt: the same perturbation about the shifted target frame; dT · shift
    // would rotate about a point 1 km away, ~120 m of initial error).
    const Mat4d shift = pose(0, 0, 0, Vec3d(1000.0, -500.0, 250.0));
    const Cloud far_target = transformed(p.target, shift);
    const RegistrationResult r = ikcp_align(p.source, far_target, shift * perturbations[1] * p.T_gt, o);
    ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
    EXPECT_LT(rre_deg(r.T_target_source, shift * p.T_gt), 0.05) << "shifted k=" << k;
    EXPECT_LT(rte_m(r.T_target_source, shift * p.T_gt), 1e-3) << "shifted k=" << k;
  }
}

TEST(Ikcp, ConvergesFromOtherLargePerturbations) {
  // Other directions than the acceptance test's (fixed seed, 10° about a random axis, 0.2 m in
  // a random direction), so the schedule is not fitted to those three.
  const Pair& p = pair();
  std::mt19937 rng(20261217);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 3; ++trial) {
    const Vec3d axis = Vec3d(g(rng), g(rng), g(rng)).normalized();
    const Vec3d t = Vec3d(g(rng), g(rng), g(rng)).normalized() * 0.2;
    const Mat4d dT = make_pose(Eigen::AngleAxisd(10 * kDeg, axis).toRotationMatrix(), t);
    const RegistrationResult r = ikcp_align(p.source, p.target, dT * p.T_gt, fast_options(10));
    ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
    EXPECT_LT(rre_deg(r.T_target_source, p.T_gt), 0.05) << "trial " << trial;
    EXPECT_LT(rte_m(r.T_target_source, p.T_gt), 1e-3) << "trial " << trial;
  }
}

namespace {

/// Sensor-covariance GICP (Segal 2009 with the given per-point covariances), written
/// independently of ikcp.cpp: nearest neighbour within the gate, cost Σ eᵀ(R C_i Rᵀ + C_j)⁻¹ e,
/// Gauss–Newton with a left increment.
Mat4d reference_gicp(const Cloud& source, const Cloud& target, Mat4d T, double gate, int iterations, double tol) {
  const KdTree tree(target.points);
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    const Mat3d R = T.topLeftCorner<3, 3>();
    for (std::size_t i = 0; i < source.size(); ++i) {
      const Vec3d x = R * source.points[i] + T.topRightCorner<3, 1>();
      std::size_t j = 0;
      double d2 = 0;
      if (!tree.nearest(x, j, d2) || d2 > gate * gate) continue;
      const Mat3d info = (R * source.covariances[i] * R.transpose() + target.covariances[j]).inverse();
      const Vec3d e = x - target.points[j];
      Eigen::Matrix<double, 3, 6> J;
      J << 0, x.z(), -x.y(), 1, 0, 0, -x.z(), 0, x.x(), 0, 1, 0, x.y(), -x.x(), 0, 0, 0, 1;
      H += J.transpose() * info * J;
      b += J.transpose() * info * e;
    }
    const Eigen::Matrix<double, 6, 1> d = -H.ldlt().solve(b);
    const double angle = d.head<3>().norm();
    const Mat3d dR = angle > 0 ? Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix() : Mat3d::Identity();
    T = make_pose(dR, d.tail<3>()) * T;
    if (d.head<3>().norm() < tol && d.tail<3>().norm() < tol) break;
  }
  return T;
}

}  // namespace


TEST(Ikcp, K1AndK5ConvergeFromModeratePerturbations) {
  const Pair& p = pair();
  for (int k : {1, 5})
  for (const Mat4d& dT : {pose(3 * kDeg, 0, 0, Vec3d(0.05, 0, 0)), pose(0, -2 * kDeg, 2 * kDeg, Vec3d(0, 0.03, -0.04))}) {
    const RegistrationResult r = ikcp_align(p.source, p.target, dT * p.T_gt, fast_options(k));
    ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
    EXPECT_LT(rre_deg(r.T_target_source, p.T_gt), 0.05);
    EXPECT_LT(rte_m(r.T_target_source, p.T_gt), 1e-3);
  }
}

TEST(Ikcp, K1WithoutColourIsSensorCovarianceGicp) {
  const Pair& p = pair();
  IkcpOptions o = ikcp_options("ikcp_k1", {{"sigma_c", "0"}, {"outlier_mahalanobis", "0"}, {"surface_sigma", "0"},
                                           {"anneal", "0"}, {"overrelax_max", "0"}, {"max_iterations", "100"},
                                           {"translation_tolerance", "1e-10"}, {"rotation_tolerance", "1e-10"}});
  const Mat4d guess = pose(2 * kDeg, -1 * kDeg, 1 * kDeg, Vec3d(0.02, 0.01, -0.01)) * p.T_gt;
  const RegistrationResult r = ikcp_align(p.source, p.target, guess, o);
  ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
  const Mat4d ref = reference_gicp(p.source, p.target, guess, o.max_correspondence_distance, 100, 1e-10);
  EXPECT_LT(rre_deg(r.T_target_source, ref), 1e-6);
  EXPECT_LT(rte_m(r.T_target_source, ref), 1e-8);
  // And it is a different method once colour and K > 1 are on (the test can fail).
  const RegistrationResult r10 = ikcp_align(p.source, p.target, guess, fast_options(10));
  EXPECT_GT(rte_m(r10.T_target_source, ref), 1e-8);
}

// Over-relaxation (docs/ikcp.md step 5) shortens the path, not the answer: from the same
// guess the plain EM iteration, run long enough to meet the tolerances, and the over-relaxed
// one stop at the same pose, the over-relaxed one in fewer iterations.
TEST(Ikcp, OverrelaxationReachesThePlainFixedPointSooner) {
  // Kinect-like noise (5 mm along the ray, 1.5 mm across) on both clouds: there the K soft
  // matches per point drag and the plain iteration creeps.
  Pair p = pair();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Cloud* c : {&p.source, &p.target}) {
    for (std::size_t i = 0; i < c->size(); ++i) {
      const Vec3d a = c->points[i] / c->points[i].z();
      c->covariances[i] = sensor_covariance(a, 0.005, 0.0015);
      const Eigen::LLT<Mat3d> llt(c->covariances[i]);
      c->points[i] += llt.matrixL() * Vec3d(normal(rng), normal(rng), normal(rng));
    }
  }
  const Mat4d guess = pose(4 * kDeg, -3 * kDeg, 2 * kDeg, Vec3d(0.08, -0.05, 0.06)) * p.T_gt;
  IkcpOptions plain = fast_options(10);
  plain.overrelax_max = 0.0;
  plain.max_iterations = 2000;
  plain.rotation_tolerance = plain.translation_tolerance = 1e-9;
  IkcpOptions relaxed = plain;
  relaxed.overrelax_max = 10.0;
  const RegistrationResult a = ikcp_align(p.source, p.target, guess, plain);
  const RegistrationResult b = ikcp_align(p.source, p.target, guess, relaxed);
  ASSERT_EQ(a.status, synthreg::reg::Status::ok) << a.reason;
  ASSERT_EQ(b.status, synthreg::reg::Status::ok) << b.reason;
  ASSERT_TRUE(a.converged);
  ASSERT_TRUE(b.converged);
  EXPECT_LT(rre_deg(a.T_target_source, b.T_target_source), 1e-5);
  EXPECT_LT(rte_m(a.T_target_source, b.T_target_source), 1e-7);
  EXPECT_LT(2 * b.iterations, a.iterations) << "plain " << a.iterations << ", over-relaxed " << b.iterations;
  std::printf("iterations to 1e-9: plain %d, over-relaxed %d\n", a.iterations, b.iterations);
}

TEST(Ikcp, BitIdenticalAcrossThreadCounts) {
  const Pair& p = pair();
  IkcpOptions o = fast_options(10);
  const Mat4d guess = pose(5 * kDeg, 2 * kDeg, 0, Vec3d(0.1, 0, 0.05)) * p.T_gt;
  o.threads = 1;
  const RegistrationResult a = ikcp_align(p.source, p.target, guess, o);
  o.threads = 2;
  const RegistrationResult b = ikcp_align(p.source, p.target, guess, o);
  ASSERT_EQ(a.status, synthreg::reg::Status::ok);
  EXPECT_EQ(std::memcmp(a.T_target_source.data(), b.T_target_source.data(), sizeof(double) * 16), 0);
  ASSERT_EQ(a.log.size(), b.log.size());
  for (std::size_t i = 0; i < a.log.size(); ++i) EXPECT_EQ(a.log[i].rmse, b.log[i].rmse);
}

TEST(Ikcp, DegenerateInputFailsWithReason) {
  const Pair& p = pair();
  const IkcpOptions o = fast_options(10);
  Cloud empty;
  RegistrationResult r = ikcp_align(empty, p.target, Mat4d::Identity(), o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
  EXPECT_NE(r.reason.find("source"), std::string::npos);
  r = ikcp_align(p.source, empty, Mat4d::Identity(), o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);

  Cloud line;
  for (int i = 0; i < 100; ++i) {
    line.points.emplace_back(0.01 * i, 0.0, 2.0);
    line.normals.emplace_back(0, 0, -1);
    line.colors.emplace_back(0.5f, 0.5f, 0.5f);
    line.covariances.push_back(Mat3d::Identity() * 1e-6);
  }
  r = ikcp_align(line, line, Mat4d::Identity(), o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
  EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;

  Cloud nan_cloud = p.source;
  nan_cloud.points[5].x() = std::nan("");
  r = ikcp_align(nan_cloud, p.target, p.T_gt, o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
  EXPECT_NE(r.reason.find("finite"), std::string::npos) << r.reason;

  Cloud no_cov = p.source;
  no_cov.covariances.clear();
  r = ikcp_align(no_cov, p.target, p.T_gt, o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);

  // No overlap at all: the target far beyond the gate.
  r = ikcp_align(p.source, transformed(p.target, pose(0, 0, 0, Vec3d(50, 0, 0))), p.T_gt, o);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
}

TEST(Ikcp, ParametersAndNames) {
  EXPECT_EQ(ikcp_options("ikcp_k1", {}).k, 1);
  EXPECT_EQ(ikcp_options("ikcp_k5", {}).k, 5);
  EXPECT_EQ(ikcp_options("ikcp_k10", {}).k, 10);
  EXPECT_EQ(ikcp_options("ikcp_k7", {}).k, 7);
  EXPECT_EQ(ikcp_options("ikcp", {{"k", "3"}}).k, 3);
  EXPECT_THROW((void)ikcp_options("ikcp_k10", {{"nope", "1"}}), Error);
  EXPECT_THROW((void)ikcp_options("ikcp_k10", {{"k", "0"}}), Error);
  EXPECT_THROW((void)ikcp_options("gicp", {}), Error);
  const auto m = make_ikcp("ikcp_k10", {{"sigma_c", "0.2"}});
  EXPECT_EQ(m->name(), "ikcp_k10");
  EXPECT_EQ(m->parameters().at("sigma_c").get<double>(), 0.2);
  EXPECT_TRUE(m->needs().normals);
  EXPECT_TRUE(m->needs().colors);
}
