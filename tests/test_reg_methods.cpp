// Every built-in method on an analytic scene (tests/test_reg_shapes.hpp) from a known transform:
// forward, inverse (source and target swapped) and shifted (both clouds 120 m from the origin),
// from perturbations up to 10° and 0.2 m, must reach RRE < 0.05° and RTE < 1 mm. Also: the same
// problem at 1 and 2 threads gives a bit-identical pose; degenerate input fails cleanly; the
// registry and parameters behave.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"
#include "test_reg_shapes.hpp"

namespace synthreg::reg {
namespace {

using namespace test_shapes;

const std::vector<std::string> kMethods = {"icp_p2p",     "icp_p2l",      "gicp",          "color_icp",
                                           "color6d_icp", "color6d_gicp", "multiscale_icp"};

MethodParams tight(const std::string& method) {
  MethodParams p = {{"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}};
  if (method != "multiscale_icp") {
    p["max_correspondence_distance"] = "0.5";
    p["max_iterations"] = "300";
  } else {
    p["distance_factor"] = "5";  // 0.5 m at the 0.1 m level: the perturbation reaches 0.37 m
    p["iterations_2"] = "100";
    p["voxel_2"] = "0";  // full resolution last: voxel means of a 2 cm cloud at 1 cm move points by mm
  }
  return p;
}

struct Problem {
  Cloud source, target;
  Mat4d T_target_source;
};

Cloud with_covariances(Cloud c) {
  estimate_covariances(c, 20, 1e-3);
  return c;
}

/// target = the scene; source = the same scene seen from T_gt⁻¹. `shift` moves both far away.
Problem make_problem(bool inverse, const Vec3d& shift) {
  const Mat4d T_gt = pose(25.0, Vec3d(0.3, -1.0, 0.4), Vec3d(0.3, -0.2, 0.5));
  Cloud scene = corner_scene();
  Problem pr;
  pr.target = scene;
  pr.source = transformed(scene, T_gt.inverse());
  pr.T_target_source = T_gt;
  if (inverse) {
    std::swap(pr.source, pr.target);
    pr.T_target_source = T_gt.inverse();
  }
  const Mat4d S = translation(shift);
  pr.source = with_covariances(transformed(pr.source, S));
  pr.target = with_covariances(transformed(pr.target, S));
  pr.T_target_source = S * pr.T_target_source * S.inverse();
  return pr;
}

const std::vector<Mat4d>& perturbations() {
  static const std::vector<Mat4d> p = {pose(10.0, Vec3d(1, 2, 3), Vec3d(0.0, 0.0, 0.05)),
                                       pose(4.0, Vec3d(-1, 0.5, 1), Vec3d(0.12, -0.1, 0.12)),
                                       pose(10.0, Vec3d(0.2, -1, 0.3), Vec3d(-0.1, 0.1, -0.14))};
  return p;
}

class EveryMethod : public ::testing::TestWithParam<std::string> {};

void expect_solves(const std::string& method, const Problem& pr, const std::string& what) {
  const auto reg = make_registration(method, tight(method));
  int k = 0;
  for (const Mat4d& T_pert : perturbations()) {
    // The perturbation turns about the target's centroid (about the far-away origin, 10° would
    // move a shifted scene by 25 m).
    const Mat4d C = translation(centroid(pr.target.points));
    const Mat4d T_guess = C * T_pert * C.inverse() * pr.T_target_source;
    const RegistrationResult r = reg->align(pr.source, pr.target, T_guess);
    ASSERT_EQ(r.status, synthreg::reg::Status::ok) << method << " " << what << ": " << r.reason;
    const auto [rre, rte] = pose_error(r.T_target_source, pr.T_target_source);
    EXPECT_LT(rre, 0.05) << method << " " << what << " perturbation " << k << ": " << r.iterations << " iterations, "
                         << (r.converged ? "converged" : "not converged");
    EXPECT_LT(rte, 1e-3) << method << " " << what << " perturbation " << k;
    EXPECT_FALSE(r.log.empty());
    EXPECT_GT(r.fitness, 0.9) << method << " " << what;
    ++k;
  }
}

TEST_P(EveryMethod, Forward) { expect_solves(GetParam(), make_problem(false, Vec3d::Zero()), "forward"); }
TEST_P(EveryMethod, Inverse) { expect_solves(GetParam(), make_problem(true, Vec3d::Zero()), "inverse"); }
TEST_P(EveryMethod, Shifted) { expect_solves(GetParam(), make_problem(false, Vec3d(120.0, -80.0, 35.0)), "shifted"); }

TEST_P(EveryMethod, BitIdenticalAtOneAndTwoThreads) {
  const Problem pr = make_problem(false, Vec3d::Zero());
  MethodParams p1 = tight(GetParam()), p2 = tight(GetParam());
  p1["threads"] = "1";
  p2["threads"] = "2";
  const Mat4d T_guess = perturbations()[0] * pr.T_target_source;
  const RegistrationResult a = make_registration(GetParam(), p1)->align(pr.source, pr.target, T_guess);
  const RegistrationResult b = make_registration(GetParam(), p2)->align(pr.source, pr.target, T_guess);
  ASSERT_EQ(a.status, synthreg::reg::Status::ok);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(a.T_target_source(i), b.T_target_source(i)) << GetParam() << " entry " << i;
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.rmse, b.rmse);
}

TEST_P(EveryMethod, DegenerateInputFailsCleanly) {
  const auto reg = make_registration(GetParam());
  const Problem pr = make_problem(false, Vec3d::Zero());
  auto expect_failed = [&](const Cloud& s, const Cloud& t, const char* what) {
    RegistrationResult r;
    EXPECT_NO_THROW(r = reg->align(s, t, Mat4d::Identity())) << what;
    EXPECT_EQ(r.status, synthreg::reg::Status::failed) << GetParam() << ": " << what;
    EXPECT_FALSE(r.reason.empty()) << what;
  };
  Cloud empty;
  expect_failed(empty, pr.target, "empty source");
  expect_failed(pr.source, empty, "empty target");
  Cloud two = select(pr.source, {0, 1});
  expect_failed(two, pr.target, "two points");
  Cloud line;
  for (int i = 0; i < 100; ++i) {
    line.points.emplace_back(0.01 * i, 0.02 * i, 0.0);
    line.normals.push_back(Vec3d::UnitZ());
    line.colors.emplace_back(0.5f, 0.5f, 0.5f);
    line.covariances.push_back(Mat3d::Identity());
  }
  expect_failed(line, pr.target, "collinear source");
  expect_failed(pr.source, line, "collinear target");
  Cloud nan = pr.source;
  nan.points[5].x() = std::numeric_limits<double>::quiet_NaN();
  expect_failed(nan, pr.target, "NaN point");
  Cloud far = transformed(pr.source, translation(Vec3d(50, 0, 0)));
  expect_failed(far, pr.target, "no correspondences");
  Mat4d bad = Mat4d::Identity();
  bad(0, 3) = std::numeric_limits<double>::infinity();
  RegistrationResult r = reg->align(pr.source, pr.target, bad);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
}

TEST_P(EveryMethod, ParametersListEveryKeyAndRoundTrip) {
  const auto reg = make_registration(GetParam());
  EXPECT_EQ(reg->name(), GetParam());
  const nlohmann::json params = reg->parameters();
  ASSERT_TRUE(params.is_object());
  MethodParams back;
  for (const auto& [key, value] : params.items())
    back[key] = value.is_string() ? value.get<std::string>() : value.dump();
  const auto again = make_registration(GetParam(), back);  // every listed key is accepted
  EXPECT_EQ(again->parameters(), params);
  EXPECT_THROW((void)make_registration(GetParam(), {{"no_such_key", "1"}}), Error);
  EXPECT_THROW((void)make_registration(GetParam(), {{"kernel", "cauchy"}}), Error);
}

INSTANTIATE_TEST_SUITE_P(Reg, EveryMethod, ::testing::ValuesIn(kMethods));

TEST(RegRegistry, NamesAndUnknown) {
  const auto names = registration_names();
  for (const auto& m : kMethods) EXPECT_NE(std::find(names.begin(), names.end(), m), names.end()) << m;
  EXPECT_THROW((void)make_registration("no_such_method"), Error);
  EXPECT_TRUE(make_registration("icp_p2l")->needs().normals);
  EXPECT_TRUE(make_registration("gicp")->needs().covariances);
  EXPECT_TRUE(make_registration("color_icp")->needs().colors);
  EXPECT_FALSE(make_registration("icp_p2p")->needs().normals);
}

TEST(RegSolver, RobustKernelsDownweightOutliers) {
  EXPECT_EQ(robust_weight(RobustKernel::none, 0.01, 5.0), 1.0);
  EXPECT_EQ(robust_weight(RobustKernel::huber, 0.01, 0.005), 1.0);
  EXPECT_DOUBLE_EQ(robust_weight(RobustKernel::huber, 0.01, 0.04), 0.25);
  EXPECT_EQ(robust_weight(RobustKernel::tukey, 0.01, 0.02), 0.0);
  EXPECT_DOUBLE_EQ(robust_weight(RobustKernel::tukey, 0.01, 0.005), 0.75 * 0.75);
  // With gross outliers planted in the source, Tukey still lands on the truth.
  Problem pr = make_problem(false, Vec3d::Zero());
  for (std::size_t i = 0; i < pr.source.size(); i += 10) pr.source.points[i] += Vec3d(0.03, -0.02, 0.025);
  const auto reg = make_registration("icp_p2l", {{"kernel", "tukey"}, {"kernel_scale", "0.02"},
                                                 {"max_correspondence_distance", "0.1"}, {"max_iterations", "100"},
                                                 {"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}});
  const RegistrationResult r = reg->align(pr.source, pr.target, pose(3.0, Vec3d(0, 0, 1), Vec3d(0.02, 0, 0)) * pr.T_target_source);
  ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
  const auto [rre, rte] = pose_error(r.T_target_source, pr.T_target_source);
  EXPECT_LT(rre, 0.05);
  EXPECT_LT(rte, 1e-3);
}

TEST(RegSolver, LevenbergMarquardtConverges) {
  const Problem pr = make_problem(false, Vec3d::Zero());
  MethodParams p = tight("gicp");
  p["optimizer"] = "lm";
  const RegistrationResult r = make_registration("gicp", p)->align(pr.source, pr.target, perturbations()[2] * pr.T_target_source);
  ASSERT_EQ(r.status, synthreg::reg::Status::ok) << r.reason;
  const auto [rre, rte] = pose_error(r.T_target_source, pr.T_target_source);
  EXPECT_LT(rre, 0.05);
  EXPECT_LT(rte, 1e-3);
}

TEST(RegSolver, Se3ExpMatchesAngleAxis) {
  Vec6d d;
  d << 0.1, -0.2, 0.3, 1.0, 2.0, 3.0;
  const Mat4d T = se3_exp(d);
  const Mat3d R = Eigen::AngleAxisd(d.head<3>().norm(), d.head<3>().normalized()).toRotationMatrix();
  EXPECT_LT((T.topLeftCorner<3, 3>() - R).norm(), 1e-12);
  // The anchored increment leaves the anchor's image as exp(δ) would leave the origin's.
  const Vec3d c(100, -50, 20);
  const Mat4d A = anchored_exp(d, c);
  EXPECT_LT((A.topLeftCorner<3, 3>() * c + A.topRightCorner<3, 1>() - (c + T.topRightCorner<3, 1>())).norm(), 1e-9);
}

}  // namespace
}  // namespace synthreg::reg
