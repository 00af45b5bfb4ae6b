// The cameras. Lens distortion (src/include/synthreg/lens_distortion.hpp): the inverse against
// the forward model, the fold radius against its closed form, a plane seen through a distorted
// depth camera, and synthgen's --distortion / --fisheye / --undistort checked against OpenCV
// (tests/distortion_crosscheck.py: cv2.projectPoints, undistortPointsIter,
// initUndistortRectifyMap). The colour camera (noise_models/color_camera.cpp): the photon
// transfer curve, the camera equation, auto exposure, vignetting, full well, white balance,
// Bayer, JPEG and synthgen's --color-camera / --color-raw files, each against a formula.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <iomanip>
#include <numeric>
#include <sstream>

#include "synthreg/camera.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/jpeg.hpp"
#include "synthreg/noise/color_camera.hpp"
#include "synthreg/poisson.hpp"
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
  // A badly scaled polynomial (k3 / k1 = 3e-14): the fold is still k1's, to 1e-9.
  EXPECT_NEAR(LensDistortion::brown_conrady({-0.3, 0, 0, 0, 1e-14}, "test").max_radius(), 1.0 / std::sqrt(0.9), 1e-9);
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
  const test::RunResult scan = run("--sensor vlp16 -o " + (dir / "x").string());  // the preset's lens on a scanner
  EXPECT_EQ(scan.code, 1) << scan.out;
  EXPECT_NE(scan.out.find("are for image sensors"), std::string::npos) << scan.out;
  // The preset's Brown–Conrady lens, a fisheye, and the pinhole twin of both (same K and poses).
  ASSERT_EQ(run("--undistort -o " + (dir / "fr1").string()).code, 0);
  ASSERT_EQ(run("--fisheye 0.05,-0.02,0.01,-0.003 --undistort -o " + (dir / "fisheye").string()).code, 0);
  ASSERT_EQ(run("--distortion none -o " + (dir / "pinhole").string()).code, 0);
  // Sharded and merged: the same dataset byte for byte, lens, rectified images and all; it
  // names the rectified images in its TUM indexes; synthgen may replace it (every file is its own).
  ASSERT_EQ(run("--undistort --shard 0/2 -o " + (dir / "s0").string()).code, 0);
  ASSERT_EQ(run("--undistort --shard 1/2 -o " + (dir / "s1").string()).code, 0);
  ASSERT_EQ(test::run_command(std::string(SYNTHREG_SYNTHGEN) + " merge -q " + (dir / "s0").string() + " " + (dir / "s1").string() +
                                  " -o " + (dir / "merged").string(),
                              dir / "log.txt")
                .code,
            0);
  const std::vector<std::string> files = test::files_under(dir / "fr1");
  ASSERT_EQ(test::files_under(dir / "merged"), files);
  for (const std::string& f : files) EXPECT_EQ(test::read_text(dir / "merged" / f), test::read_text(dir / "fr1" / f)) << f;
  EXPECT_NE(test::read_text(dir / "fr1" / "rgb.txt").find("0 undistorted/rgb/000000.png"), std::string::npos);
  EXPECT_EQ(run("--undistort --overwrite -o " + (dir / "merged").string()).code, 0);
  for (const char* lens : {"fr1", "fisheye"}) {
    const test::RunResult r = test::run_command(std::string(SYNTHREG_PYTHON) + " " + SYNTHREG_SOURCE_DIR +
                                                    "/tests/distortion_crosscheck.py " + (dir / lens).string() + " " +
                                                    (dir / "pinhole").string(),
                                                dir / "crosscheck.txt");
    EXPECT_EQ(r.code, 0) << r.out;
    EXPECT_NE(r.out.find("distortion crosscheck: ok"), std::string::npos) << r.out;
  }
}

// ---- The colour camera ----------------------------------------------------------------------

// The camera without the parts a test does not look at: fixed exposure, no vignetting, no AWB
// error, no mosaic, plus `extra`.
ColorCamera cmos(KeyValues extra) {
  KeyValues p = {{"auto_exposure", "0"}, {"vignetting_cos4", "0"}, {"awb", "0"}, {"bayer", "0"}};
  for (const auto& [key, value] : extra) p[key] = value;
  return ColorCamera("cmos", p);
}

const PinholeIntrinsics kFlat(200, 200, 400.0, 400.0, 99.5, 99.5);

std::string exact(double value) {
  std::ostringstream s;
  s << std::setprecision(17) << value;
  return s.str();
}

// Mean and variance of channel `c` of a 3-channel raw image.
std::pair<double, double> raw_moments(const std::vector<std::uint16_t>& raw, int c) {
  double sum = 0.0, sum2 = 0.0;
  const std::size_t n = raw.size() / 3;
  for (std::size_t i = 0; i < n; ++i) {
    const double y = raw[3 * i + static_cast<std::size_t>(c)];
    sum += y;
    sum2 += y * y;
  }
  const double mean = sum / static_cast<double>(n);
  return {mean, sum2 / static_cast<double>(n) - mean * mean};
}

// The camera equation with the test's own constants: photo-electrons per second per unit colour.
double electrons_per_second(double qe, double wavelength_nm) {
  const double radiance = 0.05, f_number = 2.0, pitch = 3e-6;  // the cmos defaults
  return qe * radiance * std::numbers::pi / (4 * f_number * f_number) * pitch * pitch /
         (6.62607015e-34 * 299792458.0 / (wavelength_nm * 1e-9));
}

TEST(ColorCamera, PoissonCountsHaveThePoissonLaw) {
  // Both methods (multiplication below 10, PTRS above): mean and variance λ, and P(0) = e^-λ.
  for (const double lambda : {0.7, 3.5, 9.9, 10.0, 42.0, 5000.0}) {
    const KeyedRng rng(11, 0, RngStream::kColorNoise);
    double sum = 0.0, sum2 = 0.0, zeros = 0.0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
      const double k = poisson(rng, static_cast<std::uint64_t>(i), 0, lambda);
      ASSERT_EQ(k, std::floor(k));
      sum += k;
      sum2 += k * k;
      zeros += k == 0 ? 1 : 0;
    }
    const double mean = sum / n, var = sum2 / n - mean * mean;
    EXPECT_NEAR(mean, lambda, 5 * std::sqrt(lambda / n)) << lambda;
    EXPECT_NEAR(var / lambda, 1.0, 0.02) << lambda;
    if (lambda < 5) {
      EXPECT_NEAR(zeros / n, std::exp(-lambda), 5 * std::sqrt(std::exp(-lambda) / n)) << lambda;
    }
  }
}

TEST(ColorCamera, PhotonTransferCurveHasTheSystemGainAsSlope) {
  // EMVA 1288: σ_y² = K² σ_d² + σ_q² + K (μ_y − μ_y,dark). Flat patches at ten exposures, four
  // seeds each; a least-squares line through (μ_y − μ_dark, σ_y²) of the green channel.
  const ColorCamera camera = cmos({{"read_noise_e", "8"}});
  const std::vector<Vec3f> white(kFlat.pixel_count(), Vec3f::Ones());
  const double rate = electrons_per_second(0.55, 540.0);
  std::vector<double> xs, ys;
  double dark_mean = 0.0;
  for (int level = 0; level <= 9; ++level) {
    const double electrons = level == 0 ? 1e-9 : 500.0 * level;  // mean photo-electrons, up to 0.75 of the full well
    const ColorCamera at = cmos({{"read_noise_e", "8"}, {"exposure_s", exact(electrons / rate)}});
    double mean = 0.0, var = 0.0;
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      const auto [m, v] = raw_moments(at.capture(white, kFlat, seed, 0).raw, 1);
      mean += m / 4;
      var += v / 4;
    }
    if (level == 0) dark_mean = mean;
    xs.push_back(mean - dark_mean);
    ys.push_back(var);
  }
  const double n = static_cast<double>(xs.size());
  const double mx = std::accumulate(xs.begin(), xs.end(), 0.0) / n, my = std::accumulate(ys.begin(), ys.end(), 0.0) / n;
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    sxy += (xs[i] - mx) * (ys[i] - my);
    sxx += (xs[i] - mx) * (xs[i] - mx);
  }
  const double slope = sxy / sxx, intercept = my - slope * mx;
  const double K = camera.system_gain();
  EXPECT_NEAR(slope, K, 0.05 * K);
  const double expected_intercept = K * K * 64.0 + 1.0 / 12.0;
  EXPECT_NEAR(intercept, expected_intercept, 0.05 * expected_intercept);
  EXPECT_NEAR(dark_mean, camera.dark_dn(1.0), 0.01);  // K μ_d + black level
  // The camera equation: the mean signal above dark is K · η μ_p, μ_p from radiance, optics and time.
  EXPECT_NEAR(xs.back() / K, 4500.0, 0.005 * 4500.0);
}

TEST(ColorCamera, AutoExposureReachesItsTargetWithTimeOrGain) {
  // A textured scene: 8x8 blocks of radiance from 0.05 to 1.5.
  std::vector<Vec3f> texture(kFlat.pixel_count());
  for (int v = 0; v < kFlat.height; ++v)
    for (int u = 0; u < kFlat.width; ++u)
      texture[static_cast<std::size_t>(v * kFlat.width + u)] = Vec3f::Constant(0.05f + 1.45f * float(((u / 8) * 7 + (v / 8) * 13) % 29) / 28.f);
  for (const float brightness : {1.0f, 0.1f}) {  // the second needs more than the longest exposure: gain
    std::vector<Vec3f> scene = texture;
    for (Vec3f& c : scene) c *= brightness;
    const ColorCamera camera = cmos({{"auto_exposure", "1"}, {"ae_target", "0.25"}});
    const ColorImage image = camera.capture(scene, kFlat, 3, 0);
    const double measured = raw_moments(image.raw, 1).first - camera.dark_dn(image.exposure.analog_gain);
    EXPECT_NEAR(measured, 0.25 * camera.max_dn(), 0.02 * 0.25 * camera.max_dn()) << brightness;
    if (brightness == 1.0f) {
      EXPECT_EQ(image.exposure.analog_gain, 1.0);
      EXPECT_LT(image.exposure.exposure_s, 1.0 / 30.0);
    } else {
      EXPECT_GT(image.exposure.analog_gain, 1.2);
      EXPECT_EQ(image.exposure.exposure_s, 1.0 / 30.0);
    }
  }
}

TEST(ColorCamera, VignettingIsCosFourthTimesThePolynomial) {
  // A wide camera (fx = 100 px over 200 px) under uniform radiance: the mean electrons of each
  // ring of pixels against cos⁴θ (1 + k1 ρ² + k2 ρ⁴) computed here from the pixel's geometry.
  const PinholeIntrinsics wide(200, 200, 100.0, 100.0, 99.5, 99.5);
  const ColorCamera camera = cmos({{"vignetting_cos4", "1"}, {"vignetting_k1", "-0.2"}, {"vignetting_k2", "0.05"}});
  const std::vector<Vec3f> white(wide.pixel_count(), Vec3f::Ones());
  const double t = 1.0 / 30.0, rate = electrons_per_second(0.55, 540.0) * t;
  std::vector<double> measured(10, 0.0), expected(10, 0.0), count(10, 0.0);
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    const ColorImage image = camera.capture(white, wide, seed, 0);
    for (int v = 0; v < wide.height; ++v)
      for (int u = 0; u < wide.width; ++u) {
        const double x = (u - 99.5) / 100.0, y = (v - 99.5) / 100.0, cos2 = 1.0 / (1 + x * x + y * y);
        const double rho2 = ((u - 99.5) * (u - 99.5) + (v - 99.5) * (v - 99.5)) / (0.25 * (200.0 * 200.0 * 2));
        const auto ring = static_cast<std::size_t>(std::min(9.0, std::sqrt(rho2) * 10));
        const std::size_t i = static_cast<std::size_t>(v * wide.width + u);
        measured[ring] += (image.raw[3 * i + 1] - camera.dark_dn(1.0)) / camera.system_gain();
        expected[ring] += rate * cos2 * cos2 * (1 - 0.2 * rho2 + 0.05 * rho2 * rho2);
        count[ring] += 1;
      }
  }
  for (std::size_t ring = 0; ring < 10; ++ring) {
    if (count[ring] < 500) continue;
    EXPECT_NEAR(measured[ring] / expected[ring], 1.0, 0.01) << "ring " << ring;
  }
  EXPECT_LT(expected[9] / count[9], 0.3 * expected[0] / count[0]);  // the corners are darker: a real effect
}

TEST(ColorCamera, FullWellClipsWhereTheModelSays) {
  // Left half at twice the full well, right half at half of it. A full well holds K · FW + black
  // level DN, with only read noise left (the signal no longer follows the light); the right half
  // stays far below it.
  const ColorCamera camera = cmos({{"system_gain_dn_per_e", "0.15"}});
  std::vector<Vec3f> scene(kFlat.pixel_count());
  const double full = 6000.0 / (electrons_per_second(0.55, 540.0) / 30.0);  // colour that fills the well in 1/30 s
  for (int v = 0; v < kFlat.height; ++v)
    for (int u = 0; u < kFlat.width; ++u)
      scene[static_cast<std::size_t>(v * kFlat.width + u)] = Vec3f::Constant(static_cast<float>(u < 100 ? 2 * full : 0.5 * full));
  const ColorImage image = camera.capture(scene, kFlat, 5, 0);
  const double well = 0.15 * 6000 + 32, read_variance = 0.15 * 0.15 * 16 + 1.0 / 12;
  EXPECT_EQ(camera.full_well_dn(1.0), std::round(well));
  double sum = 0.0, sum2 = 0.0, right_max = 0.0;
  for (int v = 0; v < kFlat.height; ++v)
    for (int u = 0; u < kFlat.width; ++u) {
      const double y = image.raw[3 * static_cast<std::size_t>(v * kFlat.width + u) + 1];
      if (u < 100) {
        sum += y;
        sum2 += y * y;
      } else {
        right_max = std::max(right_max, y);
      }
    }
  const double n = static_cast<double>(kFlat.pixel_count()) / 2.0, mean = sum / n;
  EXPECT_NEAR(mean, well, 0.02);
  EXPECT_NEAR(sum2 / n - mean * mean, read_variance, 0.1 * read_variance);
  EXPECT_LT(right_max, 0.15 * (3000 + 10 + 6 * std::sqrt(3000.0)) + 32 + 6);
}

TEST(ColorCamera, WhiteBalanceBayerJpegAndDeterminism) {
  // True white-balance gains: equal radiance in every band gives equal DN, (η_G λ_G) / (η_c λ_c).
  const ColorCamera plain = cmos({});
  const std::vector<Vec3f> grey(kFlat.pixel_count(), Vec3f::Constant(0.5f));
  const ColorImage image = plain.capture(grey, kFlat, 1, 0);
  EXPECT_NEAR(image.exposure.wb_gains_true[0], (0.55 * 540) / (0.40 * 600), 1e-12);
  EXPECT_NEAR(image.exposure.wb_gains_true[2], (0.55 * 540) / (0.45 * 460), 1e-12);
  EXPECT_EQ(image.exposure.wb_gains, image.exposure.wb_gains_true);
  Vec3d mean = Vec3d::Zero();
  for (const Vec3f& c : image.color) mean += c.cast<double>() / static_cast<double>(image.color.size());
  EXPECT_NEAR(mean.x() / mean.y(), 1.0, 0.005);  // balanced: grey stays grey
  EXPECT_NEAR(mean.z() / mean.y(), 1.0, 0.005);
  // The AWB error: log gain ratios with the documented standard deviation over 300 views.
  const ColorCamera awb = cmos({{"awb", "1"}, {"awb_error", "0.03"}});
  double sum2 = 0.0;
  for (std::uint32_t view = 0; view < 300; ++view) {
    const ColorImage v = awb.capture(std::vector<Vec3f>(16, Vec3f::Ones()), PinholeIntrinsics(4, 4, 4, 4, 1.5, 1.5), 9, view);
    sum2 += std::pow(std::log(v.exposure.wb_gains[0] / v.exposure.wb_gains_true[0]), 2);
  }
  EXPECT_NEAR(std::sqrt(sum2 / 300), 0.03, 0.0045);
  // Bayer RGGB: a red scene leaves green and blue sites at the dark level; demosaiced, a grey
  // scene keeps the same mean colour as three sampled channels.
  const ColorCamera bayer = cmos({{"bayer", "1"}});
  const ColorImage red = bayer.capture(std::vector<Vec3f>(kFlat.pixel_count(), Vec3f(0.5f, 0, 0)), kFlat, 2, 0);
  ASSERT_EQ(red.raw_channels, 1);
  double dark_sites = 0.0, red_sites = 0.0;
  for (int v = 0; v < kFlat.height; ++v)
    for (int u = 0; u < kFlat.width; ++u) {
      const double y = red.raw[static_cast<std::size_t>(v * kFlat.width + u)];
      ((u % 2 == 0 && v % 2 == 0) ? red_sites : dark_sites) += y;
    }
  EXPECT_NEAR(dark_sites / (0.75 * double(kFlat.pixel_count())), bayer.dark_dn(1.0), 0.05);
  EXPECT_GT(red_sites / (0.25 * double(kFlat.pixel_count())), bayer.dark_dn(1.0) + 100);
  const ColorImage mosaic = bayer.capture(grey, kFlat, 1, 0);
  Vec3d mosaic_mean = Vec3d::Zero();
  for (const Vec3f& c : mosaic.color) mosaic_mean += c.cast<double>() / static_cast<double>(mosaic.color.size());
  EXPECT_LT((mosaic_mean - mean).norm(), 0.003 * mean.norm());
  // JPEG: the round trip keeps the picture (mean error under 2 grey levels) but is not lossless.
  for (int b = 0; b < 256; ++b) ASSERT_EQ(linear_to_srgb8(srgb8_to_linear(static_cast<std::uint8_t>(b))), b);
  const ColorImage jpeg = cmos({{"jpeg", "1"}, {"jpeg_quality", "75"}}).capture(grey, kFlat, 1, 0);
  double error = 0.0, changed = 0.0;
  for (std::size_t i = 0; i < grey.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const int a = linear_to_srgb8(image.color[i][c]), b = linear_to_srgb8(jpeg.color[i][c]);
      error += std::abs(a - b) / (3.0 * double(grey.size()));
      changed += a != b ? 1 : 0;
    }
  EXPECT_LT(error, 2.0);
  EXPECT_GT(changed, 0.1 * double(grey.size()));
  // One thread or two: the same image.
  ColorImage one, two;
  tbb::task_arena(1).execute([&] { one = bayer.capture(grey, kFlat, 4, 2); });
  tbb::task_arena(2).execute([&] { two = bayer.capture(grey, kFlat, 4, 2); });
  EXPECT_EQ(one.raw, two.raw);
  EXPECT_EQ(one.color, two.color);
}

TEST(ColorCamera, NonsenseParametersAreErrorsNamingThem) {
  for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
           {"exposure_s", "-0.01"}, {"jpeg_quality", "0"}, {"adc_bits", "12.5"}, {"qe_g", "1.5"}, {"bayer", "2"},
           {"vignetting_k1", "-1.2"}, {"ae_target", "1"}}) {
    try {
      (void)ColorCamera("cmos", {{key, value}});
      ADD_FAILURE() << key << "=" << value << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("parameter " + key), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ColorCamera("cmos", {{"shutter", "1"}}), Error);
  EXPECT_THROW(ColorCamera("ideal", {{"exposure_s", "1"}}), Error);
  EXPECT_THROW(ColorCamera("leica", {}), Error);
  EXPECT_THROW((void)jpeg_round_trip(std::vector<std::uint8_t>(12), 2, 2, 0), Error);
}

TEST(ColorCamera, SynthgenWritesTheCamerasImages) {
  // The files are the camera's output for the view's exact colour (gt/color), seed and index.
  const test::TempDir dir("color");
  const fs::path ds = dir / "ds";
  const std::string command = std::string(SYNTHREG_SYNTHGEN) +
                              " --views 2 --width 64 --height 48 --sensor kinect_v1 --seed 7 --color-camera cmos "
                              "--color-param awb_error=0.05 --color-raw -q -o " + ds.string();
  ASSERT_EQ(test::run_command(command, dir / "log.txt").code, 0) << test::read_text(dir / "log.txt");
  const nlohmann::json manifest = nlohmann::json::parse(test::read_text(ds / "dataset.json"));
  EXPECT_EQ(manifest["color_camera"]["model"], "cmos");
  EXPECT_EQ(manifest["color_camera"]["parameters"]["awb_error"], 0.05);
  const ColorCamera camera("cmos", {{"awb_error", "0.05"}});
  const PinholeIntrinsics k(64, 48, 52.5, 52.5, 31.5, 23.5);
  for (std::uint32_t view = 0; view < 2; ++view) {
    const nlohmann::json& entry = manifest["views"][view];
    const ImageData<float> exact = read_image_float(ds / entry["gt_color"].get<std::string>());
    std::vector<Vec3f> radiance(k.pixel_count());
    for (std::size_t i = 0; i < radiance.size(); ++i) radiance[i] = Vec3f(exact.pixels[3 * i], exact.pixels[3 * i + 1], exact.pixels[3 * i + 2]);
    const ColorImage expected = camera.capture(radiance, k, 7, view);
    EXPECT_EQ(read_image_u16(ds / entry["raw"].get<std::string>()).pixels, expected.raw);
    const ImageData<std::uint8_t> rgb = read_image_u8(ds / entry["rgb"].get<std::string>());
    std::size_t differ = 0;
    for (std::size_t i = 0; i < radiance.size(); ++i)
      for (int c = 0; c < 3; ++c) differ += rgb.pixels[3 * i + static_cast<std::size_t>(c)] != linear_to_srgb8(expected.color[i][c]);
    EXPECT_EQ(differ, 0u);
    EXPECT_EQ(entry["color_camera"]["exposure_s"], expected.exposure.exposure_s);
    EXPECT_EQ(entry["color_camera"]["wb_gains"][0], expected.exposure.wb_gains[0]);
  }
  // Bad usage names the option; a dataset with every optional file is one synthgen may replace.
  const test::RunResult raw_ideal = test::run_command(std::string(SYNTHREG_SYNTHGEN) + " --color-raw -q -o " + (dir / "x").string(), dir / "log.txt");
  EXPECT_EQ(raw_ideal.code, 2);
  EXPECT_NE(raw_ideal.out.find("--color-raw needs a colour camera"), std::string::npos) << raw_ideal.out;
  EXPECT_EQ(test::run_command(command + " --overwrite", dir / "log.txt").code, 0) << test::read_text(dir / "log.txt");
}

}  // namespace
