// Time (docs/sensors.md "Time"): the path rig's continuous trajectory, the colour camera's
// rolling shutter and motion blur, and the colour-depth offset, against the closed-form image
// of a vertical edge seen by a panning camera.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/generator/generate.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/generator/timing.hpp"
#include "synthreg/raycaster.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {

const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};
constexpr double kWallZ = 2.0;

// A white half-plane x >= 0 at z = 2 m (its left border is the vertical edge x = 0), nothing
// elsewhere: colour 1 right of the edge, 0 left of it under albedo shading.
Scene edge_scene() {
  Scene scene;
  Mesh mesh;
  mesh.name = "half plane";
  const float h = 20.f, z = static_cast<float>(kWallZ);
  mesh.positions = {{0.f, -h, z}, {h, -h, z}, {h, h, z}, {0.f, h, z}};
  mesh.indices = {0, 2, 1, 0, 3, 2};
  mesh.instance_id = 1;
  scene.meshes.push_back(std::move(mesh));
  scene.instance_names.push_back("half plane");
  return scene;
}

RenderOptions albedo_options(RenderBuffers buffers = RenderBuffers::kAll, RayPath path = RayPath::kPacket16) {
  RenderOptions o;
  o.shading = Shading::kAlbedo;
  o.buffers = buffers;
  o.path = path;
  return o;
}

// A camera at the origin panning about world y at omega rad/s, looking along +z at t = 0.
PoseAtTime pan(double omega) {
  return [omega](double t) {
    return make_pose(Eigen::AngleAxisd(omega * t, Vec3d::UnitY()).toRotationMatrix(), Vec3d::Zero());
  };
}

// Where the edge x = 0 projects for the camera turned by theta about y: the ray through column u
// has camera x/z = (u - cx) / f; the edge's camera-frame direction is (-sin theta, ., cos theta).
double edge_column(double theta) { return kVga.cx - kVga.fx * std::tan(theta); }

std::size_t pixel(int u, int v) {
  return static_cast<std::size_t>(v) * static_cast<std::size_t>(kVga.width) + static_cast<std::size_t>(u);
}

// The first column of row v whose colour is above one half (-1: none).
int first_bright(const std::vector<Vec3f>& color, int v) {
  for (int u = 0; u < kVga.width; ++u)
    if (color[pixel(u, v)].x() > 0.5f) return u;
  return -1;
}

double slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0, my = 0;
  for (std::size_t i = 0; i < x.size(); ++i) mx += x[i], my += y[i];
  mx /= static_cast<double>(x.size());
  my /= static_cast<double>(y.size());
  double sxy = 0, sxx = 0;
  for (std::size_t i = 0; i < x.size(); ++i) sxy += (x[i] - mx) * (y[i] - my), sxx += (x[i] - mx) * (x[i] - mx);
  return sxy / sxx;
}

}  // namespace

TEST(Time, RollingShutterSlantsAVerticalEdgeByFOmegaLineDelayPerRow) {
  const Scene scene = edge_scene();
  const RayCaster caster(scene, 2);
  const double omega = 3.0, line_delay = 50e-6;  // a quick pan; 480 rows read out in 24 ms
  TimingSpec spec;
  spec.line_delay_s = line_delay;
  Frame out, scratch;
  render_color_over_time(caster, kVga, pan(omega), Mat4d::Identity(), 0.0, spec, albedo_options(), out, scratch);
  // Every row: the first bright column is the first integer column at or right of the edge.
  for (int v = 0; v < kVga.height; ++v) {
    const double u_edge = edge_column(omega * v * line_delay);
    const int u = first_bright(out.color, v);
    ASSERT_GE(u, 0) << "row " << v;
    EXPECT_GE(u, u_edge - 1e-6) << "row " << v;
    EXPECT_LT(u, u_edge + 1.0) << "row " << v;
  }
  // The slant over 100 rows by a straight-line fit of the quantised edge: f omega t_line px a row.
  std::vector<double> rows, columns;
  for (int v = 190; v < 290; ++v) rows.push_back(v), columns.push_back(first_bright(out.color, v));
  const double expected = edge_column(omega * 290 * line_delay) - edge_column(omega * 190 * line_delay);
  EXPECT_NEAR(slope(rows, columns) * 100.0, expected, 0.5);
  EXPECT_NEAR(expected, -kVga.fx * omega * line_delay * 100.0, 0.02);  // the small-angle rule, 7.9 px (tan: +0.13 %)
  // A global shutter: the edge is straight.
  TimingSpec global;
  render_color_over_time(caster, kVga, pan(omega), Mat4d::Identity(), 0.0, global, albedo_options(), out, scratch);
  EXPECT_EQ(first_bright(out.color, 0), first_bright(out.color, kVga.height - 1));
}

TEST(Time, PerRowPosesGiveTheSameBuffersOnThePacketAndSingleRayPaths) {
  const Scene scene = test::make_sphere_scene(Vec3d(0.2, -0.1, 2.5), 0.8, 24, 48);
  const RayCaster caster(scene, 2);
  std::vector<Mat4d> rows;
  for (int v = 0; v < kVga.height; ++v) rows.push_back(pan(2.0)(v * 40e-6) * make_pose(Mat3d::Identity(), Vec3d(0.001 * v, 0, 0)));
  Frame packet, single;
  caster.render_rows(kVga, rows, albedo_options(), packet);
  caster.render_rows(kVga, rows, albedo_options(RenderBuffers::kAll, RayPath::kSingle), single);
  std::size_t diff = 0, hits = 0;
  for (std::size_t i = 0; i < packet.size(); ++i) {
    const bool same = packet.depth[i] == single.depth[i] && packet.color[i] == single.color[i] && packet.normal[i] == single.normal[i];
    diff += same ? 0u : 1u;
    hits += packet.depth[i] > 0.f ? 1u : 0u;
  }
  EXPECT_EQ(diff, 0u);
  EXPECT_GT(hits, 10000u);
  // One pose for every row is `render`.
  const Frame whole = caster.render(kVga, rows[0], albedo_options());
  caster.render_rows(kVga, std::vector<Mat4d>{rows[0]}, albedo_options(), packet);
  EXPECT_EQ(whole.depth, packet.depth);
  EXPECT_THROW(caster.render_rows(kVga, std::vector<Mat4d>(3, Mat4d::Identity()), albedo_options(), packet), Error);
}

TEST(Time, MotionBlurWidthIsImageSpeedTimesExposure) {
  const Scene scene = edge_scene();
  const RayCaster caster(scene, 2);
  const double omega = 3.0, exposure = 0.01;  // image speed f omega = 1575 px/s at the centre
  TimingSpec spec;
  spec.exposure_s = exposure;
  spec.blur_samples = 64;
  Frame out, scratch;
  render_color_over_time(caster, kVga, pan(omega), Mat4d::Identity(), 0.0, spec, albedo_options(RenderBuffers::kColor), out,
                         scratch);
  const int v = 240;
  int ramp = 0;  // pixels neither dark nor bright: inside the swept band
  for (int u = 0; u < kVga.width; ++u) {
    const float c = out.color[pixel(u, v)].x();
    ramp += c > 0.f && c < 1.f ? 1 : 0;
  }
  EXPECT_NEAR(ramp, kVga.fx * omega * exposure, 1.0);  // 15.75 px
  // The profile is the fraction of the 64 instants at which the pixel was right of the edge.
  for (int u = 290; u < 330; ++u) {
    int bright = 0;
    for (int j = 0; j < 64; ++j) bright += u >= edge_column(omega * (j + 0.5) / 64 * exposure) ? 1 : 0;
    EXPECT_NEAR(out.color[pixel(u, v)].x(), bright / 64.0, 1e-6)
        << "column " << u;
  }
}

TEST(Time, ColourDepthOffsetShiftsColourAgainstDepthByTheAnalyticAmount) {
  const Scene scene = edge_scene();
  const RayCaster caster(scene, 2);
  const double omega = -1.0, offset = 0.02;  // colour 20 ms after depth: the edge 10.5 px to the right
  TimingSpec spec;
  spec.color_offset_s = offset;
  const double shift = edge_column(omega * offset) - edge_column(0.0);
  const PoseAtTime at = pan(omega);
  const auto first_valid = [](const std::vector<float>& depth, int v) {
    for (int u = 0; u < kVga.width; ++u)
      if (depth[pixel(u, v)] > 0.f) return u;
    return -1;
  };
  for (const std::string name : {"ideal", "kinect_v1"}) {
    const auto sensor = make_sensor_model(name);
    // The same view with a synchronised colour camera, then with the colour 20 ms late.
    auto scratch = std::make_shared<Frame>();
    const ColorRender late = [&](const Mat4d& T_camera_color, const RenderOptions& options, Frame& out) {
      render_color_over_time(caster, kVga, at, T_camera_color, offset, spec, options, out, *scratch);
    };
    CapturedView sync, timed;
    capture_view(caster, *sensor, kVga, at(0.0), albedo_options(), 7, 0, sync);
    capture_view(caster, *sensor, kVga, at(0.0), albedo_options(), 7, 0, timed, nullptr, &late);
    EXPECT_EQ(sync.exact.depth, timed.exact.depth) << name << ": gt/ is the depth camera's at the depth instant";
    EXPECT_EQ(sync.measured.depth, timed.measured.depth) << name;
    for (int v = 100; v < 400; v += 50) {
      const int moved = first_bright(timed.measured.color, v) - first_bright(sync.measured.color, v);
      EXPECT_NEAR(moved, shift, 1.0) << name << " row " << v;
      if (name == "ideal") {
        EXPECT_EQ(first_valid(timed.measured.depth, v), first_bright(sync.measured.color, v));
      }
    }
  }
  EXPECT_NEAR(shift, 10.5, 0.01);
}

TEST(Time, PathTrajectoryPassesExactlyThroughItsViews) {
  const Scene scene = test::make_sphere_scene(Vec3d::Zero(), 1.0, 16, 32);
  const RayCaster caster(scene, 1);
  RigSpec spec;
  spec.kind = "path";
  spec.views = 6;
  spec.arc_deg = 90.0;
  const Rig untimed = make_rig(spec, caster, kVga, 3);
  EXPECT_FALSE(untimed.timed());
  spec.fps = 30.0;
  const Rig rig = make_rig(spec, caster, kVga, 3);
  ASSERT_TRUE(rig.timed());
  EXPECT_EQ(rig.fps, 30.0);
  for (std::size_t i = 0; i < rig.T_world_camera.size(); ++i) {
    EXPECT_EQ(rig.T_world_camera_at(i, 0.0), rig.T_world_camera[i]) << "view " << i;
    EXPECT_EQ(rig.T_world_camera[i], untimed.T_world_camera[i]) << "the views do not move with --fps";
    if (i + 1 < rig.T_world_camera.size()) {  // one frame period later is the next view
      EXPECT_LT((rig.T_world_camera_at(i, 1.0 / 30.0) - rig.T_world_camera[i + 1]).norm(), 1e-12);
    }
  }
  // Continuous: a microsecond moves the camera by about speed x 1 us, not a jump.
  const double step = (rig.T_world_camera[3].topRightCorner<3, 1>() - rig.T_world_camera[2].topRightCorner<3, 1>()).norm();
  const double moved = (rig.T_world_camera_at(2, 1e-6).topRightCorner<3, 1>() - rig.T_world_camera[2].topRightCorner<3, 1>()).norm();
  EXPECT_GT(moved, 0.0);
  EXPECT_LT(moved, 3.0 * step * 30.0 * 1e-6);
  // --speed: fps = speed (views - 1) / (radius arc).
  spec.fps = 0.0;
  spec.speed = 0.5;
  const Rig by_speed = make_rig(spec, caster, kVga, 3);
  const double radius = by_speed.description["radius"].get<double>();
  EXPECT_NEAR(by_speed.fps, 0.5 * 5.0 / (radius * M_PI / 2.0), 1e-12);
}

TEST(Time, BlurredRollingShutterRenderIsIdenticalAtOneAndTwoThreads) {
  const Scene scene = test::make_sphere_scene(Vec3d(0.1, 0.0, 2.0), 0.7, 24, 48);
  const RayCaster one(scene, 1), two(scene, 2);
  TimingSpec spec;
  spec.line_delay_s = 30e-6;
  spec.exposure_s = 0.008;
  spec.blur_samples = 5;
  Frame a, b, scratch;
  render_color_over_time(one, kVga, pan(2.0), Mat4d::Identity(), 0.003, spec, RenderOptions{}, a, scratch);
  render_color_over_time(two, kVga, pan(2.0), Mat4d::Identity(), 0.003, spec, RenderOptions{}, b, scratch);
  EXPECT_EQ(a.color, b.color);
}

TEST(Time, NonsenseParametersAreErrorsNamingTheOption) {
  const auto message = [](const TimingSpec& spec, int height, double fps) {
    try {
      spec.validate(height, fps);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  TimingSpec s;
  EXPECT_EQ(message(s, 480, 0.0), "") << "no time options, no rig time: fine";
  s.line_delay_s = -1e-6;
  EXPECT_NE(message(s, 480, 30.0).find("--line-delay"), std::string::npos);
  s = {};
  s.exposure_s = -0.01;
  EXPECT_NE(message(s, 480, 30.0).find("--exposure-time"), std::string::npos);
  s = {};
  s.blur_samples = 0;
  EXPECT_NE(message(s, 480, 30.0).find("--blur-samples"), std::string::npos);
  s = {};
  s.blur_samples = 8;  // blur over no time
  EXPECT_NE(message(s, 480, 30.0).find("--exposure-time"), std::string::npos);
  s = {};
  s.color_jitter_s = -0.001;
  EXPECT_NE(message(s, 480, 30.0).find("--color-time-jitter"), std::string::npos);
  s = {};
  s.color_offset_s = std::nan("");
  EXPECT_NE(message(s, 480, 30.0).find("--color-time-offset"), std::string::npos);
  s = {};
  s.color_offset_s = 0.01;  // without a timed rig
  EXPECT_NE(message(s, 480, 0.0).find("--fps"), std::string::npos);
  // 480 rows at 70 us = 33.5 ms > 1/30 s; at 69 us (33.05 ms) it fits.
  s = {};
  s.line_delay_s = 70e-6;
  EXPECT_NE(message(s, 480, 30.0).find("frame period"), std::string::npos);
  s.line_delay_s = 69e-6;
  EXPECT_EQ(message(s, 480, 30.0), "");
  s.exposure_s = 0.001;  // + 1 ms exposure: too long again
  EXPECT_NE(message(s, 480, 30.0).find("frame period"), std::string::npos);
  // The rig's own time options.
  RigSpec rig;
  rig.fps = 30.0;  // a ring has no trajectory
  EXPECT_THROW(check_rig_time(rig), Error);
  rig.kind = "path";
  EXPECT_NO_THROW(check_rig_time(rig));
  rig.speed = 1.0;
  EXPECT_THROW(check_rig_time(rig), Error);
  rig.speed = 0.0;
  rig.fps = -1.0;
  EXPECT_THROW(check_rig_time(rig), Error);
}

TEST(Time, ColourJitterIsSeededPerViewAndBounded) {
  TimingSpec s;
  s.color_offset_s = 0.01;
  EXPECT_EQ(color_start_offset(s, 1, 0), 0.01);
  s.color_jitter_s = 0.002;
  double lo = 1, hi = -1;
  for (std::uint32_t view = 0; view < 200; ++view) {
    const double dt = color_start_offset(s, 1, view);
    EXPECT_EQ(dt, color_start_offset(s, 1, view));
    lo = std::min(lo, dt), hi = std::max(hi, dt);
  }
  EXPECT_GT(lo, 0.008);
  EXPECT_LT(hi, 0.012);
  EXPECT_LT(lo, 0.0085);  // 200 draws fill the interval
  EXPECT_GT(hi, 0.0115);
  EXPECT_NE(color_start_offset(s, 1, 5), color_start_offset(s, 2, 5));
}

TEST(Time, FilePosesAreInterpolatedBetweenTheirTimestamps) {
  // Two stamped poses 0.1 s apart: 0.2 rad about y and 1 m along x between them.
  const Mat4d a = make_pose(Mat3d::Identity(), Vec3d(0, 0, 0));
  const Mat4d b = make_pose(Eigen::AngleAxisd(0.2, Vec3d::UnitY()).toRotationMatrix(), Vec3d(1, 0, 0));
  const PoseAfterView at = interpolate_poses({5.0, 5.1}, {a, b}, "poses.txt");
  EXPECT_EQ(at(0, 0.0), a);
  EXPECT_EQ(at(1, 0.0), b);
  const Mat4d quarter = at(0, 0.025);  // a quarter of the way: 0.05 rad, 0.25 m
  const Mat4d expected = make_pose(Eigen::AngleAxisd(0.05, Vec3d::UnitY()).toRotationMatrix(), Vec3d(0.25, 0, 0));
  EXPECT_LT((quarter - expected).norm(), 1e-12);
  EXPECT_LT((at(1, -0.075) - expected).norm(), 1e-12) << "the same instant from the other view";
  EXPECT_EQ(at(0, -1.0), a) << "held before the first stamp";
  EXPECT_EQ(at(1, 0.5), b) << "held after the last";
  EXPECT_THROW((void)interpolate_poses({5.0, 5.0}, {a, b}, "poses.txt"), Error);
  EXPECT_THROW((void)interpolate_poses({5.0}, {a}, "poses.txt"), Error);
}
