// The fixture library (fixture/, docs/fixtures.md) against independent truth: analytic depth of
// procedural scenes, the rig and renderer called directly, the dataset synthgen writes for the
// same options, and pose errors of perturbations of known size.
#include "synthreg/fixture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <string>

#include "synthreg/color.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/registration/registration.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::fixture {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Mat3d rotation(double deg, const Vec3d& axis) { return Eigen::AngleAxisd(deg * kDeg, axis.normalized()).toRotationMatrix(); }

// 160×120 kinect_v1 as synthgen --width 160 --height 120 makes it, written out by hand.
PinholeIntrinsics kinect_160x120() {
  PinholeIntrinsics k;
  k.width = 160;
  k.height = 120;
  k.fx = k.fy = 525.0 / 4.0;
  k.cx = 79.5;
  k.cy = 59.5;
  return k;
}

TEST(Fixture, PlaneRendersTheAnalyticDepthAtEveryPixel) {
  const double d = 2.0;
  Options o;
  o.width = 161;
  o.height = 121;
  o.poses = {Mat4d::Identity(), make_pose(rotation(20.0, {0.3, 1.0, 0.0}), Vec3d(0.2, -0.1, 0.3))};
  const Fixture fx = Fixture::from_scene(plane(d, 50.0), o);
  const PinholeIntrinsics& k = fx.intrinsics();
  ASSERT_EQ(fx.size(), 2u);
  double worst_depth = 0.0, worst_range = 0.0, worst_normal = 0.0;
  std::size_t pixels = 0;
  for (std::size_t view = 0; view < fx.size(); ++view) {
    const Mat4d& T = o.poses[view];
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d origin = T.topRightCorner<3, 1>();
    const Frame& f = fx.frame(view).exact;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        // The ray ((u − cx)/fx, (v − cy)/fy, 1) reaches z = d after s units; its z-depth is s.
        const Vec3d ray = k.ray_z1(u, v);
        const double s = (d - origin.z()) / (R * ray).z();
        const std::size_t i = f.index(u, v);
        ASSERT_GT(f.depth[i], 0.f) << "pixel " << u << "," << v;
        worst_depth = std::max(worst_depth, std::abs(f.depth[i] - s) / s);
        worst_range = std::max(worst_range, std::abs(f.range[i] - s * ray.norm()) / (s * ray.norm()));
        worst_normal = std::max(worst_normal, (f.normal[i].cast<double>() - R.transpose() * Vec3d(0, 0, -1)).norm());
        ++pixels;
      }
  }
  EXPECT_EQ(pixels, 2u * 161u * 121u);
  EXPECT_LT(worst_depth, 1e-6);  // float storage: 2^-24 ≈ 6e-8 relative
  EXPECT_LT(worst_range, 1e-6);
  EXPECT_LT(worst_normal, 1e-6);
  // The frontal view: every pixel exactly at d (2.0 is a float).
  EXPECT_TRUE(std::all_of(fx.frame(0).exact.depth.begin(), fx.frame(0).exact.depth.end(), [](float z) { return z == 2.0f; }));
  std::printf("plane: worst relative depth error %.3g, range %.3g, normal %.3g over %zu pixels\n", worst_depth, worst_range,
              worst_normal, pixels);
}

TEST(Fixture, FramesCarryTheRigPosesAndTheRenderersBuffers) {
  const Fixture fx = Fixture::room({.views = 4, .width = 160, .height = 120, .sensor = "kinect_v1", .seed = 1});
  const PinholeIntrinsics k = kinect_160x120();
  EXPECT_EQ(fx.intrinsics().fx, k.fx);
  EXPECT_EQ(fx.intrinsics().fy, k.fy);
  EXPECT_EQ(fx.intrinsics().cx, k.cx);
  EXPECT_EQ(fx.intrinsics().cy, k.cy);
  // The same stages called directly on an independently loaded scene.
  const Scene scene = load_scene(fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf");
  const RayCaster caster(scene);
  RigSpec spec;
  spec.views = 4;
  const Rig rig = make_rig(spec, caster, k, 1);
  ASSERT_EQ(fx.size(), 4u);
  ASSERT_EQ(fx.frames().size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(fx.poses()[i], rig.T_world_camera[i]) << "view " << i;
    EXPECT_EQ(fx.frame(i).T_world_camera, rig.T_world_camera[i]) << "view " << i;
    const Frame ref = caster.render(k, rig.T_world_camera[i]);
    EXPECT_EQ(fx.frame(i).exact.depth, ref.depth) << "view " << i;
    EXPECT_EQ(fx.frame(i).exact.instance, ref.instance) << "view " << i;
  }
  EXPECT_EQ(fx.sensor().name(), "kinect_v1");
}

// The fixture is the dataset synthgen writes for the same options, without the files.
TEST(Fixture, EqualsTheDatasetSynthgenWrites) {
  const Fixture fx = Fixture::room({.views = 8, .width = 160, .height = 120, .sensor = "kinect_v1", .seed = 1});
  test::TempDir dir("fixture");
  const fs::path out = dir / "ds";
  const std::string cmd = std::string(SYNTHREG_SYNTHGEN) + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
                          " --views 8 --width 160 --height 120 --sensor kinect_v1 --seed 1 -q -o " + out.string();
  const test::RunResult run = test::run_command(cmd, dir / "log.txt");
  ASSERT_EQ(run.code, 0) << run.out;
  const Dataset ds = open_dataset(out);
  ASSERT_EQ(ds.views.size(), fx.size());
  for (std::size_t i = 0; i < fx.size(); ++i) {
    EXPECT_EQ(ds.views[i].T_world_camera, fx.poses()[i]) << "view " << i;
    // The depth PNG holds the measurement rounded to millimetres.
    const std::vector<float> png = read_measured_depth(ds, i);
    const Measurement& m = fx.frame(i).measured;
    std::size_t mismatched = 0;
    for (std::size_t p = 0; p < png.size(); ++p) {
      const double mm = m.valid[p] ? std::round(double(m.depth[p]) * 1000.0) : 0.0;
      if (std::abs(double(png[p]) * 1000.0 - mm) > 1e-3) ++mismatched;
    }
    EXPECT_EQ(mismatched, 0u) << "view " << i;
  }
  const std::vector<Problem> written = read_problems_csv(out / "problems.csv");
  ASSERT_EQ(written.size(), fx.problems().size());
  ASSERT_FALSE(written.empty());
  for (std::size_t i = 0; i < written.size(); ++i) {
    const Problem& a = written[i];
    const Problem& b = fx.problems()[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.source, b.source);
    EXPECT_EQ(a.target, b.target);
    EXPECT_EQ(a.overlap, b.overlap);
    EXPECT_EQ(a.T_init, b.T_init) << "problem " << a.id;
    EXPECT_EQ(fx.overlap(a.source, a.target), a.overlap);
  }
  std::printf("synthgen and the fixture agree on %zu views and %zu problems\n", fx.size(), written.size());
}

TEST(Fixture, ProblemTruthComposesWithTheInitialGuess) {
  const Fixture fx = Fixture::room({.views = 6, .width = 160, .height = 120, .seed = 3});
  ASSERT_FALSE(fx.problems().empty());
  for (const Problem& p : fx.problems()) {
    // docs/dataset_format.md: T_gt = inv(T_world_target) · T_world_source; the method starts
    // from T_init · T_gt, T_init the misplacement in target-camera coordinates.
    const Mat4d T_gt = fx.poses()[p.target].inverse() * fx.poses()[p.source];
    EXPECT_LT((fx.truth(p) - T_gt).norm(), 1e-12);
    const Mat4d T_start = fx.initial_guess(p);
    EXPECT_LT((T_start - p.T_init * T_gt).norm(), 1e-12);
    EXPECT_LT((rigid_inverse(p.T_init) * T_start - T_gt).norm(), 1e-12);
    // Its rotation error is the misplacement's angle; its translation error that of T_init
    // applied to the true source origin.
    const Score s = fx.score(p, T_start);
    EXPECT_NEAR(s.rre_deg, p.rot_deg, 1e-9) << "problem " << p.id;
    const Vec3d t_gt = T_gt.topRightCorner<3, 1>();
    const Vec3d moved = p.T_init.topLeftCorner<3, 3>() * t_gt + p.T_init.topRightCorner<3, 1>();
    EXPECT_NEAR(s.rte_m, (moved - t_gt).norm(), 1e-9) << "problem " << p.id;
    EXPECT_GE(p.overlap, 0.3);
  }
}

TEST(Fixture, ScoreOfTheTruthIsZeroAndOfAKnownPerturbationIsItsSize) {
  const Fixture fx = Fixture::room({.views = 8, .width = 160, .height = 120, .seed = 1});
  ASSERT_FALSE(fx.problems().empty());
  const Problem& p = fx.problems().front();
  const Mat4d T_gt = fx.truth(p);

  const Score exact = fx.score(p, T_gt);
  EXPECT_TRUE(exact.valid);
  EXPECT_TRUE(exact.success);
  EXPECT_NEAR(exact.rre_deg, 0.0, 1e-9);
  EXPECT_NEAR(exact.rte_m, 0.0, 1e-12);
  EXPECT_NEAR(exact.rmse_m, 0.0, 1e-12);

  // 1° about an oblique axis through the source camera centre, then 5 cm along another direction.
  const Mat3d R_delta = rotation(1.0, {1.0, -2.0, 0.5});
  Mat4d T_rot = T_gt;
  T_rot.topLeftCorner<3, 3>() = T_gt.topLeftCorner<3, 3>() * R_delta;
  const Vec3d shift = 0.05 * Vec3d(0.3, 0.4, -1.2).normalized();
  Mat4d T_shift = T_gt;
  T_shift.topRightCorner<3, 1>() += shift;
  Mat4d T_both = T_rot;
  T_both.topRightCorner<3, 1>() += shift;

  const Score rot = fx.score(p, T_rot), sh = fx.score(p, T_shift), both = fx.score(p, T_both);
  EXPECT_NEAR(rot.rre_deg, 1.0, 1e-9);
  EXPECT_NEAR(rot.rte_m, 0.0, 1e-12);
  EXPECT_NEAR(sh.rre_deg, 0.0, 1e-9);
  EXPECT_NEAR(sh.rte_m, 0.05, 1e-9);
  EXPECT_NEAR(sh.rmse_m, 0.05, 1e-9);  // a pure translation moves every point by 5 cm
  EXPECT_NEAR(sh.mae_m, 0.05, 1e-9);
  EXPECT_NEAR(both.rre_deg, 1.0, 1e-9);
  EXPECT_NEAR(both.rte_m, 0.05, 1e-9);
  // The rotation's RMSE over the exact source points, computed here from exact_cloud.
  const reg::Cloud src = fx.exact_cloud(p.source);
  double sum = 0.0;
  for (const Vec3d& q : src.points) sum += ((R_delta - Mat3d::Identity()) * q).squaredNorm();
  EXPECT_NEAR(rot.rmse_m, std::sqrt(sum / double(src.size())), 1e-9);
  EXPECT_FALSE(fx.score(p, T_gt * make_pose(rotation(11.0, {0, 1, 0}), Vec3d::Zero())).success);  // regeval's 10°

  Mat4d reflection = T_gt;
  reflection.col(0) *= -1.0;
  const Score bad = fx.score(p, reflection);
  EXPECT_FALSE(bad.valid);
  EXPECT_TRUE(std::isnan(bad.rre_deg));
  EXPECT_NE(bad.reason.find("reflection"), std::string::npos) << bad.reason;
  std::printf("score: 1 deg -> %.12f deg, 5 cm -> %.12f m (rmse %.12f m), 1 deg rmse %.6f m\n", rot.rre_deg, sh.rte_m,
              sh.rmse_m, rot.rmse_m);
}

TEST(Fixture, SameSeedGivesIdenticalFramesAnotherSeedOtherNoise) {
  const Options o{.views = 3, .width = 160, .height = 120, .sensor = "kinect_v1", .seed = 5};
  const Fixture a = Fixture::room(o), b = Fixture::room(o);
  Options o2 = o;
  o2.seed = 6;
  const Fixture c = Fixture::room(o2);
  std::size_t differ = 0, valid = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.frame(i).measured.depth, b.frame(i).measured.depth) << "view " << i;
    EXPECT_EQ(a.frame(i).measured.valid, b.frame(i).measured.valid) << "view " << i;
    EXPECT_EQ(a.frame(i).measured.color, b.frame(i).measured.color) << "view " << i;
    EXPECT_EQ(a.frame(i).exact.depth, c.frame(i).exact.depth) << "view " << i;  // the ring rig does not use the seed
    for (std::size_t p = 0; p < a.frame(i).measured.depth.size(); ++p) {
      valid += a.frame(i).measured.valid[p];
      differ += a.frame(i).measured.valid[p] && c.frame(i).measured.valid[p] &&
                a.frame(i).measured.depth[p] != c.frame(i).measured.depth[p];
    }
  }
  ASSERT_EQ(a.problems().size(), b.problems().size());
  for (std::size_t i = 0; i < a.problems().size(); ++i) EXPECT_EQ(a.problems()[i].T_init, b.problems()[i].T_init);
  EXPECT_GT(differ, valid / 10) << "another seed should draw other noise";
  std::printf("seed 5 vs 6: %zu of %zu valid pixels differ\n", differ, valid);
}

TEST(Fixture, CloudsBackProjectTheMeasuredAndTheExactDepth) {
  const Fixture fx = Fixture::room({.views = 4, .width = 160, .height = 120, .sensor = "kinect_v1", .seed = 2});
  const PinholeIntrinsics& k = fx.intrinsics();
  const CapturedView& v = fx.frame(1);
  const reg::Cloud m = fx.cloud(1);
  const auto valid = static_cast<std::size_t>(std::count(v.measured.valid.begin(), v.measured.valid.end(), std::uint8_t{1}));
  ASSERT_EQ(m.size(), valid);
  ASSERT_GT(valid, k.pixel_count() / 2);
  EXPECT_EQ(m.covariances.size(), valid);
  EXPECT_EQ(m.colors.size(), valid);
  double worst = 0.0;
  for (std::size_t j = 0; j < m.size(); ++j) {
    const std::size_t i = m.pixels[j];
    const int u = static_cast<int>(i % std::size_t(k.width)), row = static_cast<int>(i / std::size_t(k.width));
    worst = std::max(worst, (m.points[j] - double(v.measured.depth[i]) * Vec3d((u - k.cx) / k.fx, (row - k.cy) / k.fy, 1.0)).norm());
  }
  EXPECT_LT(worst, 1e-12);
  const reg::Cloud e = fx.exact_cloud(1);
  const auto surface = static_cast<std::size_t>(std::count_if(v.exact.depth.begin(), v.exact.depth.end(), [](float z) { return z > 0.f; }));
  EXPECT_EQ(e.size(), surface);
  for (std::size_t j = 0; j < e.size(); ++j) {
    ASSERT_NEAR(e.points[j].z(), double(v.exact.depth[e.pixels[j]]), 0.0);
    ASSERT_NEAR(e.normals[j].norm(), 1.0, 1e-12);
    ASSERT_LT(e.normals[j].dot(e.points[j]), 0.0);  // faces the camera
  }
  auto icp = reg::make_registration("icp_p2l");
  const reg::Cloud prepared = fx.cloud_for(*icp, 1, 0.05);
  EXPECT_TRUE(prepared.has_normals());
  EXPECT_LT(prepared.size(), m.size());
  EXPECT_EQ(prepared.normals.size(), prepared.size());
}

// The procedural checker: albedo = material colour × the texel's linear value (sRGB 255 → 1,
// 150 → srgb_to_linear(150/255)), the shading colour of the frontal plane under the fixed lights.
TEST(Fixture, ProceduralTexturesGiveTheirAnalyticAlbedo) {
  Options o;
  o.poses = {Mat4d::Identity()};
  const Fixture fx = Fixture::from_scene(plane(2.0, 50.0, 0.25), o);
  const float base = 0.75f, light = base * 1.0f, dark = base * srgb_to_linear(150.f / 255.f);
  std::size_t n_light = 0, n_dark = 0, other = 0;
  for (const Vec3f& a : fx.frame(0).exact.albedo) {
    if (std::abs(a.x() - light) < 1e-6f && a.x() == a.y() && a.y() == a.z()) ++n_light;
    else if (std::abs(a.x() - dark) < 1e-6f && a.x() == a.y() && a.y() == a.z()) ++n_dark;
    else ++other;
  }
  EXPECT_EQ(other, 0u) << "albedo " << fx.frame(0).exact.albedo[0].transpose() << ", expected " << light << " or " << dark;
  EXPECT_GT(n_light, fx.intrinsics().pixel_count() / 4);
  EXPECT_GT(n_dark, fx.intrinsics().pixel_count() / 4);
}

TEST(Fixture, ProceduralRoomIsClosedAndTheCornerIsAtItsAnalyticDistance) {
  const Fixture room = Fixture::from_scene(box_room(), {.views = 5, .width = 80, .height = 60});
  for (std::size_t i = 0; i < room.size(); ++i) {
    const std::vector<float>& depth = room.frame(i).exact.depth;
    EXPECT_TRUE(std::all_of(depth.begin(), depth.end(), [](float z) { return z > 0.f; })) << "view " << i << " sees out of the room";
    const Vec3d eye = room.poses()[i].topRightCorner<3, 1>();
    EXPECT_LT(eye.cwiseAbs().x(), 2.0);
    EXPECT_LT(eye.cwiseAbs().z(), 1.5);
    EXPECT_GT(eye.y(), 0.0);
    EXPECT_LT(eye.y(), 2.5);
  }
  EXPECT_FALSE(room.problems().empty());
  EXPECT_EQ(room.scene().instance_names.size(), 8u);

  // Looking at the corner from (2, 2, 2): the centre pixel of an odd-sized image sees the origin.
  Options o;
  o.width = 161;
  o.height = 121;
  o.poses = {look_at({2, 2, 2}, {0, 0, 0}, {0, 1, 0})};
  const Fixture c = Fixture::from_scene(corner(), o);
  const Frame& f = c.frame(0).exact;
  EXPECT_NEAR(f.depth[f.index(80, 60)], 2.0 * std::sqrt(3.0), 1e-5);
  // A floor pixel: the ray through pixel (80, 110) meets y = 0 where its world direction says.
  const Mat4d& T = o.poses[0];
  const Vec3d dir = T.topLeftCorner<3, 3>() * c.intrinsics().ray_z1(80, 110);
  EXPECT_NEAR(f.depth[f.index(80, 110)], 2.0 / -dir.y(), 1e-5);
  EXPECT_EQ(f.instance[f.index(80, 110)], 1);  // the floor
}

// regrun's job on a fixture: point-to-plane ICP, a coarse stage (0.3 m correspondences) then a
// fine one (0.03 m), as tests/test_reg_view_pair.cpp runs it on synthgen's files, from starts of
// up to 5° / 5 cm per axis. Measured (seed 4, 18 problems): 15 land within 0.07° / 4 mm (most
// within 0.02° / 1 mm); 3 slide along the room's planes by 0.6–1.2 m (1→2, 3→2, 5→6; not
// investigated: a method question, not a fixture one). The bound is what the method does today,
// so a broken fixture (wrong guess, truth or clouds) fails every problem, not a few.
TEST(Fixture, PointToPlaneIcpOnAFixtureProblemReachesTheTruth) {
  Options o{.views = 8, .width = 160, .height = 120, .seed = 4};
  o.problems.t_hi = 0.05;
  o.problems.rot_hi_deg = 5.0;
  const Fixture fx = Fixture::room(o);
  ASSERT_FALSE(fx.problems().empty());
  auto coarse = reg::make_registration("icp_p2l", {{"max_correspondence_distance", "0.3"}, {"max_iterations", "60"}});
  auto fine = reg::make_registration("icp_p2l", {{"max_correspondence_distance", "0.03"}, {"max_iterations", "100"},
                                                 {"translation_tolerance", "1e-9"}, {"rotation_tolerance", "1e-9"}});
  std::size_t solved = 0;
  double worst_rre = 0.0, worst_rte = 0.0, worst_start = 0.0;
  for (const Problem& p : fx.problems()) {
    const reg::Cloud source = fx.cloud_for(*fine, p.source, 0.015), target = fx.cloud_for(*fine, p.target, 0.015);
    const reg::RegistrationResult r1 = coarse->align(source, target, fx.initial_guess(p));
    const reg::RegistrationResult r2 = fine->align(source, target, r1.T_target_source);
    const Score s = fx.score(p, r2.T_target_source);
    worst_rre = std::max(worst_rre, s.rre_deg);
    worst_rte = std::max(worst_rte, s.rte_m);
    worst_start = std::max(worst_start, fx.score(p, fx.initial_guess(p)).rre_deg);
    solved += s.rre_deg < 0.1 && s.rte_m < 0.005;
  }
  std::printf("icp_p2l: %zu of %zu problems within 0.1 deg / 5 mm (starts up to %.2f deg); worst %.4f deg, %.5f m\n", solved,
              fx.problems().size(), worst_start, worst_rre, worst_rte);
  EXPECT_GE(solved, fx.problems().size() * 4 / 5);
}

TEST(Fixture, BundledScenesAreFoundByNameAndAMissingOneIsAnError) {
  EXPECT_EQ(find_scene("tabletop").filename(), "tabletop.gltf");
  EXPECT_TRUE(fs::is_regular_file(find_scene("street")));
  EXPECT_EQ(find_scene("room", SYNTHREG_BUILD_SCENE_DIR), fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf");
  try {
    (void)Fixture::bundled("no_such_scene");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_scene.gltf"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("looked in"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)Fixture::from_scene(plane(), {.sensor = "vlp16"}), Error);  // a scan model is not an image sensor
  EXPECT_THROW((void)Fixture::from_scene(plane(), {.width = 0}), Error);
}

}  // namespace
}  // namespace synthreg::fixture
