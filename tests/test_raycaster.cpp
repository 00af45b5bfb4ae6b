// The ray caster against closed-form geometry, and the packet path against the single-ray path.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/rng.hpp"
#include "synthreg/scene.hpp"
#include "synthreg/texture.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {

const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};

double angle_between(const Vec3d& a, const Vec3d& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

Scene analytic_sphere(const Vec3d& c, double r) {
  Scene s;
  s.spheres.push_back({c.cast<float>(), static_cast<float>(r), -1, 1});
  s.instance_names.push_back("sphere");
  return s;
}

void expect_identical(const Frame& a, const Frame& b) {
  ASSERT_EQ(a.size(), b.size());
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool same = a.depth[i] == b.depth[i] && a.range[i] == b.range[i] && a.normal[i] == b.normal[i] &&
                      a.shading_normal[i] == b.shading_normal[i] && a.instance[i] == b.instance[i] &&
                      a.primitive[i] == b.primitive[i] && a.geometry[i] == b.geometry[i] && a.uv[i] == b.uv[i] &&
                      a.albedo[i] == b.albedo[i] && a.color[i] == b.color[i];
    diff += same ? 0 : 1;
  }
  EXPECT_EQ(diff, 0u) << "pixels that differ between the packet and single-ray paths";
}

}  // namespace

TEST(RayCaster, FrontoParallelPlaneAtTwoMetres) {
  const Scene scene = test::make_plane_scene(2.0, 10.0);
  const RayCaster caster(scene, 2);
  const Frame f = caster.render(kVga, Mat4d::Identity());
  double worst_depth = 0, worst_range = 0, worst_normal = 0;
  for (int v = 0; v < kVga.height; ++v)
    for (int u = 0; u < kVga.width; ++u) {
      const std::size_t i = f.index(u, v);
      ASSERT_GT(f.depth[i], 0.f) << u << "," << v;
      worst_depth = std::max(worst_depth, std::abs(f.depth[i] - 2.0));
      worst_range = std::max(worst_range, std::abs(f.range[i] - 2.0 * kVga.ray_z1(u, v).norm()));
      worst_normal = std::max(worst_normal, angle_between(f.normal[i].cast<double>(), Vec3d(0, 0, -1)));
      ASSERT_EQ(f.instance[i], 1);
    }
  EXPECT_LT(worst_depth, 1e-5);
  EXPECT_LT(worst_range, 1e-5);
  EXPECT_LT(worst_normal, 1e-4);
}

TEST(RayCaster, PlaneSeenFromAMovedAndRotatedCamera) {
  // Camera 1 m to the side and rotated 30 degrees about y, looking at the plane z = 2.
  const Scene scene = test::make_plane_scene(2.0, 50.0);
  const RayCaster caster(scene, 1);
  const double a = 30.0 * M_PI / 180.0;
  const Mat3d R = Eigen::AngleAxisd(a, Vec3d::UnitY()).toRotationMatrix();
  const Vec3d origin(1.0, 0.5, -0.5);
  const Mat4d T_world_camera = make_pose(R, origin);
  const Frame f = caster.render(kVga, T_world_camera);
  double worst = 0;
  for (int v = 0; v < kVga.height; v += 7)
    for (int u = 0; u < kVga.width; u += 5) {
      const Vec3d d = R * kVga.ray_z1(u, v);
      const double t = (2.0 - origin.z()) / d.z();  // ray-plane intersection in world frame
      worst = std::max(worst, std::abs(f.depth[f.index(u, v)] - t));
    }
  EXPECT_LT(worst, 1e-5);
}

TEST(RayCaster, SphereOfHalfMetreAtThreeMetres) {
  const Vec3d c(0.0, 0.0, 3.0);
  const double r = 0.5;
  const Scene scene = analytic_sphere(c, r);
  const RayCaster caster(scene, 2);
  const Frame f = caster.render(kVga, Mat4d::Identity());
  double worst_depth = 0, worst_range = 0, worst_normal = 0;
  std::size_t hits = 0, silhouette_disagreements = 0;
  for (int v = 0; v < kVga.height; ++v)
    for (int u = 0; u < kVga.width; ++u) {
      const std::size_t i = f.index(u, v);
      const Vec3d d = kVga.ray_z1(u, v);
      const double b = d.dot(c), disc = b * b - d.squaredNorm() * (c.squaredNorm() - r * r);
      const bool analytic_hit = disc >= 0;
      if (analytic_hit != (f.depth[i] > 0.f)) {
        // Only a ray grazing the silhouette may be decided differently in float.
        EXPECT_LT(std::abs(disc), 1e-4) << u << "," << v;
        ++silhouette_disagreements;
        continue;
      }
      if (!analytic_hit) continue;
      ++hits;
      const double t = (b - std::sqrt(disc)) / d.squaredNorm();
      worst_depth = std::max(worst_depth, std::abs(f.depth[i] - t));
      worst_range = std::max(worst_range, std::abs(f.range[i] - t * d.norm()));
      worst_normal = std::max(worst_normal, angle_between(f.normal[i].cast<double>(), (t * d - c).normalized()));
    }
  EXPECT_GT(hits, 24000u);  // pi * (525 * 0.5 / sqrt(9 - 0.25))^2 ≈ 24,770 pixels
  EXPECT_LT(silhouette_disagreements, 10u);
  EXPECT_LT(worst_depth, 1e-5);
  EXPECT_LT(worst_range, 1e-5);
  EXPECT_LT(worst_normal, 1e-4);
}

TEST(RayCaster, PacketAndSingleRayPathsGiveIdenticalImages) {
  Scene scene = test::make_sphere_scene(Vec3d(0.2, -0.1, 2.5), 0.6, 60, 120);
  Scene plane = test::make_plane_scene(4.0, 3.0);
  plane.meshes[0].instance_id = 2;
  scene.meshes.push_back(plane.meshes[0]);
  scene.spheres.push_back({Vec3f(-0.8f, 0.3f, 2.0f), 0.25f, -1, 3});
  scene.instance_names = {"mesh sphere", "plane", "sphere"};
  const RayCaster caster(scene, 2);
  // An odd image size exercises partial tiles and partial packets.
  const PinholeIntrinsics k{333, 251, 300.0, 300.0, 166.0, 125.0};
  const Mat4d pose = look_at(Vec3d(0.5, -0.3, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0));
  for (const Shading shading : {Shading::kAlbedo, Shading::kLambert}) {
    RenderOptions packet, single;
    packet.shading = single.shading = shading;
    single.path = RayPath::kSingle;
    expect_identical(caster.render(k, pose, packet), caster.render(k, pose, single));
  }
  // The depth-only ceiling path sees the same surfaces (its depth is Embree's float distance).
  std::vector<float> depth;
  caster.render_depth_only(k, pose, depth);
  const Frame f = caster.render(k, pose);
  for (std::size_t i = 0; i < depth.size(); ++i) {
    ASSERT_EQ(depth[i] > 0.f, f.depth[i] > 0.f) << i;
    ASSERT_NEAR(depth[i], f.depth[i], 1e-4) << i;
  }
}

TEST(RayCaster, SameImagesAtOneAndTwoThreads) {
  const Scene scene = test::make_sphere_scene(Vec3d(0, 0, 3), 1.0, 40, 80);
  const RayCaster one(scene, 1), two(scene, 2);
  const Mat4d pose = look_at(Vec3d(0.3, 0.2, 0), Vec3d(0, 0, 3), Vec3d(0, -1, 0));
  expect_identical(one.render(kVga, pose), two.render(kVga, pose));
}

TEST(RayCaster, CheckerboardTextureAppearsAtKnownPixels) {
  // A 4x4-texel checkerboard on a quad that fills [-1, 1]^2 at z = 1 for a 400x400 camera
  // with f = 200: texel (i, j) covers 100x100 pixels, so pixel centres map to texel centres.
  Scene scene = test::make_plane_scene(1.0, 1.0);
  Mesh& mesh = scene.meshes[0];
  // Positions go (-1,-1) (1,-1) (1,1) (-1,1); image v grows with world y here (identity pose).
  mesh.uv0 = {{0.f, 0.f}, {1.f, 0.f}, {1.f, 1.f}, {0.f, 1.f}};
  Texture tex;
  tex.name = "checker";
  tex.width = tex.height = 4;
  tex.nearest = true;
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const bool white = (i + j) % 2 == 0;
      const std::uint8_t r = white ? 230 : 20, g = white ? 200 : 40, b = static_cast<std::uint8_t>(50 * i + 10 * j);
      tex.rgba.insert(tex.rgba.end(), {r, g, b, 255});
    }
  scene.textures.push_back(tex);
  scene.materials.push_back({"checker", Vec4f(1, 1, 1, 1), 0, 0});
  mesh.material = 0;
  const RayCaster caster(scene, 1);
  const PinholeIntrinsics k{400, 400, 200.0, 200.0, 199.5, 199.5};
  RenderOptions options;
  options.shading = Shading::kAlbedo;
  const Frame f = caster.render(k, Mat4d::Identity(), options);
  for (int j = 0; j < 4; ++j)
    for (int i = 0; i < 4; ++i) {
      const int u = 100 * i + 50, v = 100 * j + 50;
      const Vec3f c = f.color[f.index(u, v)];
      const std::size_t t = static_cast<std::size_t>(4 * (4 * j + i));
      EXPECT_EQ(linear_to_srgb8(c.x()), tex.rgba[t]) << i << "," << j;
      EXPECT_EQ(linear_to_srgb8(c.y()), tex.rgba[t + 1]) << i << "," << j;
      EXPECT_EQ(linear_to_srgb8(c.z()), tex.rgba[t + 2]) << i << "," << j;
    }
  // Bilinear filtering halfway between two texel centres gives the mean of their linear values.
  scene.textures[0].nearest = false;
  const RayCaster bilinear(scene, 1);
  const Frame g = bilinear.render(k, Mat4d::Identity(), options);
  const Vec3f mid = g.color[g.index(100, 50)];  // u = 100 -> x = 0.25 + 0.5/400 ~ between texels 0 and 1
  const float expected = 0.5f * (srgb8_to_linear(230) + srgb8_to_linear(20));
  EXPECT_NEAR(mid.x(), expected, 0.01f);
}

TEST(RayCaster, VertexColoursInterpolateLinearly) {
  Scene scene = test::make_plane_scene(1.0, 1.0);
  Mesh& mesh = scene.meshes[0];
  mesh.colors = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {1, 1, 1, 1}};
  const RayCaster caster(scene, 1);
  const PinholeIntrinsics k{401, 401, 200.0, 200.0, 200.0, 200.0};
  RenderOptions options;
  options.shading = Shading::kAlbedo;
  const Frame f = caster.render(k, Mat4d::Identity(), options);
  // Centre pixel: on the shared diagonal between vertices 0 and 2, halfway -> (0.5, 0, 0.5).
  const Vec3f c = f.albedo[f.index(200, 200)];
  EXPECT_NEAR(c.x(), 0.5f, 1e-4f);
  EXPECT_NEAR(c.y(), 0.0f, 1e-4f);
  EXPECT_NEAR(c.z(), 0.5f, 1e-4f);
  // Near vertex 1 at (1, -1): pixel (400, 0) sits at world (1, -1) -> pure green.
  const Vec3f g = f.albedo[f.index(400, 0)];
  EXPECT_NEAR(g.y(), 1.0f, 1e-3f);
  EXPECT_NEAR(g.x(), 0.0f, 1e-3f);
}

TEST(RayCaster, LambertColourIsTheSameFromEveryView) {
  const Scene scene = analytic_sphere(Vec3d(0, 0, 0), 1.0);
  const RayCaster caster(scene, 1);
  const PinholeIntrinsics k{64, 64, 60.0, 60.0, 31.5, 31.5};
  // The point (0, 0, -1)... seen head-on from -z and obliquely from another direction.
  const Vec3d p(0, 0, -1);
  const Mat4d a = look_at(Vec3d(0, 0, -4), p, Vec3d(0, 1, 0));
  const Vec3d eye_b = p + 3.0 * Vec3d(0.6, 0.3, -1).normalized();
  const Mat4d b = look_at(eye_b, p, Vec3d(0, 1, 0));
  // look_at aims the optical axis at p, which projects to (cx, cy) = (31.5, 31.5): between pixels.
  // Use a camera with an integer principal point instead.
  const PinholeIntrinsics k2{65, 65, 60.0, 60.0, 32.0, 32.0};
  const Frame fa = caster.render(k2, a), fb = caster.render(k2, b);
  const Vec3f ca = fa.color[fa.index(32, 32)], cb = fb.color[fb.index(32, 32)];
  EXPECT_GT(ca.norm(), 0.1f);
  EXPECT_NEAR((ca - cb).norm(), 0.f, 1e-5f);
  (void)k;
}

TEST(RayCaster, ArbitraryRaysAndOcclusion) {
  const Scene scene = analytic_sphere(Vec3d(0, 0, 5), 1.0);
  const RayCaster caster(scene, 2);
  const std::vector<WorldRay> rays = {
      {Vec3d::Zero(), Vec3d(0, 0, 1), 0.0, 100.0},   // hits at t = 4
      {Vec3d::Zero(), Vec3d(0, 0, 2), 0.0, 100.0},   // t in units of |d|: 2
      {Vec3d::Zero(), Vec3d(0, 1, 0), 0.0, 100.0},   // misses
      {Vec3d::Zero(), Vec3d(0, 0, 1), 0.0, 3.5},     // stops short
      {Vec3d(NAN, 0, 0), Vec3d(0, 0, 1), 0.0, 10.0}, // invalid input: a miss, not a crash
  };
  std::vector<WorldHit> hits(rays.size());
  caster.intersect(rays, hits);
  ASSERT_TRUE(hits[0].hit());
  EXPECT_NEAR(hits[0].t, 4.0, 1e-9);
  EXPECT_NEAR((hits[0].normal - Vec3d(0, 0, -1)).norm(), 0.0, 1e-9);
  EXPECT_EQ(hits[0].instance, 1);
  EXPECT_NEAR(hits[1].t, 2.0, 1e-9);
  EXPECT_FALSE(hits[2].hit());
  EXPECT_FALSE(hits[3].hit());
  EXPECT_FALSE(hits[4].hit());
  std::vector<std::uint8_t> blocked(rays.size());
  caster.occluded(rays, blocked);
  EXPECT_EQ(blocked, (std::vector<std::uint8_t>{1, 1, 0, 0, 0}));
}

TEST(RayCaster, RejectsBadCameras) {
  const Scene scene = test::make_plane_scene(2.0, 1.0);
  const RayCaster caster(scene, 1);
  EXPECT_THROW((void)caster.render(PinholeIntrinsics{0, 480, 500, 500, 1, 1}, Mat4d::Identity()), Error);
  EXPECT_THROW((void)caster.render(PinholeIntrinsics{64, 64, NAN, 500, 1, 1}, Mat4d::Identity()), Error);
  Mat4d bad = Mat4d::Identity();
  bad(0, 3) = INFINITY;
  EXPECT_THROW((void)caster.render(kVga, bad), Error);
}

namespace {
// The glTF sampler definition, written the slow obvious way: wrap each texel index by the mode.
int reference_wrap(long long i, int n, Wrap mode) {
  const long long nn = n;
  if (mode == Wrap::kClampToEdge) return static_cast<int>(std::clamp(i, 0LL, nn - 1));
  if (mode == Wrap::kMirroredRepeat) {
    const long long m = ((i % (2 * nn)) + 2 * nn) % (2 * nn);
    return static_cast<int>(m < nn ? m : 2 * nn - 1 - m);
  }
  return static_cast<int>(((i % nn) + nn) % nn);
}
}  // namespace

TEST(Texture, WrapModesMatchTheSamplerDefinitionEverywhere) {
  Texture t;
  t.width = 5;
  t.height = 3;
  for (int i = 0; i < 15; ++i) t.rgba.insert(t.rgba.end(), {static_cast<std::uint8_t>(17 * i), static_cast<std::uint8_t>(255 - 13 * i), 7, 255});
  const KeyedRng rng(1, 0, RngStream::kColorNoise);
  for (const Wrap mode : {Wrap::kRepeat, Wrap::kClampToEdge, Wrap::kMirroredRepeat})
    for (const bool nearest : {false, true}) {
      t.wrap_s = t.wrap_t = mode;
      t.nearest = nearest;
      for (std::uint64_t k = 0; k < 4000; ++k) {
        const Eigen::Vector2f uv(static_cast<float>(8.0 * rng.uniform(k, 0) - 4.0), static_cast<float>(8.0 * rng.uniform(k, 1) - 4.0));
        const double x = double(uv.x()) * t.width - 0.5, y = double(uv.y()) * t.height - 0.5;
        auto texel = [&](long long xi, long long yi) {
          const auto i = static_cast<std::size_t>(4 * (reference_wrap(yi, t.height, mode) * t.width + reference_wrap(xi, t.width, mode)));
          return Vec3f(srgb8_to_linear(t.rgba[i]), srgb8_to_linear(t.rgba[i + 1]), srgb8_to_linear(t.rgba[i + 2]));
        };
        Vec3f expected;
        if (nearest) {
          expected = texel(static_cast<long long>(std::floor(x + 0.5)), static_cast<long long>(std::floor(y + 0.5)));
        } else {
          const double x0 = std::floor(x), y0 = std::floor(y);
          const auto fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
          const auto xi = static_cast<long long>(x0), yi = static_cast<long long>(y0);
          expected = (1 - fy) * ((1 - fx) * texel(xi, yi) + fx * texel(xi + 1, yi)) +
                     fy * ((1 - fx) * texel(xi, yi + 1) + fx * texel(xi + 1, yi + 1));
        }
        const Vec3f got = sample_texture(t, uv).head<3>();
        ASSERT_LT((got - expected).norm(), 1e-3f) << "mode " << int(mode) << " nearest " << nearest << " uv " << uv.transpose();
      }
    }
}

TEST(RayCaster, ACameraOnASurfaceSeesPastIt) {
  // The camera centre lies in the plane z = 0 (a wall it stands in); the near clip skips it and
  // every pixel sees the plane at 2 m, never a hit at depth 0.
  Scene scene = test::make_plane_scene(2.0, 10.0);
  Scene wall = test::make_plane_scene(0.0, 10.0);
  wall.meshes[0].instance_id = 2;
  scene.meshes.push_back(wall.meshes[0]);
  scene.instance_names.push_back("wall");
  const RayCaster caster(scene, 2);
  for (const RayPath path : {RayPath::kPacket16, RayPath::kSingle}) {
    RenderOptions options;
    options.path = path;
    const Frame f = caster.render(kVga, Mat4d::Identity(), options);
    for (std::size_t i = 0; i < f.size(); ++i) {
      ASSERT_NEAR(f.depth[i], 2.0, 1e-5) << i;
      ASSERT_EQ(f.instance[i], 1) << i;
    }
  }
}

// A meshed sphere, a vertex-coloured plane behind it and an analytic sphere: what the
// colour-only renders must shade like the full render.
namespace {
Scene colour_test_scene() {
  Scene scene = test::make_sphere_scene(Vec3d(0.2, -0.1, 2.5), 0.6, 60, 120);
  Scene plane = test::make_plane_scene(4.0, 1.5);
  plane.meshes[0].instance_id = 2;
  plane.meshes[0].colors = {{0.f, 0.2f, 0.5f, 1.f}, {1.f, 0.2f, 0.5f, 1.f}, {1.f, 0.9f, 0.5f, 1.f}, {0.f, 0.2f, 0.1f, 1.f}};
  scene.meshes.push_back(plane.meshes[0]);
  scene.spheres.push_back({Vec3f(-0.8f, 0.3f, 2.0f), 0.25f, -1, 3});
  scene.instance_names = {"mesh sphere", "plane", "sphere"};
  return scene;
}
}  // namespace

// A colour-only render writes the same colours as the full render, on both paths, and clears
// the pixels that see nothing even in a frame that held another image.
TEST(RayCaster, ColourOnlyRenderMatchesTheFullRender) {
  const Scene scene = colour_test_scene();
  const RayCaster caster(scene, 2);
  const PinholeIntrinsics k{333, 251, 300.0, 300.0, 166.0, 125.0};
  const Mat4d pose = look_at(Vec3d(0.5, -0.3, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0));
  const Mat4d other = look_at(Vec3d(0.0, 0.0, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0));
  for (const Shading shading : {Shading::kAlbedo, Shading::kLambert})
    for (const RayPath path : {RayPath::kPacket16, RayPath::kSingle}) {
      RenderOptions full;
      full.shading = shading;
      full.path = path;
      RenderOptions color_only = full;
      color_only.buffers = RenderBuffers::kColor;
      const Frame reference = caster.render(k, pose, full);
      Frame frame = caster.render(k, other, full);  // stale contents everywhere
      caster.render(k, pose, color_only, frame);
      ASSERT_EQ(frame.color.size(), reference.color.size());
      std::size_t misses = 0, differ = 0;
      for (std::size_t i = 0; i < frame.color.size(); ++i) {
        differ += frame.color[i] == reference.color[i] ? 0u : 1u;
        misses += reference.geometry[i] == kNoHit ? 1u : 0u;
      }
      EXPECT_EQ(differ, 0u);
      EXPECT_GT(misses, 0u);
    }
}

// The colour-measurement render (Embree's float hit, no double-precision re-intersection) sees
// what the full render sees: the same pixels cleared, and colours equal to float rounding of
// the barycentrics, on both paths. The bundled room has bilinear textures with repeat wraps,
// vertex normals and Lambert shading; the small scene adds vertex colours and an analytic
// sphere (shaded exactly). The exact colour-only render is unaffected (tested above).
TEST(RayCaster, ColourMeasurementRenderMatchesTheFullRenderToRounding) {
  const Scene small = colour_test_scene();
  const Scene room = load_scene(std::filesystem::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf");
  const PinholeIntrinsics k{320, 240, 262.5, 262.5, 159.5, 119.5};
  const Scene* const scenes[] = {&small, &room};
  for (const Scene* scene : scenes) {
    const RayCaster caster(*scene, 2);
    std::vector<Mat4d> rig(6, Mat4d::Identity());  // the room: two of its ring views
    if (scene == &room) rig = make_rig(RigSpec{}, caster, k, 0).T_world_camera;
    const Mat4d pose = scene == &small ? look_at(Vec3d(0.5, -0.3, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0)) : rig[3];
    const Mat4d other = scene == &small ? look_at(Vec3d(0.0, 0.0, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0)) : rig[5];
    for (const Shading shading : {Shading::kAlbedo, Shading::kLambert})
      for (const RayPath path : {RayPath::kPacket16, RayPath::kSingle}) {
        RenderOptions full;
        full.shading = shading;
        full.path = path;
        RenderOptions measured = full;
        measured.buffers = RenderBuffers::kColorMeasurement;
        const Frame reference = caster.render(k, pose, full);
        Frame frame = caster.render(k, other, full);  // stale contents everywhere
        caster.render(k, pose, measured, frame);
        std::size_t hits = 0, close = 0, cleared_wrong = 0;
        double worst = 0.0;
        for (std::size_t i = 0; i < frame.color.size(); ++i) {
          if (reference.geometry[i] == kNoHit) {
            if (frame.color[i] != Vec3f::Zero()) ++cleared_wrong;
            continue;
          }
          ++hits;
          const double err = static_cast<double>((frame.color[i] - reference.color[i]).cwiseAbs().maxCoeff());
          worst = std::max(worst, err);
          if (err <= 1e-4) ++close;
        }
        EXPECT_EQ(cleared_wrong, 0u);
        EXPECT_GT(hits, frame.color.size() / 4);
        // Float barycentrics move a bilinear texture lookup by ~1e-4 texel at most (room: worst 8e-4).
        EXPECT_GE(close, hits - hits / 1000) << "shading " << to_string(shading);
        EXPECT_LT(worst, 5e-3) << "shading " << to_string(shading);
        std::printf("[raycaster] colour measurement vs full render (%s, %s): %zu of %zu hit pixels within 1e-4, worst %.2e\n",
                    scene == &room ? "room" : "small scene", to_string(shading), close, hits, worst);
      }
  }
}

// Packets of occlusion rays give the single-ray answers, including inactive (invalid) lanes
// and a last, partial packet.
TEST(RayCaster, CoherentOcclusionMatchesSingleRays) {
  const Scene scene = test::make_sphere_scene(Vec3d(0, 0, 3), 1.0, 40, 80);
  const RayCaster caster(scene, 2);
  const Vec3d projector(0.075, 0.0, 0.0);
  std::vector<WorldRay> rays;
  for (int v = 0; v < 120; ++v)
    for (int u = 0; u < 161; ++u) {
      const Vec3d target(-2.0 + 4.0 * u / 160.0, -1.5 + 3.0 * v / 119.0, 3.5);  // behind, beside and through the sphere
      rays.push_back({projector, target - projector, 0.0, (u + v) % 3 == 0 ? 0.5 : 1.0});
    }
  rays[17] = {Vec3d(NAN, 0, 0), Vec3d(0, 0, 1), 0.0, 10.0};
  rays[18] = {projector, Vec3d::Zero(), 0.0, 10.0};
  std::vector<std::uint8_t> single(rays.size()), packets(rays.size());
  caster.occluded(rays, single);
  caster.occluded_coherent(rays, packets);
  EXPECT_EQ(packets, single);
  std::size_t blocked = 0;
  for (const auto b : single) blocked += b;
  EXPECT_GT(blocked, rays.size() / 10);
  EXPECT_LT(blocked, rays.size() - rays.size() / 10);
  EXPECT_EQ(packets[17], 0);
  EXPECT_EQ(packets[18], 0);
  std::vector<std::uint8_t> wrong(rays.size() - 1);
  EXPECT_THROW(caster.occluded_coherent(rays, wrong), Error);
}
