// Scan models (vlp16, hdl64, tls) measured against their formulas (docs/sensors/lidar.md):
// ring elevations, points per revolution, range noise, intensity vs incidence, detection and
// dropout, determinism across thread counts, the scan PLY file, and synthgen end to end.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "synthreg/error.hpp"
#include "synthreg/noise/lidar.hpp"
#include "synthreg/scan_ply.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// An analytic sphere around the origin, seen from inside: every ray hits at normal incidence.
Scene enclosing_sphere(double radius) {
  Scene s;
  s.spheres.push_back(Sphere{Vec3f::Zero(), static_cast<float>(radius), -1, 1});
  s.instance_names.push_back("sphere");
  return s;
}

Mat4d identity() { return Mat4d::Identity(); }

struct Stats {
  double mean = 0.0, std = 0.0, within3 = 0.0;
};

Stats range_error_stats(const Scan& scan, double sigma) {
  Stats s;
  const auto n = static_cast<double>(scan.points.size());
  double sum = 0.0, sum2 = 0.0, inside = 0.0;
  for (const ScanPoint& p : scan.points) {
    const double e = double(p.range) - double(p.range_gt);
    sum += e;
    sum2 += e * e;
    if (std::abs(e) <= 3.0 * sigma) inside += 1.0;
  }
  s.mean = sum / n;
  s.std = std::sqrt(std::max(0.0, sum2 / n - s.mean * s.mean));
  s.within3 = inside / n;
  return s;
}

bool same_points(const Scan& a, const Scan& b) {
  if (a.points.size() != b.points.size()) return false;
  for (std::size_t i = 0; i < a.points.size(); ++i) {
    const ScanPoint &p = a.points[i], &q = b.points[i];
    if (p.point != q.point || p.intensity != q.intensity || p.ring != q.ring || p.azimuth != q.azimuth || p.time != q.time ||
        p.range_gt != q.range_gt || p.range != q.range || p.instance != q.instance)
      return false;
  }
  return true;
}

}  // namespace

TEST(Vlp16, SixteenRingsAtTheTableElevations) {
  const Scene scene = enclosing_sphere(20.0);
  const RayCaster caster(scene, 2);
  const auto model = make_scan_model("vlp16");
  const Scan scan = model->scan(caster, identity(), 1, 0);
  // Table of sensors.md §2.4 (laser id order), sorted: ring r sits at -15 + 2r degrees.
  std::map<int, double> worst;
  std::set<int> rings;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const Vec3d p = scan.exact_point(i);
    const double elevation = std::asin(p.z() / p.norm()) / kDeg;
    const int ring = scan.points[i].ring;
    rings.insert(ring);
    worst[ring] = std::max(worst[ring], std::abs(elevation - (-15.0 + 2.0 * ring)));
  }
  EXPECT_EQ(rings.size(), 16u);
  EXPECT_EQ(*rings.begin(), 0);
  EXPECT_EQ(*rings.rbegin(), 15);
  double max_dev = 0.0;
  for (const auto& [ring, dev] : worst) max_dev = std::max(max_dev, dev);
  EXPECT_LT(max_dev, 0.01) << "worst ring elevation deviation (deg)";
  std::printf("vlp16: %zu points, worst ring elevation deviation %.2e deg\n", scan.points.size(), max_dev);
  RecordProperty("max_ring_elevation_error_deg", std::to_string(max_dev));
}

TEST(Vlp16, PointsPerRevolutionAsConfigured) {
  const Scene scene = enclosing_sphere(20.0);
  const RayCaster caster(scene, 2);
  for (const double step : {0.2, 0.4}) {
    const auto model = make_scan_model("vlp16", {{"azimuth_step_deg", std::to_string(step)}});
    const Scan scan = model->scan(caster, identity(), 1, 0);
    const auto columns = static_cast<std::size_t>(std::llround(360.0 / step));
    EXPECT_EQ(scan.beams, columns * 16);
    EXPECT_EQ(scan.points.size(), columns * 16) << "step " << step;
    // Every column fires all 16 lasers; azimuth grows with time at 10 Hz; one revolution < 0.1 s.
    double t_max = 0.0;
    for (const ScanPoint& p : scan.points) t_max = std::max(t_max, double(p.time));
    EXPECT_LT(t_max, 0.1);
    EXPECT_GT(t_max, 0.099);
  }
  const auto hdl = make_scan_model("hdl64");
  const Scan h = hdl->scan(caster, identity(), 1, 0);
  std::set<int> rings;
  for (const ScanPoint& p : h.points) rings.insert(p.ring);
  EXPECT_EQ(rings.size(), 64u);
  EXPECT_EQ(h.points.size(), 2000u * 64u);
}

TEST(Vlp16, FiringTimesAndAzimuthFollowTheTiming) {
  const Scene scene = enclosing_sphere(20.0);
  const RayCaster caster(scene, 2);
  const auto model = make_scan_model("vlp16");
  const Scan scan = model->scan(caster, identity(), 1, 0);
  ASSERT_EQ(scan.points.size(), 28800u);
  // Beam order: column-major, lasers in firing order; laser k fires k·2.304 µs into its cycle.
  for (std::size_t i : {std::size_t{0}, std::size_t{17}, std::size_t{16 * 900 + 5}}) {
    const std::size_t column = i / 16, laser = i % 16;
    const double t = double(column) * (0.2 / 3600.0) + double(laser) * 2.304e-6;
    EXPECT_NEAR(scan.points[i].time, t, 1e-7);
    EXPECT_NEAR(scan.points[i].azimuth, std::fmod(2.0 * std::numbers::pi * 10.0 * t, 2.0 * std::numbers::pi), 1e-5);
    const Vec3d p = scan.exact_point(i);
    double az = std::atan2(p.y(), p.x());
    if (az < 0) az += 2.0 * std::numbers::pi;
    EXPECT_NEAR(az, scan.points[i].azimuth, 1e-5);
  }
}

TEST(Vlp16, RangeNoiseMatchesSigma) {
  const Scene scene = enclosing_sphere(20.0);
  const RayCaster caster(scene, 2);
  const auto model = make_scan_model("vlp16");
  const Scan scan = model->scan(caster, identity(), 7, 3);
  const Stats s = range_error_stats(scan, 0.03);
  EXPECT_GT(s.within3, 0.99);
  EXPECT_NEAR(s.std, 0.03, 0.15 * 0.03) << "measured std " << s.std;
  std::printf("vlp16: range error std %.5f m (sigma 0.03), %.3f %% within 3 sigma\n", s.std, 100.0 * s.within3);
  EXPECT_NEAR(s.mean, 0.0, 4.0 * 0.03 / std::sqrt(double(scan.points.size())));
  for (const ScanPoint& p : scan.points) ASSERT_NEAR(p.range_gt, 20.0, 1e-4);
  // σ is the parameter, not a constant: doubling it doubles the std.
  const auto wide = make_scan_model("vlp16", {{"range_sigma", "0.06"}});
  EXPECT_NEAR(range_error_stats(wide->scan(caster, identity(), 7, 3), 0.06).std, 0.06, 0.15 * 0.06);
  const auto exact = make_scan_model("vlp16", {{"range_sigma", "0"}});
  EXPECT_EQ(range_error_stats(exact->scan(caster, identity(), 7, 3), 0.03).std, 0.0);
}

TEST(Tls, RangeNoiseMatchesSigmaAndPatternIsDense) {
  const Scene scene = enclosing_sphere(10.0);
  const RayCaster caster(scene, 2);
  const auto model = make_scan_model("tls", {{"step_deg", "0.5"}});
  const Scan scan = model->scan(caster, identity(), 3, 1);
  EXPECT_EQ(scan.beams, 720u * 201u);  // 360/0.5 columns × (100/0.5 + 1) rows (-40..+60 deg)
  EXPECT_EQ(scan.points.size(), scan.beams);
  const Stats s = range_error_stats(scan, 0.005);
  EXPECT_NEAR(s.std, 0.005, 0.15 * 0.005) << "measured std " << s.std;
  std::printf("tls: %zu points, range error std %.6f m (sigma 0.005)\n", scan.points.size(), s.std);
  EXPECT_GT(s.within3, 0.99);
  double el_min = 90, el_max = -90;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const Vec3d p = scan.exact_point(i);
    const double el = std::asin(p.z() / p.norm()) / kDeg;
    el_min = std::min(el_min, el);
    el_max = std::max(el_max, el);
  }
  EXPECT_NEAR(el_min, -40.0, 1e-3);
  EXPECT_NEAR(el_max, 60.0, 1e-3);
  // The minimum range is honoured: a 1 m sphere is too close for the VZ-400 (1.5 m).
  const Scene near = enclosing_sphere(1.0);
  const RayCaster near_caster(near, 2);
  EXPECT_TRUE(model->scan(near_caster, identity(), 3, 1).points.empty());
}

TEST(Vlp16, IntensityIsAlbedoTimesCosIncidence) {
  // A white wall 5 m in front (plane z = 5 facing the sensor, sensor x along world +z).
  const Scene scene = test::make_plane_scene(5.0, 60.0);
  const RayCaster caster(scene, 2);
  Mat4d T_world_sensor = Mat4d::Identity();
  T_world_sensor.topLeftCorner<3, 3>() << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // columns: x_s = +z, y_s = +x, z_s = +y
  const auto model = make_scan_model("vlp16", {{"range_sigma", "0"}});
  const Scan scan = model->scan(caster, T_world_sensor, 1, 0);
  ASSERT_GT(scan.points.size(), 5000u);
  // Binned by incidence, intensity falls as cos θ (documented law: I = ρ cos θ, ρ = 1 here).
  double worst = 0.0;
  std::map<int, std::pair<double, int>> bins;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const double cos_theta = 5.0 / double(scan.points[i].range_gt);
    worst = std::max(worst, std::abs(double(scan.points[i].intensity) - cos_theta));
    auto& b = bins[static_cast<int>(std::acos(cos_theta) / kDeg / 10.0)];
    b.first += scan.points[i].intensity;
    b.second += 1;
  }
  EXPECT_LT(worst, 2e-3);
  double previous = 2.0;
  for (const auto& [bin, acc] : bins) {
    const double mean = acc.first / acc.second;
    EXPECT_LT(mean, previous) << "bin " << bin;
    previous = mean;
  }
  EXPECT_GE(bins.size(), 6u);
}

TEST(Vlp16, DetectionThresholdAndRandomDropout) {
  const Scene wall = test::make_plane_scene(5.0, 60.0);
  const RayCaster caster(wall, 2);
  Mat4d T_world_sensor = Mat4d::Identity();
  T_world_sensor.topLeftCorner<3, 3>() << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  // Detected iff ρ cos θ >= min_reflectivity (r / max_range)²: with cos θ = 5/r, min 1, max 20:
  // 5/r >= r²/400, so r <= 2000^(1/3) = 12.599 m.
  const auto model = make_scan_model("vlp16", {{"range_sigma", "0"}, {"min_reflectivity", "1"}, {"max_range", "20"}});
  const Scan scan = model->scan(caster, T_world_sensor, 1, 0);
  double far = 0.0;
  for (const ScanPoint& p : scan.points) far = std::max(far, double(p.range_gt));
  EXPECT_LE(far, std::cbrt(2000.0) + 1e-3);
  EXPECT_GT(far, std::cbrt(2000.0) - 0.2);

  const Scene sphere = enclosing_sphere(20.0);
  const RayCaster sphere_caster(sphere, 2);
  const auto lossy = make_scan_model("vlp16", {{"dropout_probability", "0.3"}});
  const Scan s = lossy->scan(sphere_caster, identity(), 1, 0);
  const double kept = double(s.points.size()) / double(s.beams);
  EXPECT_NEAR(kept, 0.7, 4.0 * std::sqrt(0.21 / double(s.beams)));
}

TEST(Vlp16, DivergenceMixesReturnsAtDepthEdges) {
  // A wall at 5 m with a 10 m background behind its edge: "mean" mode puts beams straddling
  // the edge between the two; "first" never goes beyond the exact range of a central hit on the wall.
  Scene scene = test::make_plane_scene(10.0, 100.0);
  Scene front = test::make_plane_scene(5.0, 3.0);
  front.meshes[0].instance_id = 2;
  scene.meshes.push_back(front.meshes[0]);
  scene.instance_names.push_back("front");
  const RayCaster caster(scene, 2);
  Mat4d T_world_sensor = Mat4d::Identity();
  T_world_sensor.topLeftCorner<3, 3>() << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  const auto mean = make_scan_model("vlp16", {{"range_sigma", "0"}, {"return_mode", "mean"}, {"divergence_mrad", "20"},
                                               {"beam_samples", "3"}});
  const Scan scan = mean->scan(caster, T_world_sensor, 1, 0);
  int mixed = 0, on_front = 0;
  for (const ScanPoint& p : scan.points) {
    if (p.instance != 2) continue;
    ++on_front;
    if (double(p.range) > double(p.range_gt) + 0.5) {
      ++mixed;
      EXPECT_LT(double(p.range), 10.0 / 5.0 * double(p.range_gt) + 0.5);  // between the wall and the background behind it
    }
  }
  EXPECT_GT(mixed, 0);
  EXPECT_LT(mixed, on_front / 4);
  const auto first = make_scan_model("vlp16", {{"range_sigma", "0"}, {"return_mode", "first"}, {"divergence_mrad", "20"},
                                                {"beam_samples", "3"}});
  for (const ScanPoint& p : first->scan(caster, T_world_sensor, 1, 0).points) {
    if (p.instance == 2) {
      ASSERT_LE(double(p.range), double(p.range_gt) + 1e-6);
    }
  }
}

TEST(Vlp16, MovingPlatformSeesTheWallFromWhereItWasAtEachFiring) {
  // Driving at 20 m/s toward a wall 8 m ahead: a beam fired at t sees it from 8 - 20 t metres,
  // in the sensor frame of that moment (x toward the wall).
  const Scene scene = test::make_plane_scene(8.0, 80.0);
  const RayCaster caster(scene, 2);
  Mat4d T_start = Mat4d::Identity();
  T_start.topLeftCorner<3, 3>() << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  const auto model = make_scan_model("vlp16", {{"range_sigma", "0"}, {"beam_samples", "1"}});
  Mat4d drive = Mat4d::Identity();
  drive(0, 3) = 20.0 * model->scan_seconds();
  const Mat4d T_end = T_start * drive;
  EXPECT_NEAR(model->scan_seconds(), 0.1, 1e-12);
  const Scan scan = model->scan_moving(caster, T_start, T_end, 1, 0);
  ASSERT_GT(scan.points.size(), 5000u);
  double worst = 0.0;
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const Vec3d p = scan.exact_point(i);
    worst = std::max(worst, std::abs(p.x() - (8.0 - 20.0 * double(scan.points[i].time))));
  }
  EXPECT_LT(worst, 1e-4);
  // Not moving equals the static scan.
  EXPECT_TRUE(same_points(model->scan_moving(caster, T_start, T_start, 1, 0), model->scan(caster, T_start, 1, 0)));
  const Mat4d half = interpolate_pose(T_start, T_end, 0.5);
  EXPECT_NEAR(half(2, 3), 1.0, 1e-12);
}

TEST(Scan, DeterministicForASeedAndIndependentOfThreads) {
  const Scene scene = test::make_sphere_scene(Vec3d(0, 0, 0), 15.0, 24, 48);
  const RayCaster one(scene, 1), two(scene, 2);
  for (const char* name : {"vlp16", "tls"}) {
    KeyValues params;
    if (std::string(name) == "tls") params["step_deg"] = "1";
    params["dropout_probability"] = "0.1";
    const auto model = make_scan_model(name, params);
    const Scan a = model->scan(one, identity(), 11, 2), b = model->scan(two, identity(), 11, 2);
    EXPECT_TRUE(same_points(a, b)) << name;
    EXPECT_FALSE(same_points(a, model->scan(two, identity(), 12, 2))) << name << ": seed must matter";
    EXPECT_FALSE(same_points(a, model->scan(two, identity(), 11, 3))) << name << ": view must matter";
  }
}

TEST(RayCaster, CoherentPacketsAgreeWithSingleRays) {
  const Scene scene = test::make_sphere_scene(Vec3d(0, 0, 0), 15.0, 24, 48);
  const RayCaster caster(scene, 2);
  std::vector<WorldRay> rays;
  for (int i = 0; i < 1000; ++i) {  // 1000: not a multiple of 16, the tail packet is partial
    WorldRay r;
    r.origin = Vec3d(0.1, -0.2, 0.3);
    r.direction = Vec3d(std::cos(0.01 * i), std::sin(0.01 * i), 0.3 * std::sin(0.037 * i));
    r.t_far = (i % 7 == 0) ? 1.0 : std::numeric_limits<double>::infinity();  // some end short of the sphere
    rays.push_back(r);
  }
  rays[5].direction = Vec3d::Zero();  // unusable ray: no hit, as intersect()
  std::vector<WorldHit> single(rays.size()), packet(rays.size());
  caster.intersect(rays, single);
  caster.intersect_coherent(rays, packet);
  int same_primitive = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(single[i].hit(), packet[i].hit()) << i;
    if (!single[i].hit()) continue;
    if (single[i].primitive == packet[i].primitive) {
      ++same_primitive;
      EXPECT_EQ(single[i].t, packet[i].t);
    }
    EXPECT_NEAR(single[i].t, packet[i].t, 1e-3);
  }
  EXPECT_FALSE(packet[5].hit());
  EXPECT_FALSE(packet[0].hit());  // t_far = 1 m
  EXPECT_GE(same_primitive, 840);
  std::vector<WorldHit> wrong(3);
  EXPECT_THROW(caster.intersect_coherent(rays, wrong), Error);
}

TEST(ScanPly, RoundTripAndBrokenFiles) {
  test::TempDir dir("scan_ply");
  const Scene scene = enclosing_sphere(20.0);
  const RayCaster caster(scene, 2);
  const Scan scan = make_scan_model("vlp16", {{"azimuth_step_deg", "2"}})->scan(caster, identity(), 1, 0);
  ASSERT_EQ(scan.points.size(), 180u * 16u);
  write_scan_ply(dir / "a.ply", scan, {"sensor vlp16", "frame: x forward, y left, z up"});
  const Scan back = read_scan_ply(dir / "a.ply");
  EXPECT_TRUE(same_points(scan, back));
  Scan empty;
  write_scan_ply(dir / "empty.ply", empty);
  EXPECT_TRUE(read_scan_ply(dir / "empty.ply").points.empty());

  const test::Bytes bytes = test::read_bytes(dir / "a.ply");
  const std::string text(bytes.begin(), bytes.end());
  // Truncated body.
  test::write_text(dir / "short.ply", text.substr(0, text.size() - 10));
  try {
    (void)read_scan_ply(dir / "short.ply");
    FAIL() << "truncated file accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("short.ply"), std::string::npos) << e.what();
  }
  // A property of the wrong type, and an ASCII file.
  std::string wrong = text;
  wrong.replace(wrong.find("property ushort ring"), 20, "property float  ring");
  test::write_text(dir / "wrong.ply", wrong);
  EXPECT_THROW((void)read_scan_ply(dir / "wrong.ply"), Error);
  std::string ascii = text;
  ascii.replace(ascii.find("binary_little_endian"), 20, "ascii               ");
  test::write_text(dir / "ascii.ply", ascii);
  EXPECT_THROW((void)read_scan_ply(dir / "ascii.ply"), Error);
  EXPECT_THROW((void)read_scan_ply(dir / "missing.ply"), Error);
}

TEST(ScanModels, BadParametersGiveClearErrors) {
  const auto message = [](const std::string& name, const KeyValues& params) -> std::string {
    try {
      (void)make_scan_model(name, params);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message("vlp16", {{"azimuth_step_deg", "-1"}}).find("azimuth_step_deg"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"azimuth_step_deg", "abc"}}).find("not a finite number"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"range_sigmaa", "1"}}).find("unknown parameter 'range_sigmaa'"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"return_mode", "dual"}}).find("return_mode"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"beam_samples", "2.5"}}).find("beam_samples"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"max_range", "0.05"}}).find("max_range"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"rotation_hz", "20"}, {"azimuth_step_deg", "0.1"}}).find("firing_interval_us"), std::string::npos);
  EXPECT_NE(message("vlp16", {{"dropout_probability", "1"}}).find("dropout_probability"), std::string::npos);
  EXPECT_NE(message("tls", {{"elevation_min_deg", "70"}}).find("elevation_min_deg"), std::string::npos);
  EXPECT_NE(message("tls", {{"step_deg", "0"}}).find("step_deg"), std::string::npos);
  EXPECT_NE(message("lidar32", {}).find("unknown scan model"), std::string::npos);
  EXPECT_TRUE(message("vlp16", {{"return_mode", "mean"}, {"beam_samples", "3"}}).empty());
}

TEST(ScanModels, LevelledStationFromACameraPose) {
  // A camera looking along world -Z, tilted down 30°, ends up as a level sensor facing -Z.
  const double a = 30.0 * kDeg;
  Mat3d R_tilt;  // camera axes in world: x right, y down, z forward
  const Vec3d forward(0, -std::sin(a), -std::cos(a));
  const Vec3d right(1, 0, 0);
  R_tilt.col(0) = right;
  R_tilt.col(2) = forward;
  R_tilt.col(1) = forward.cross(right);
  const Mat4d T_world_camera = make_pose(R_tilt, Vec3d(1, 2, 3));
  const Mat4d T = sensor_pose_from_camera(T_world_camera);
  const Mat3d R = T.topLeftCorner<3, 3>();
  EXPECT_TRUE(R.col(0).isApprox(Vec3d(0, 0, -1), 1e-12));
  EXPECT_TRUE(R.col(2).isApprox(Vec3d(0, 1, 0), 1e-12));
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_TRUE((T.topRightCorner<3, 1>() - Vec3d(1, 2, 3)).norm() < 1e-12);
}

// ---------------------------------------------------------------------------------------------
// synthgen end to end on the bundled street scene.

namespace {

const fs::path kStreet = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "street.gltf";

int run_synthgen(const std::string& args, const fs::path& log, std::string* out = nullptr) {
  const std::string cmd = std::string(SYNTHREG_SYNTHGEN) + " " + args + " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  if (out) {
    std::ifstream in(log);
    out->assign(std::istreambuf_iterator<char>(in), {});
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::vector<std::vector<std::string>> csv_rows(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string cell;
    while (std::getline(s, cell, ',')) cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace

TEST(SynthgenScan, Vlp16EndToEndOnTheStreet) {
  test::TempDir dir("synthgen_vlp16");
  const std::string common = kStreet.string() + " --sensor vlp16 --views 3 --seed 5 --protocol fontana --min-overlap 0.1";
  ASSERT_EQ(run_synthgen(common + " -j1 -o " + (dir / "a").string(), dir / "log1.txt"), 0);
  ASSERT_EQ(run_synthgen(common + " -j2 -o " + (dir / "b").string(), dir / "log2.txt"), 0);
  for (const char* f : {"dataset.json", "groundtruth.txt", "trajectory.log", "pairs.csv", "problems.csv", "scan/000000.ply",
                        "scan/000001.ply", "scan/000002.ply"}) {
    ASSERT_TRUE(fs::exists(dir / "a" / f)) << f;
    EXPECT_EQ(test::read_bytes(dir / "a" / f), test::read_bytes(dir / "b" / f)) << f << " differs between -j1 and -j2";
  }
  EXPECT_FALSE(fs::exists(dir / "a" / "rgb"));
  EXPECT_FALSE(fs::exists(dir / "a" / "depth"));
  std::ifstream in(dir / "a" / "dataset.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  EXPECT_EQ(manifest["sensor"]["model"], "vlp16");
  EXPECT_EQ(manifest["sensor"]["parameters"]["range_sigma"], 0.03);
  ASSERT_EQ(manifest["views"].size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& v = manifest["views"][i];
    const Scan scan = read_scan_ply(dir / "a" / v["scan"].get<std::string>());
    EXPECT_EQ(scan.points.size(), v["points"].get<std::size_t>());
    EXPECT_GT(scan.points.size(), 5000u) << "a station inside the street sees most of its surroundings";
    std::set<int> rings;
    for (const ScanPoint& p : scan.points) rings.insert(p.ring);
    EXPECT_EQ(rings.size(), 16u);
  }
  const auto pairs = csv_rows(dir / "a" / "pairs.csv");
  EXPECT_EQ(pairs.size(), 6u);
  for (const auto& row : pairs) {
    const double ov = std::stod(row[2]);
    EXPECT_GE(ov, 0.0);
    EXPECT_LE(ov, 1.0);
  }
  EXPECT_FALSE(csv_rows(dir / "a" / "problems.csv").empty());
}

TEST(SynthgenScan, CrossSourceVlp16AndTls) {
  test::TempDir dir("synthgen_cross");
  const fs::path out = dir / "x";
  std::string log;
  ASSERT_EQ(run_synthgen(kStreet.string() + " --sensor vlp16 --cross-sensor tls --cross-sensor-param step_deg=0.5 --views 2 "
                                            "--min-overlap 0.05 -o " + out.string(), dir / "log.txt", &log), 0) << log;
  std::ifstream in(out / "dataset.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  ASSERT_EQ(manifest["views"].size(), 4u);
  EXPECT_EQ(manifest["views"][0]["sensor"], "vlp16");
  EXPECT_EQ(manifest["views"][1]["sensor"], "vlp16");
  EXPECT_EQ(manifest["views"][2]["sensor"], "tls");
  EXPECT_EQ(manifest["cross_sensor"]["model"], "tls");
  EXPECT_EQ(manifest["cross_sensor"]["parameters"]["step_deg"], 0.5);
  // Different stations for the two sensors.
  EXPECT_NE(manifest["views"][0]["T_world_sensor"], manifest["views"][2]["T_world_sensor"]);
  const auto problems = csv_rows(out / "problems.csv");
  ASSERT_FALSE(problems.empty());
  for (const auto& row : problems) {
    const int s = std::stoi(row[1]), t = std::stoi(row[2]);
    EXPECT_NE(s < 2, t < 2) << "problem " << row[0] << " pairs two views of one sensor";
  }
  EXPECT_EQ(csv_rows(out / "pairs.csv").size(), 12u);
}

TEST(SynthgenScan, BadInvocationsFailCleanly) {
  test::TempDir dir("synthgen_scan_bad");
  std::string log;
  EXPECT_EQ(run_synthgen(kStreet.string() + " --sensor vlp16 --sensor-param azimuth_step_deg=-1 -o " + (dir / "a").string(),
                         dir / "log.txt", &log), 1);
  EXPECT_NE(log.find("synthgen: error: sensor 'vlp16': parameter azimuth_step_deg"), std::string::npos) << log;
  EXPECT_EQ(run_synthgen(kStreet.string() + " --sensor vlp16 --cross-sensor kinect_v1 -o " + (dir / "b").string(),
                         dir / "log.txt", &log), 1);
  EXPECT_NE(log.find("not a scan model"), std::string::npos) << log;
  EXPECT_EQ(run_synthgen(kStreet.string() + " --sensor tof --cross-sensor tls -o " + (dir / "c").string(), dir / "log.txt", &log), 1);
  EXPECT_NE(log.find("--cross-sensor needs a scan --sensor"), std::string::npos) << log;
  EXPECT_EQ(run_synthgen(kStreet.string() + " --sensor tls --platform-speed 5 -o " + (dir / "e").string(), dir / "log.txt", &log), 1);
  EXPECT_NE(log.find("--platform-speed needs a spinning LiDAR"), std::string::npos) << log;
  EXPECT_EQ(run_synthgen(kStreet.string() + " --sensor vlp16 --cross-sensor-param step_deg -o " + (dir / "d").string(),
                         dir / "log.txt", &log), 2);
  for (const auto& e : fs::directory_iterator(dir.path())) EXPECT_EQ(e.path().filename(), "log.txt") << "left behind: " << e.path();
}

TEST(SynthgenScan, MovingPlatform) {
  test::TempDir dir("synthgen_moving");
  std::string log;
  ASSERT_EQ(run_synthgen(kStreet.string() + " --sensor vlp16 --views 2 --platform-speed 10 -o " + (dir / "m").string(),
                         dir / "log.txt", &log), 0) << log;
  std::ifstream in(dir / "m" / "dataset.json");
  const nlohmann::json manifest = nlohmann::json::parse(in);
  EXPECT_EQ(manifest["platform"]["speed_m_s"], 10.0);
  const auto& v = manifest["views"][0];
  const auto start = v["T_world_sensor"].get<std::vector<double>>(), end = v["T_world_sensor_end"].get<std::vector<double>>();
  // 1 m along the sensor's x axis (column 0 of the rotation) in one 0.1 s revolution.
  const Vec3d moved(end[3] - start[3], end[7] - start[7], end[11] - start[11]), x_axis(start[0], start[4], start[8]);
  EXPECT_NEAR((moved - 1.0 * x_axis).norm(), 0.0, 1e-9);
}
