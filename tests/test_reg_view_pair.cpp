// Every built-in method on a real synthgen view pair of the bundled room (ideal sensor, 320×240,
// exact depth back-projected here with the dataset's intrinsics), from perturbations of 10° /
// 0.2 m about the target's centroid: a coarse stage (max_correspondence_distance 0.3 m) then a
// fine stage (0.03 m) must land within RRE < 0.05° and RTE < 1 mm of T_gt = inv(T_w,target)·T_w,source.
// icp_p2p, color6d_icp and color_icp are not run here: they do not meet the bound on this pair
// (known limits, docs/registration.md "Tests"), so running them asserted nothing and cost most of
// the file's time; test_reg_room_convergence covers every method.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <memory>

#include "synthreg/dataset.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"
#include "test_reg_shapes.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {
namespace {

using namespace test_shapes;

std::string synthgen() {
  if (const char* env = std::getenv("SYNTHREG_SYNTHGEN")) return env;
  return SYNTHREG_SYNTHGEN;
}

Cloud view_cloud(const Dataset& d, std::size_t view) {
  Cloud s = voxel_downsample(test_shapes::exact_view_cloud(d, view), 0.015);
  estimate_normals(s, 20, Vec3d::Zero());
  estimate_covariances(s, 20, 1e-3);
  return s;
}

class RegViewPair : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>("regview");
    const fs::path out = dir_->path() / "room";
    const std::string cmd = synthgen() + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
                            " --views 12 --width 320 --height 240 --sensor ideal -q -o " + out.string() + " > " +
                            (dir_->path() / "log.txt").string() + " 2>&1";
    const int status = std::system(cmd.c_str());
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
      error_ = "synthgen failed: " + cmd;
      return;
    }
    const Dataset d = open_dataset(out);
    source_ = std::make_unique<Cloud>(view_cloud(d, 0));
    target_ = std::make_unique<Cloud>(view_cloud(d, 1));
    T_gt_ = d.views[1].T_world_camera.inverse() * d.views[0].T_world_camera;
  }
  static void TearDownTestSuite() {
    source_.reset();
    target_.reset();
    dir_.reset();
  }
  static inline std::unique_ptr<test::TempDir> dir_;
  static inline std::unique_ptr<Cloud> source_, target_;
  static inline Mat4d T_gt_ = Mat4d::Identity();
  static inline std::string error_;
};

TEST_P(RegViewPair, CoarseThenFineReachesTheTruth) {
  ASSERT_TRUE(error_.empty()) << error_;
  const std::string method = GetParam();
  const Mat4d C = translation(centroid(target_->points));
  for (const Mat4d& T_pert : {pose(10.0, Vec3d(1, 2, 3), Vec3d(0.05, 0.0, 0.0)),
                              pose(5.0, Vec3d(-1, 0.5, 1), Vec3d(0.12, -0.1, 0.12))}) {
    Mat4d T = C * T_pert * C.inverse() * T_gt_;
    MethodParams coarse = {{"max_correspondence_distance", "0.3"}, {"max_iterations", "60"}};
    MethodParams fine = {{"max_correspondence_distance", "0.03"}, {"max_iterations", "100"},
                         {"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}};
    if (method == "multiscale_icp") {
      coarse = {{"distance_factor", "3"}};
      fine = {{"distance_factor", "3"}, {"voxel_0", "0.03"}, {"voxel_1", "0.02"}, {"voxel_2", "0"},
              {"iterations_2", "100"}, {"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}};
    }
    if (const char* extra = std::getenv("SYNTHREG_TEST_EXTRA_PARAM")) {  // debugging aid: key=value
      const std::string kv = extra;
      coarse[kv.substr(0, kv.find('='))] = kv.substr(kv.find('=') + 1);
      fine[kv.substr(0, kv.find('='))] = kv.substr(kv.find('=') + 1);
    }
    for (const MethodParams& stage : {coarse, fine}) {
      const RegistrationResult r = make_registration(method, stage)->align(*source_, *target_, T);
      ASSERT_EQ(r.status, synthreg::reg::Status::ok) << method << ": " << r.reason;
      T = r.T_target_source;
      const auto [e_r, e_t] = pose_error(T, T_gt_);
      std::printf("[ stage    ] %s: %d iterations, RRE %.4f deg, RTE %.2f mm\n", method.c_str(), r.iterations, e_r, 1e3 * e_t);
    }
    const auto [rre, rte] = pose_error(T, T_gt_);
    EXPECT_LT(rre, 0.05) << method;
    EXPECT_LT(rte, 1e-3) << method;
    std::printf("[ measured ] %s: RRE %.5f deg, RTE %.4f mm\n", method.c_str(), rre, 1e3 * rte);
  }
}

INSTANTIATE_TEST_SUITE_P(Reg, RegViewPair,
                         ::testing::Values("icp_p2l", "gicp", "color6d_gicp", "multiscale_icp"));

}  // namespace
}  // namespace synthreg::reg
