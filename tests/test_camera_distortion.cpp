// Lens distortion (src/include/synthreg/lens_distortion.hpp): the inverse against the forward
// model, the fold radius against its closed form, a plane seen through a distorted depth camera,
// and synthgen's --distortion / --fisheye / --undistort checked against OpenCV
// (tests/distortion_crosscheck.py: cv2.projectPoints, undistortPointsIter, initUndistortRectifyMap).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "synthreg/camera.hpp"
#include "synthreg/error.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;

namespace {

// The TUM RGB-D benchmark's freiburg1 colour camera (the tum_fr1_rgb preset) and a fisheye lens
// of the strength OpenCV's fisheye samples calibrate.
const LensDistortion kFr1 = LensDistortion::brown_conrady({0.2624, -0.9531, -0.0054, 0.0026, 1.1633}, "test");
const LensDistortion kFisheye = LensDistortion::kannala_brandt({0.05, -0.02, 0.01, -0.003}, "test");

// Worst |project(ray_z1(u, v)) - (u, v)| over a 640x480 image, every 7th pixel and the border.
double worst_round_trip(const PinholeIntrinsics& k) {
  double worst = 0.0;
  for (int v = 0; v < k.height; v += (v == 0 || v + 7 >= k.height) ? 1 : 7)
    for (int u = 0; u < k.width; u += (u == 0 || u + 7 >= k.width) ? 1 : 7)
      worst = std::max(worst, (k.project(k.ray_z1(u, v)) - Vec2d(u, v)).norm());
  return worst;
}

TEST(LensDistortion, InverseMeetsTheForwardModelToMachinePrecision) {
  const PinholeIntrinsics fr1(640, 480, 517.3, 516.5, 318.6, 255.3, kFr1);
  EXPECT_NO_THROW(fr1.validate("fr1"));
  EXPECT_LT(worst_round_trip(fr1), 1e-9);
  const PinholeIntrinsics fisheye(640, 480, 300.0, 300.0, 319.5, 239.5, kFisheye);
  EXPECT_NO_THROW(fisheye.validate("fisheye"));
  EXPECT_LT(worst_round_trip(fisheye), 1e-9);
  // The distortion is real: the fr1 corner ray is tens of pixels from the pinhole's.
  const PinholeIntrinsics pinhole(640, 480, 517.3, 516.5, 318.6, 255.3);
  EXPECT_GT((pinhole.project(fr1.ray_z1(0, 0)) - Vec2d(0, 0)).norm(), 20.0);
  // Kannala–Brandt by hand at one point: θ = atan(r), θ_d = θ (1 + k1 θ² + ...), scaled by θ_d / r.
  const Vec2d xy(0.4, -0.3);
  const double r = 0.5, t = std::atan(r), t2 = t * t;
  const double td = t * (1 + t2 * (0.05 + t2 * (-0.02 + t2 * (0.01 - 0.003 * t2))));
  EXPECT_LT((kFisheye.distort(xy) - xy * (td / r)).norm(), 1e-15);
  // Brown–Conrady by hand, tangential terms included.
  const double x = 0.4, y = -0.3, r2 = x * x + y * y, radial = 1 + r2 * (0.2624 + r2 * (-0.9531 + r2 * 1.1633));
  const Vec2d bc(x * radial + 2 * -0.0054 * x * y + 0.0026 * (r2 + 2 * x * x), y * radial + -0.0054 * (r2 + 2 * y * y) + 2 * 0.0026 * x * y);
  EXPECT_LT((kFr1.distort(xy) - bc).norm(), 1e-15);
}

TEST(LensDistortion, FoldRadiusIsTheClosedFormAndBeyondItThereIsNoPoint) {
  // k1 alone: d(r (1 + k1 r²))/dr = 1 + 3 k1 r² = 0 at r = 1/√(-3 k1).
  const LensDistortion barrel = LensDistortion::brown_conrady({-0.3, 0, 0, 0, 0}, "test");
  EXPECT_NEAR(barrel.max_radius(), 1.0 / std::sqrt(0.9), 1e-12);
  EXPECT_TRUE(std::isnan(barrel.distort({0.8, 0.7}).x()));        // r = 1.063 > 1.054
  EXPECT_TRUE(std::isnan(barrel.undistort({0.9, 0.0}).x()));      // beyond the largest distorted radius, 0.703
  EXPECT_NEAR(barrel.undistort(barrel.distort({0.7, 0.3})).x(), 0.7, 1e-14);
  // Kannala–Brandt, k1 alone: 1 + 3 k1 θ² = 0 at θ = 1/√(-3 k1), below 90°.
  const LensDistortion fisheye = LensDistortion::kannala_brandt({-0.2, 0, 0, 0}, "test");
  EXPECT_NEAR(fisheye.max_radius(), std::tan(1.0 / std::sqrt(0.6)), 1e-9);
  EXPECT_TRUE(std::isinf(kFr1.max_radius()));
  EXPECT_TRUE(std::isinf(kFisheye.max_radius()));
  // A camera whose image reaches past the fold is refused, naming a pixel where it folds.
  const PinholeIntrinsics folded(640, 480, 300.0, 300.0, 319.5, 239.5, LensDistortion::brown_conrady({-0.5, 0, 0, 0, 0}, "test"));
  try {
    folded.validate("camera");
    ADD_FAILURE() << "a folding lens model was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera: distortion brown_conrady: the lens model folds at pixel (0, 0)"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW((void)LensDistortion::brown_conrady({NAN, 0, 0, 0, 0}, "test"), Error);
  EXPECT_THROW((void)LensDistortion::from_name("brown_conrady", std::vector<double>{1, 2}, "test"), Error);
}

TEST(LensDistortion, PlaneSeenThroughADistortedDepthCameraBackProjectsOntoThePlane) {
  // The plane z = 2 m, a camera at the origin turned 30° about y: depth varies over the image,
  // so a ray cast or back-projected along the wrong direction leaves the plane.
  const Scene scene = test::make_plane_scene(2.0, 50.0);
  const RayCaster caster(scene, 1);
  const double a = 30.0 * std::numbers::pi / 180.0;
  Mat3d R;
  R << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
  const Mat4d T_world_camera = make_pose(R, Vec3d::Zero());
  for (const LensDistortion& lens : {kFr1, kFisheye}) {
    const PinholeIntrinsics k(160, 120, 129.3, 129.1, 79.7, 63.8, lens);
    const Frame frame = caster.render(k, T_world_camera);
    const reg::Cloud cloud = reg::cloud_from_depth(frame.depth, {}, k, DepthNoise{});
    ASSERT_EQ(cloud.points.size(), k.pixel_count());
    double worst = 0.0;
    for (const Vec3d& p : cloud.points) worst = std::max(worst, std::abs((R * p).z() - 2.0));
    EXPECT_LT(worst, 1e-5) << lens.name();
  }
}

TEST(LensDistortion, SynthgenAgreesWithOpenCv) {
  const test::TempDir dir("distortion");
  const std::string synthgen = std::string(SYNTHREG_SYNTHGEN) + " --camera tum_fr1_rgb --width 160 --height 120 --views 3 -q ";
  const auto run = [&](const std::string& args) { return test::run_command(synthgen + args, dir / "log.txt"); };
  // Bad lens parameters are bad usage (exit 2) naming the option; nothing is written.
  for (const auto& [args, message] : std::vector<std::pair<std::string, std::string>>{
           {"--distortion 0.1,0.2 -o " + (dir / "x").string(), "--distortion takes 5 numbers"},
           {"--distortion 0x1,0,0,0,0 -o " + (dir / "x").string(), "--distortion: '0x1' is not a finite decimal number"},
           {"--fisheye nan,0,0,0 -o " + (dir / "x").string(), "--fisheye: 'nan' is not a finite decimal number"},
           {"--distortion -2,0,0,0,0 -o " + (dir / "x").string(), "--distortion: distortion brown_conrady: the lens model folds"},
           {"--distortion none --undistort -o " + (dir / "x").string(), "--undistort needs a camera with distortion"}}) {
    const test::RunResult r = run(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(message), std::string::npos) << args << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir / "x")) << args;
  }
  // The preset's Brown–Conrady lens, a fisheye, and the pinhole twin of both (same K and poses).
  ASSERT_EQ(run("--undistort -o " + (dir / "fr1").string()).code, 0);
  ASSERT_EQ(run("--fisheye 0.05,-0.02,0.01,-0.003 --undistort -o " + (dir / "fisheye").string()).code, 0);
  ASSERT_EQ(run("--distortion none -o " + (dir / "pinhole").string()).code, 0);
  for (const char* lens : {"fr1", "fisheye"}) {
    const test::RunResult r = test::run_command(std::string(SYNTHREG_PYTHON) + " " + SYNTHREG_SOURCE_DIR +
                                                    "/tests/distortion_crosscheck.py " + (dir / lens).string() + " " +
                                                    (dir / "pinhole").string(),
                                                dir / "crosscheck.txt");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("distortion crosscheck: ok"), std::string::npos) << r.out;
  }
}

}  // namespace
