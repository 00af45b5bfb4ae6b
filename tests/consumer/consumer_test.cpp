// A module's own GoogleTest on a SynthReg fixture: render the bundled room in memory, register
// one of its problems with point-to-plane ICP and score the estimate against the exact truth.
#include <gtest/gtest.h>

#include <filesystem>

#include <synthreg/fixture.hpp>
#include <synthreg/registration/registration.hpp>

TEST(Consumer, PointToPlaneIcpOnTheBundledRoom) {
  synthreg::fixture::Options options{.views = 8, .width = 160, .height = 120, .seed = 4};
  options.problems.t_hi = 0.05;       // misplacements up to 5 cm per axis ...
  options.problems.rot_hi_deg = 5.0;  // ... and 5 degrees
  const auto fx = synthreg::fixture::Fixture::room(options);
  ASSERT_FALSE(fx.problems().empty());

  const synthreg::Problem& p = fx.problems().front();
  // Point-to-plane ICP, coarse (0.3 m correspondences) then fine (0.03 m), on 1.5 cm voxels.
  const auto coarse = synthreg::reg::make_registration("icp_p2l", {{"max_correspondence_distance", "0.3"}});
  const auto fine = synthreg::reg::make_registration("icp_p2l", {{"max_correspondence_distance", "0.03"}, {"max_iterations", "100"}});
  const auto source = fx.cloud_for(*fine, p.source, 0.015), target = fx.cloud_for(*fine, p.target, 0.015);
  const auto result = fine->align(source, target, coarse->align(source, target, fx.initial_guess(p)).T_target_source);

  const auto start = fx.score(p, fx.initial_guess(p));
  const auto score = fx.score(p, result.T_target_source);
  std::printf("problem %llu: start %.3f deg / %.4f m -> icp_p2l %.5f deg / %.6f m (rmse %.6f m)\n",
              static_cast<unsigned long long>(p.id), start.rre_deg, start.rte_m, score.rre_deg, score.rte_m, score.rmse_m);
  EXPECT_LT(score.rre_deg, 0.1);
  EXPECT_LT(score.rte_m, 0.005);
  EXPECT_LT(fx.score(p, fx.truth(p)).rmse_m, 1e-12);
}

TEST(Consumer, FindsTheBundledScenesOfTheInstalledPackage) {
  // find_package(synthreg) defines SYNTHREG_PACKAGE_SCENE_DIR for targets linking the fixture library.
  EXPECT_EQ(synthreg::fixture::find_scene("room").parent_path(), std::filesystem::path(SYNTHREG_PACKAGE_SCENE_DIR));
}

TEST(Consumer, ProceduralPlaneNeedsNoFiles) {
  synthreg::fixture::Options options;
  options.poses = {synthreg::Mat4d::Identity()};
  const auto fx = synthreg::fixture::Fixture::from_scene(synthreg::fixture::plane(2.0), options);
  for (const float z : fx.frame(0).exact.depth) ASSERT_EQ(z, 2.0f);
}
