// `--shading pbr` against analytic truth: the mirror-reflection highlight of a glossy sphere, a
// box's shadow edge on a plane, the radiance E·rho/pi of a Lambertian plane; the packet path
// against the single-ray path, and thread-count independence.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "synthreg/error.hpp"
#include "synthreg/pbr.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/scene.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {

constexpr double kPi = std::numbers::pi;
const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};

// The plane y = 0 over [-half, half]^2 in x and z, normal +y (world up).
Mesh ground(double half, int material, std::uint16_t instance) {
  Mesh m;
  m.name = "ground";
  const auto h = static_cast<float>(half);
  m.positions = {{-h, 0.f, -h}, {h, 0.f, -h}, {h, 0.f, h}, {-h, 0.f, h}};
  m.indices = {0, 2, 1, 0, 3, 2};  // counter-clockwise seen from +y
  m.material = material;
  m.instance_id = instance;
  return m;
}

// An axis-aligned box [lo, hi], 12 triangles.
Mesh box(const Vec3f& lo, const Vec3f& hi, int material, std::uint16_t instance) {
  Mesh m;
  m.name = "box";
  for (int k = 0; k < 8; ++k) m.positions.emplace_back(k & 1 ? hi.x() : lo.x(), k & 2 ? hi.y() : lo.y(), k & 4 ? hi.z() : lo.z());
  m.indices = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
  m.material = material;
  m.instance_id = instance;
  return m;
}

Material material(const Vec3f& rgb, float metallic, float roughness, float specular = 1.f) {
  Material m;
  m.base_color = Vec4f(rgb.x(), rgb.y(), rgb.z(), 1.f);
  m.metallic = metallic;
  m.roughness = roughness;
  m.specular = specular;
  return m;
}

Light directional(const Vec3d& to_light, float lux) {
  Light l;
  l.type = LightType::kDirectional;
  l.intensity = lux;
  l.direction = -to_light.normalized();
  return l;
}

// Camera at `eye` looking straight down (-y): image x along world +x, image y along world +z.
Mat4d looking_down(const Vec3d& eye) {
  Mat3d R;
  R.col(0) = Vec3d::UnitX();
  R.col(1) = Vec3d::UnitZ();
  R.col(2) = -Vec3d::UnitY();
  return make_pose(R, eye);
}

RenderOptions pbr(RayPath path = RayPath::kPacket16) {
  RenderOptions o;
  o.shading = Shading::kPbr;
  o.path = path;
  return o;
}

float luminance(const Vec3f& c) { return c.sum(); }

void expect_same_colour(const Frame& a, const Frame& b) {
  ASSERT_EQ(a.size(), b.size());
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff += (a.color[i] == b.color[i] && a.depth[i] == b.depth[i]) ? 0u : 1u;
  EXPECT_EQ(diff, 0u) << "pixels that differ";
}

}  // namespace

// A dielectric sphere of roughness 0.1 (GGX alpha 0.01) under one directional light: the
// brightest pixel is where the surface normal bisects the light and view directions (the
// mirror-reflection point), found here by fixed-point iteration on the sphere and projected.
TEST(PbrShading, SpecularPeakOfAGlossySphereSitsAtTheMirrorReflectionPixel) {
  for (const float roughness : {0.1f, 0.05f}) {
    SCOPED_TRACE(roughness);
    Scene scene;
    scene.materials.push_back(material({0.3f, 0.3f, 0.3f}, 0.f, roughness));
    const Vec3d c(0.1, -0.05, 4.0);
    const double r = 1.0;
    scene.spheres.push_back({c.cast<float>(), static_cast<float>(r), 0, 1});
    scene.instance_names = {"sphere"};
    const Vec3d l = Vec3d(-1.0, -0.8, -1.2).normalized();  // toward the light (camera frame = world frame)
    scene.lights.push_back(directional(l, 2.f));
    const RayCaster caster(scene, 2);
    const Frame f = caster.render(kVga, Mat4d::Identity(), pbr());

    Vec3d n = (l + Vec3d(0, 0, -1)).normalized();
    for (int it = 0; it < 200; ++it) n = (l + (-(c + r * n)).normalized()).normalized();
    const Vec3d p = c + r * n;
    const double u_expected = kVga.fx * p.x() / p.z() + kVga.cx, v_expected = kVga.fy * p.y() / p.z() + kVga.cy;

    std::size_t best = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (luminance(f.color[i]) > luminance(f.color[best])) best = i;
    const auto u_best = static_cast<double>(best % static_cast<std::size_t>(kVga.width));
    const auto v_best = static_cast<double>(best / static_cast<std::size_t>(kVga.width));
    EXPECT_LE(std::abs(u_best - u_expected), 1.0) << u_best << " vs " << u_expected;
    EXPECT_LE(std::abs(v_best - v_expected), 1.0) << v_best << " vs " << v_expected;
    // A highlight, not the diffuse maximum: far brighter than the diffuse albedo 0.3 / pi · E.
    EXPECT_GT(luminance(f.color[best]), 10.f * 3.f * 0.3f / float(kPi) * 2.f);
  }
}

// A unit-high box on the ground under a light 30 degrees from the zenith (toward -x): its shadow
// ends at x = 0.5 + tan 30°. A camera 6 m above sees the ground at u = cx + fx (x - x_cam) / 6.
TEST(PbrShading, BoxShadowEdgeOnAPlaneIsAtItsAnalyticPosition) {
  Scene scene;
  scene.materials.push_back(material({0.8f, 0.8f, 0.8f}, 0.f, 1.f));
  scene.meshes.push_back(ground(20.0, 0, 1));
  scene.meshes.push_back(box({-0.5f, 0.f, -0.5f}, {0.5f, 1.f, 0.5f}, 0, 2));
  scene.instance_names = {"ground", "box"};
  const double theta = 30.0 * kPi / 180.0;
  scene.lights.push_back(directional(Vec3d(-std::sin(theta), std::cos(theta), 0.0), 5.f));
  const RayCaster caster(scene, 2);
  const double x_edge = 0.5 + std::tan(theta), height = 6.0, x_cam = 1.0;
  const Mat4d pose = looking_down(Vec3d(x_cam, height, 0.0));
  for (const RayPath path : {RayPath::kPacket16, RayPath::kSingle}) {
    const Frame f = caster.render(kVga, pose, pbr(path));
    const double u_edge = kVga.cx + kVga.fx * (x_edge - x_cam) / height;
    for (const int v : {200, 239, 280}) {  // rows over z in [-0.46, 0.46], inside the box's depth
      // Scanning from the box's side face (u < cx - 44) toward +x: the first lit ground pixel.
      int first_lit = -1;
      for (int u = static_cast<int>(kVga.cx) - 40; u < kVga.width; ++u) {
        const std::size_t i = f.index(u, v);
        ASSERT_EQ(f.instance[i], 1) << u << "," << v;
        if (luminance(f.color[i]) > 0.f) {
          first_lit = u;
          break;
        }
      }
      // Pixel u is lit when its ground point lies beyond the edge: u > u_edge, so the first lit
      // pixel is ceil(u_edge) (the acceptance asks for +-1 px).
      EXPECT_GT(first_lit, u_edge) << "row " << v;
      EXPECT_LE(first_lit - u_edge, 1.0) << "row " << v << ": " << first_lit << " vs " << u_edge;
    }
  }
}

// glTF's dielectric with KHR_materials_specular's weight 0 is Lambertian: L = E · rho / pi, with
// E = E_perp cos(theta) the irradiance, under a directional light (lux) and a point light
// (candela, E = I cos(theta) / d^2).
TEST(PbrShading, WhiteLambertianPlaneHasRadianceEOverPiTimesAlbedo) {
  const float rho = 0.9f;
  Scene scene;
  scene.materials.push_back(material({rho, rho, rho}, 0.f, 1.f, 0.f));
  scene.meshes.push_back(ground(10.0, 0, 1));
  scene.instance_names = {"ground"};
  const Mat4d pose = looking_down(Vec3d(0.3, 3.0, -0.2));
  const double tilt = 40.0 * kPi / 180.0;
  {
    scene.lights = {directional(Vec3d(std::sin(tilt), std::cos(tilt), 0.0), 3.f)};
    const RayCaster caster(scene, 2);
    const Frame f = caster.render(kVga, pose, pbr());
    const double expected = 3.0 * std::cos(tilt) * rho / kPi;
    for (std::size_t i = 0; i < f.size(); i += 97) {
      ASSERT_EQ(f.instance[i], 1);
      EXPECT_NEAR(f.color[i].x(), expected, 0.01 * expected) << i;
    }
  }
  {
    Light point;
    point.type = LightType::kPoint;
    point.intensity = 40.f;
    point.position = Vec3d(-0.4, 2.0, 0.5);
    scene.lights = {point};
    const RayCaster caster(scene, 2);
    const Frame f = caster.render(kVga, pose, pbr());
    const Mat3d R = pose.topLeftCorner<3, 3>();
    const Vec3d eye = pose.topRightCorner<3, 1>();
    for (int v = 0; v < kVga.height; v += 31)
      for (int u = 0; u < kVga.width; u += 37) {
        const Vec3d d = R * kVga.ray_z1(u, v);
        const Vec3d p = eye + (eye.y() / -d.y()) * d;  // the ray meets y = 0
        const Vec3d to = point.position - p;
        const double e = 40.0 * (to.y() / to.norm()) / to.squaredNorm();
        const double expected = e * rho / kPi;
        EXPECT_NEAR(f.color[f.index(u, v)].y(), expected, 0.01 * expected) << u << "," << v;
      }
  }
}

// Without scene lights, a Lambertian surface under --shading pbr has the Lambert model's colour:
// the default lights are the Lambert lights with illuminance pi · intensity, plus its ambient.
TEST(PbrShading, DefaultLightsGiveTheLambertColourOnALambertianSurface) {
  Scene scene = test::make_plane_scene(4.0, 3.0);  // facing -z: lit by the fill light only
  scene.materials.push_back(material({0.7f, 0.5f, 0.3f}, 0.f, 1.f, 0.f));
  scene.meshes[0].material = 0;
  scene.spheres.push_back({Vec3f(0, 0, 3), 1.f, 0, 2});  // every normal: both lights
  scene.instance_names.push_back("sphere");
  const RayCaster caster(scene, 2);
  const Mat4d pose = look_at(Vec3d(0.3, 0.2, 0), Vec3d(0, 0, 3), Vec3d(0, -1, 0));
  const Frame lambert = caster.render(kVga, pose);
  const Frame p = caster.render(kVga, pose, pbr());
  std::size_t seen = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (lambert.depth[i] == 0.f) continue;
    ++seen;
    if (p.instance[i] == 1 && luminance(p.color[i]) < luminance(lambert.color[i]) - 1e-3f) continue;  // the sphere's shadow
    // A convex sphere does not shadow itself where the lights face it.
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(p.color[i][c], lambert.color[i][c], 2e-6f) << i;
  }
  EXPECT_GT(seen, 10000u);
}

// KHR_lights_punctual's spot cone: full inside the inner angle, zero beyond the outer, and the
// smooth square falloff between (the extension's recommended implementation).
TEST(PbrShading, SpotConeFallsOffAsTheExtensionSays) {
  Scene scene;
  scene.materials.push_back(material({1.f, 1.f, 1.f}, 0.f, 1.f, 0.f));
  scene.meshes.push_back(ground(10.0, 0, 1));
  scene.instance_names = {"ground"};
  Light spot;
  spot.type = LightType::kSpot;
  spot.intensity = 20.f;
  spot.position = Vec3d(0, 2, 0);
  spot.direction = Vec3d(0, -1, 0);
  spot.inner_cone = 0.2f;
  spot.outer_cone = 0.5f;
  scene.lights = {spot};
  const RayCaster caster(scene, 1);
  const Mat4d pose = looking_down(Vec3d(0, 3, 0));
  const Frame f = caster.render(kVga, pose, pbr(RayPath::kSingle));
  const Mat3d R = pose.topLeftCorner<3, 3>();
  for (int u = 0; u < kVga.width; u += 3) {
    const int v = 239;
    const Vec3d d = R * kVga.ray_z1(u, v);
    const Vec3d p = Vec3d(0, 3, 0) + (3.0 / -d.y()) * d;
    const Vec3d to = spot.position - p;
    const double angle = std::acos(to.y() / to.norm());
    const double cos_outer = std::cos(0.5), cos_inner = std::cos(0.2);
    const double t = std::clamp((std::cos(angle) - cos_outer) / (cos_inner - cos_outer), 0.0, 1.0);
    const double expected = 20.0 * t * t * (to.y() / to.norm()) / to.squaredNorm() / kPi;
    EXPECT_NEAR(f.color[f.index(u, v)].x(), expected, 1e-3 * expected + 1e-7) << u << " at " << angle << " rad";
  }
}

// A metallic-roughness texture (G roughness, B metalness) gives the same image as the factors.
TEST(PbrShading, MetallicRoughnessTextureChannelsScaleTheFactors) {
  Scene scene;
  Texture t;
  t.name = "mr";
  t.width = t.height = 1;
  t.rgba = {200, 51, 255, 255};  // R unused; G = 0.2 roughness; B = 1 metalness
  t.nearest = true;
  scene.textures.push_back(t);
  scene.materials.push_back(material({0.9f, 0.6f, 0.3f}, 1.f, 0.2f));
  Material textured = material({0.9f, 0.6f, 0.3f}, 1.f, 1.f);
  textured.metallic_roughness_texture = 0;
  scene.materials.push_back(textured);
  scene.spheres.push_back({Vec3f(0, 0, 3), 1.f, 0, 1});
  scene.instance_names = {"sphere"};
  scene.lights = {directional(Vec3d(-1, -1, -1), 3.f)};
  const RayCaster by_factor(scene, 1);
  const Frame a = by_factor.render(kVga, Mat4d::Identity(), pbr());
  scene.spheres[0].material = 1;
  const RayCaster by_texture(scene, 1);
  const Frame b = by_texture.render(kVga, Mat4d::Identity(), pbr());
  expect_same_colour(a, b);
  // ... and a rough one differs (the texture is not ignored).
  scene.textures[0].rgba[1] = 255;
  const RayCaster rough(scene, 1);
  const Frame c = rough.render(kVga, Mat4d::Identity(), pbr());
  std::size_t diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff += a.color[i] != c.color[i] ? 1u : 0u;
  EXPECT_GT(diff, 1000u);
}

Scene mixed_scene() {
  Scene scene = test::make_sphere_scene(Vec3d(0.2, -0.1, 2.5), 0.6, 60, 120);
  scene.materials.push_back(material({0.8f, 0.7f, 0.6f}, 1.f, 0.3f));
  scene.materials.push_back(material({0.5f, 0.6f, 0.9f}, 0.f, 0.15f));
  scene.meshes[0].material = 0;
  Scene plane = test::make_plane_scene(4.0, 3.0);
  plane.meshes[0].instance_id = 2;
  plane.meshes[0].material = 1;
  scene.meshes.push_back(plane.meshes[0]);
  scene.spheres.push_back({Vec3f(-0.8f, 0.3f, 2.0f), 0.25f, 1, 3});
  scene.instance_names = {"mesh sphere", "plane", "sphere"};
  return scene;
}

// The packet path (primary and occlusion rays as rtcIntersect16 / rtcOccluded16) renders the
// same buffers as the single-ray reference, with the default lights and with point, spot and
// directional scene lights, for every buffer selection; and any thread count gives them too.
TEST(PbrShading, PacketAndSingleRayPathsAndThreadCountsGiveIdenticalImages) {
  Scene scene = mixed_scene();
  const PinholeIntrinsics k{333, 251, 300.0, 300.0, 166.0, 125.0};  // partial tiles and packets
  const Mat4d pose = look_at(Vec3d(0.5, -0.3, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0));
  for (const bool scene_lights : {false, true}) {
    if (scene_lights) {
      Light point, spot;
      point.type = LightType::kPoint;
      point.intensity = 3.f;
      point.range = 6.f;
      point.position = Vec3d(-1.0, -1.5, 1.0);
      spot.type = LightType::kSpot;
      spot.intensity = 5.f;
      spot.position = Vec3d(1.0, -1.0, 0.5);
      spot.direction = (Vec3d(0, 0, 2.5) - spot.position).normalized();
      spot.inner_cone = 0.1f;
      spot.outer_cone = 0.4f;
      scene.lights = {point, spot, directional(Vec3d(0.3, -1.0, -0.4), 1.f)};
    }
    SCOPED_TRACE(scene_lights ? "scene lights" : "default lights");
    const RayCaster one(scene, 1), two(scene, 2);
    for (const RenderBuffers buffers : {RenderBuffers::kAll, RenderBuffers::kColor, RenderBuffers::kColorMeasurement}) {
      RenderOptions packet = pbr(), single = pbr(RayPath::kSingle);
      packet.buffers = single.buffers = buffers;
      const Frame reference = one.render(k, pose, single);
      const Frame f = two.render(k, pose, packet);
      expect_same_colour(reference, f);
      expect_same_colour(one.render(k, pose, packet), f);
    }
    // Shadows are there: some plane pixels lit by nothing but the ambient (or nothing).
    const Frame f = two.render(k, pose, pbr());
    std::size_t dark_plane = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      if (f.instance[i] == 2 && luminance(f.color[i]) < 0.5f * luminance(f.albedo[i]) * (scene_lights ? 0.1f : 1.f)) ++dark_plane;
    EXPECT_GT(dark_plane, 50u);
  }
}

// Lambert ignores roughness, metalness and the scene's lights: the image is the same without them.
TEST(PbrShading, LambertIgnoresMaterialsAndSceneLights) {
  Scene scene = mixed_scene();
  const Mat4d pose = look_at(Vec3d(0.5, -0.3, -0.5), Vec3d(0, 0, 2.5), Vec3d(0, -1, 0));
  const RayCaster plain(scene, 2);
  const Frame a = plain.render(kVga, pose);
  scene.lights = {directional(Vec3d(0, -1, 0), 100.f)};
  for (Material& m : scene.materials) m.roughness = m.metallic = 0.5f;
  const RayCaster lit(scene, 2);
  expect_same_colour(a, lit.render(kVga, pose));
}

TEST(PbrShading, NonsenseLightsAreErrors) {
  Scene scene = mixed_scene();
  scene.lights.assign(kMaxPbrLights + 1, directional(Vec3d(0, -1, 0), 1.f));
  const RayCaster caster(scene, 1);
  EXPECT_THROW((void)caster.render(kVga, Mat4d::Identity(), pbr()), Error);
  Scene plain = mixed_scene();
  const RayCaster caster2(plain, 1);
  RenderOptions bad = pbr();
  bad.lights.key_intensity = std::nanf("");
  try {
    (void)caster2.render(kVga, Mat4d::Identity(), bad);
    ADD_FAILURE() << "rendered with a NaN light";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("default key light"), std::string::npos) << e.what();
  }
  EXPECT_EQ(shading_from_string("pbr"), Shading::kPbr);
  EXPECT_STREQ(to_string(Shading::kPbr), "pbr");
  EXPECT_THROW((void)shading_from_string("phong"), Error);
}
