// The pcl_* peer methods (registration/peers/pcl_backend.cpp: PCL 1.13's GICP, GICP6D and NDT
// behind our interface) on the analytic corner scene and on a synthgen ideal room view pair, from
// 5° / 5 cm about the target's centroid, against the exact truth; pcl_gicp against our gicp on the
// same clouds and covariances; bad input is a per-problem "failed" with a reason, never a crash.
// The bounds are the measured errors (printed as "[ measured ]") with a margin. Skipped when
// SynthReg was built without PCL (then only the "not built" status is checked).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"
#include "test_reg_shapes.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {
namespace {

using namespace test_shapes;

bool pcl_built() {
  const std::vector<std::string> names = registration_names();
  return std::find(names.begin(), names.end(), "pcl_gicp") != names.end();
}

struct Bound {
  double rre_deg, rte_m;
};

RegistrationResult run(const std::string& method, const Cloud& source, const Cloud& target, const Mat4d& T_guess,
                       const MethodParams& params = {}) {
  return make_registration(method, params)->align(source, target, T_guess);
}

void expect_reaches(const std::string& tag, const std::string& method, const Cloud& source, const Cloud& target,
                    const Mat4d& T_guess, const Mat4d& T_gt, Bound bound, const MethodParams& params = {}) {
  const RegistrationResult r = run(method, source, target, T_guess, params);
  ASSERT_EQ(r.status, synthreg::reg::Status::ok) << tag << " " << method << ": " << r.reason;
  const auto [rre, rte] = pose_error(r.T_target_source, T_gt);
  std::printf("[ measured ] %s %s: RRE %.2e deg, RTE %.3e mm, %d iterations, fitness %.4f, rmse %.3e m, converged %d\n",
              tag.c_str(), method.c_str(), rre, 1e3 * rte, r.iterations, r.fitness, r.rmse, r.converged ? 1 : 0);
  EXPECT_LT(rre, bound.rre_deg) << tag << " " << method;
  EXPECT_LT(rte, bound.rte_m) << tag << " " << method;
  EXPECT_GT(r.iterations, 0) << tag << " " << method;
  EXPECT_GT(r.fitness, 0.5) << tag << " " << method;
  ASSERT_FALSE(r.log.empty());
  EXPECT_EQ(r.log.back().fitness, r.fitness);
}

Cloud with_covariances(Cloud c) {
  estimate_covariances(c, 20, 1e-3);
  return c;
}

TEST(RegPcl, AnalyticScene) {
  if (!pcl_built()) GTEST_SKIP() << "SynthReg was built without PCL";
  const Mat4d T_gt = pose(25.0, Vec3d(0.3, -1.0, 0.4), Vec3d(0.3, -0.2, 0.5));
  const Cloud target = with_covariances(corner_scene(0.025));
  const Cloud source = transformed(target, T_gt.inverse());
  const Mat4d C = translation(centroid(target.points));
  const Mat4d T_guess = C * pose(5.0, Vec3d(-1, 0.5, 1), Vec3d(0.03, -0.03, 0.03)) * C.inverse() * T_gt;
  // The same samples in both clouds: the truth is the optimum, and what is left is PCL's float
  // arithmetic and its BFGS gradient tolerance (measured 1.6e-3° / 0.019 mm GICP, 2.2e-3° /
  // 0.025 mm GICP6D; NDT at 0.1 m voxels for this 1 m scene 8.5e-3° / 0.17 mm).
  expect_reaches("corner", "pcl_gicp", source, target, T_guess, T_gt, {0.005, 5e-5});
  expect_reaches("corner", "pcl_gicp6d", source, target, T_guess, T_gt, {0.006, 6e-5});
  expect_reaches("corner", "pcl_ndt", source, target, T_guess, T_gt, {0.02, 4e-4}, {{"resolution", "0.1"}});
}

class RegPclRoom : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!pcl_built()) return;
    dir_ = std::make_unique<test::TempDir>("regpcl");
    const fs::path out = dir_->path() / "room";
    const char* env = std::getenv("SYNTHREG_SYNTHGEN");
    const std::string synthgen = env ? env : SYNTHREG_SYNTHGEN;
    const std::string cmd = synthgen + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
                            " --views 12 --width 320 --height 240 --sensor ideal -q -o " + out.string();
    if (test::run_status(cmd) != 0) {
      error_ = "synthgen failed: " + cmd;
      return;
    }
    const Dataset d = open_dataset(out);
    auto view = [&](std::size_t v) {
      Cloud s = voxel_downsample(exact_view_cloud(d, v), 0.015);
      estimate_normals(s, 20, Vec3d::Zero());
      return with_covariances(std::move(s));
    };
    source_ = std::make_unique<Cloud>(view(0));
    target_ = std::make_unique<Cloud>(view(1));
    T_gt_ = d.views[1].T_world_camera.inverse() * d.views[0].T_world_camera;
    const Mat4d C = translation(centroid(target_->points));
    T_guess_ = C * pose(5.0, Vec3d(1, 2, 3), Vec3d(0.05, 0.0, -0.0)) * C.inverse() * T_gt_;
  }
  static void TearDownTestSuite() {
    source_.reset();
    target_.reset();
    dir_.reset();
  }
  void SetUp() override {
    if (!pcl_built()) GTEST_SKIP() << "SynthReg was built without PCL";
    ASSERT_TRUE(error_.empty()) << error_;
  }
  static inline std::unique_ptr<test::TempDir> dir_;
  static inline std::unique_ptr<Cloud> source_, target_;
  static inline Mat4d T_gt_ = Mat4d::Identity(), T_guess_ = Mat4d::Identity();
  static inline std::string error_;
};

// Different samplings of the two views, so the optimum is near, not at, the truth (measured:
// GICP 4.8e-3° / 0.38 mm, GICP6D 2.3e-3° / 0.23 mm, NDT at its 0.15 m default 7.9e-3° / 0.19 mm).
TEST_F(RegPclRoom, GicpAndGicp6dReachTheTruth) {
  expect_reaches("room", "pcl_gicp", *source_, *target_, T_guess_, T_gt_, {0.015, 8e-4});
  expect_reaches("room", "pcl_gicp6d", *source_, *target_, T_guess_, T_gt_, {0.01, 6e-4});
}

TEST_F(RegPclRoom, NdtReachesItsBound) {
  expect_reaches("room", "pcl_ndt", *source_, *target_, T_guess_, T_gt_, {0.025, 6e-4});
}

// The same clouds, covariances, schedule and iteration budget: PCL's BFGS and our Gauss–Newton
// minimise the same GICP cost over the same correspondences, so they land on the same optimum
// up to their stopping rules and PCL's float arithmetic: measured 4.5e-4° / 0.066 mm apart (ours
// 110 Gauss–Newton iterations over the 3 stages, PCL 95 BFGS-solved ones), asserted at ~3×.
TEST_F(RegPclRoom, PclGicpAgreesWithOurs) {
  const MethodParams tight = {{"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}, {"max_iterations", "100"}};
  const RegistrationResult ours = run("gicp", *source_, *target_, T_guess_, tight);
  const RegistrationResult peer = run("pcl_gicp", *source_, *target_, T_guess_, tight);
  ASSERT_EQ(ours.status, synthreg::reg::Status::ok) << ours.reason;
  ASSERT_EQ(peer.status, synthreg::reg::Status::ok) << peer.reason;
  const auto [dr, dt] = pose_error(peer.T_target_source, ours.T_target_source);
  std::printf("[ measured ] room pcl_gicp vs gicp: %.2e deg, %.3e mm; fitness %.5f vs %.5f; %d vs %d iterations\n", dr,
              1e3 * dt, peer.fitness, ours.fitness, peer.iterations, ours.iterations);
  EXPECT_LT(dr, 0.0015);
  EXPECT_LT(dt, 2e-4);
  EXPECT_NEAR(peer.fitness, ours.fitness, 1e-3);
}

// Bad input: a per-problem "failed" with the reason and the guess as the estimate, never a crash
// or an exception; bad parameters are errors naming the method.
TEST(RegPcl, BadInputIsAFailedStatus) {
  const Mat4d I = Mat4d::Identity();
  const Cloud target = with_covariances(corner_scene(0.05));
  Cloud empty;
  Cloud collinear;
  for (int i = 0; i < 3; ++i) collinear.points.emplace_back(0.1 * i, 0.0, 0.0);
  Cloud nan = target;
  nan.points[7].y() = std::numeric_limits<double>::quiet_NaN();
  Cloud line = target;  // enough points, all on one line
  for (std::size_t i = 0; i < line.size(); ++i) line.points[i] = Vec3d(0.001 * static_cast<double>(i), 0.0, 0.0);
  Cloud bare = target;
  bare.covariances.clear();
  bare.colors.clear();
  for (const char* m : {"pcl_gicp", "pcl_gicp6d", "pcl_ndt"}) {
    for (const auto& [what, cloud] : {std::pair<const char*, const Cloud*>{"empty", &empty}, {"collinear 3", &collinear},
                                     {"NaN point", &nan}, {"collinear", &line}}) {
      for (const bool as_source : {true, false}) {
        const RegistrationResult r = as_source ? run(m, *cloud, target, I) : run(m, target, *cloud, I);
        EXPECT_EQ(r.status, synthreg::reg::Status::failed) << m << " " << what;
        EXPECT_FALSE(r.reason.empty()) << m << " " << what;
        EXPECT_EQ(r.T_target_source, I) << m << " " << what;
      }
    }
    if (!pcl_built()) {
      const RegistrationResult r = run(m, target, target, I);
      EXPECT_EQ(r.status, synthreg::reg::Status::failed);
      EXPECT_NE(r.reason.find("not built"), std::string::npos) << r.reason;
      continue;
    }
    if (std::string(m) != "pcl_ndt") {
      const RegistrationResult r = run(m, bare, target, I);
      EXPECT_EQ(r.status, synthreg::reg::Status::failed) << m;
      EXPECT_NE(r.reason.find(std::string(m) == "pcl_gicp" ? "covariances" : "colours"), std::string::npos) << r.reason;
    }
    // Far apart: no correspondences at all within the distance.
    const RegistrationResult far = run(m, target, target, translation(Vec3d(10, 0, 0)));
    EXPECT_EQ(far.status, synthreg::reg::Status::failed) << m;
    EXPECT_FALSE(far.reason.empty()) << m;
    std::printf("[ measured ] %s far apart: %s\n", m, far.reason.c_str());
  }
  if (!pcl_built()) return;
  EXPECT_THROW((void)make_registration("pcl_gicp", {{"resolution", "0.1"}}), Error);
  EXPECT_THROW((void)make_registration("pcl_ndt", {{"coarse_correspondence_distance", "0.1"}}), Error);
  EXPECT_THROW((void)make_registration("pcl_ndt", {{"outlier_ratio", "1"}}), Error);
  EXPECT_THROW((void)make_registration("pcl_gicp6d", {{"lab_weight", "-1"}}), Error);
  EXPECT_THROW((void)make_registration("pcl_gicp", {{"max_iterations", "0.5"}}), Error);
}

}  // namespace
}  // namespace synthreg::reg
