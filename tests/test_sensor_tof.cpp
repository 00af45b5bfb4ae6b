// The tof (Kinect v2 class, AMCW) sensor model against its documented formulas
// (docs/sensors/tof.md): Fankhauser σ(z), the shot-noise amplitude law, flying pixels at depth
// edges, phase wrapping, range and amplitude limits, determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "synthreg/error.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/noise/ideal.hpp"
#include "synthreg/noise/tof.hpp"
#include "synthreg/raycaster.hpp"
#include "test_support.hpp"

namespace synthreg {
namespace {

PinholeIntrinsics kinect_v2() {
  PinholeIntrinsics k;
  k.width = 512;
  k.height = 424;
  k.fx = k.fy = 365.0;
  k.cx = 255.5;
  k.cy = 211.5;
  return k;
}

int add_grey(Scene& scene, float albedo) {
  Material material;
  material.name = "grey";
  material.base_color = {albedo, albedo, albedo, 1.f};
  scene.materials.push_back(material);
  return static_cast<int>(scene.materials.size()) - 1;
}

/// A fronto-parallel plane z = `z` with a grey material, seen by a camera at the origin.
Scene grey_plane(double z, float albedo) {
  Scene scene = test::make_plane_scene(z, 20.0);
  scene.meshes[0].material = add_grey(scene, albedo);
  return scene;
}

/// Quad facing -z over [x0, x1] × [y0, y1] at depth z.
Mesh quad(const std::string& name, float x0, float x1, float y0, float y1, float z, int material, std::uint16_t id) {
  Mesh mesh;
  mesh.name = name;
  mesh.positions = {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}};
  mesh.indices = {0, 2, 1, 0, 3, 2};
  mesh.material = material;
  mesh.instance_id = id;
  return mesh;
}

constexpr double kNearZ = 1.5, kFarZ = 1.9, kEdgeX = 0.1;

/// Near quad (x < kEdgeX) at kNearZ in front of a far quad at kFarZ, both albedo 0.5.
Scene step_scene() {
  Scene scene;
  const int grey = add_grey(scene, 0.5f);
  scene.meshes.push_back(quad("near", -3.f, float(kEdgeX), -3.f, 3.f, float(kNearZ), grey, 1));
  scene.meshes.push_back(quad("far", -5.f, 5.f, -5.f, 5.f, float(kFarZ), grey, 2));
  scene.instance_names = {"near", "far"};
  return scene;
}

struct Capture {
  Frame exact;
  Measurement measured;
};

Capture capture(const RayCaster& caster, const TofSensor& tof, std::uint64_t seed = 7, std::uint32_t view = 0) {
  const PinholeIntrinsics k = kinect_v2();
  Capture c;
  c.exact = caster.render(k, Mat4d::Identity());
  c.measured = tof.measure(c.exact, SensorContext{caster, k, Mat4d::Identity(), seed, view});
  return c;
}

/// Incidence angle of pixel i of the exact frame (normal vs pixel ray).
double incidence(const Frame& frame, const PinholeIntrinsics& k, std::size_t i) {
  const int u = static_cast<int>(i % static_cast<std::size_t>(frame.width));
  const int v = static_cast<int>(i / static_cast<std::size_t>(frame.width));
  const Vec3d ray = k.ray_z1(u, v).normalized();
  return std::acos(std::min(1.0, std::abs(frame.normal[i].cast<double>().dot(ray))));
}

struct NoiseStats {
  double measured = 0.0;  ///< std of (measured − exact) z over valid pixels, m
  double expected = 0.0;  ///< RMS of the per-pixel documented σ, m
  double valid_fraction = 0.0;
};

/// Measured error std vs the documented σ = σ_F(z, θ) · sqrt(reference_albedo / albedo).
NoiseStats noise_stats(const Capture& c, double albedo) {
  const PinholeIntrinsics k = kinect_v2();
  double sum = 0.0, sum2 = 0.0, expected2 = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < c.exact.size(); ++i) {
    if (!c.measured.valid[i]) continue;
    const double e = double(c.measured.depth[i]) - double(c.exact.depth[i]);
    const double s = TofSensor::fankhauser_sigma(c.exact.depth[i], incidence(c.exact, k, i)) * std::sqrt(0.5 / albedo);
    sum += e;
    sum2 += e * e;
    expected2 += s * s;
    ++n;
  }
  NoiseStats stats;
  if (n == 0) return stats;
  const double mean = sum / double(n);
  stats.measured = std::sqrt(sum2 / double(n) - mean * mean);
  stats.expected = std::sqrt(expected2 / double(n));
  stats.valid_fraction = double(n) / double(c.exact.size());
  return stats;
}

std::size_t valid_count(const Measurement& m) {
  std::size_t n = 0;
  for (const auto v : m.valid) n += v;
  return n;
}

TEST(SensorTof, NoiseFollowsFankhauserAtReferenceAlbedo) {
  const TofSensor tof;
  for (const double z : {1.0, 2.0, 3.0, 4.0}) {
    const Scene scene = grey_plane(z, 0.5f);
    const RayCaster caster(scene);
    const NoiseStats s = noise_stats(capture(caster, tof), 0.5);
    std::printf("tof sigma at z=%.0f m: measured %.3f mm, expected %.3f mm (formula at theta=0: %.3f mm), ratio %.4f, valid %.4f\n",
                z, 1e3 * s.measured, 1e3 * s.expected, 1e3 * TofSensor::fankhauser_sigma(z, 0.0),
                s.measured / s.expected, s.valid_fraction);
    EXPECT_GT(s.valid_fraction, 0.99) << "z=" << z;
    EXPECT_NEAR(s.measured / s.expected, 1.0, 0.15) << "z=" << z;
  }
}

TEST(SensorTof, QuarteringTheAlbedoDoublesSigma) {
  const TofSensor tof;
  const Scene bright = grey_plane(2.0, 0.5f), dark = grey_plane(2.0, 0.125f);
  const RayCaster bright_caster(bright), dark_caster(dark);
  const NoiseStats b = noise_stats(capture(bright_caster, tof), 0.5);
  const NoiseStats d = noise_stats(capture(dark_caster, tof), 0.125);
  const double ratio = d.measured / b.measured;
  std::printf("tof albedo 0.5: %.3f mm, albedo 0.125: %.3f mm (expected %.3f mm), ratio %.4f (law: 2)\n",
              1e3 * b.measured, 1e3 * d.measured, 1e3 * d.expected, ratio);
  EXPECT_GT(d.valid_fraction, 0.99);
  EXPECT_NEAR(ratio, 2.0, 0.2 * 2.0);
}

TEST(SensorTof, FlyingPixelsLieAtTheEdgeAndBetweenTheSurfaces) {
  const TofSensor tof;
  const Scene scene = step_scene();
  const RayCaster caster(scene);
  const Capture c = capture(caster, tof);
  const PinholeIntrinsics k = kinect_v2();
  const double u_edge = k.cx + k.fx * kEdgeX / kNearZ;  // the discontinuity, continuous column
  // "Beyond the noise": 6σ. Of ~217k Gaussian draws 0.12 are expected beyond 5σ (this seed has
  // 2 pure-noise pixels at 5.0σ and 5.2σ); beyond 6σ the expectation is 4e-4.
  constexpr double kBeyond = 6.0;
  const double sigma_near = TofSensor::fankhauser_sigma(kNearZ, 0.7), sigma_far = TofSensor::fankhauser_sigma(kFarZ, 0.7);
  std::size_t flying = 0, outside = 0, not_between = 0;
  int u_min = k.width, u_max = -1;
  for (std::size_t i = 0; i < c.exact.size(); ++i) {
    if (!c.measured.valid[i]) continue;
    const double z = c.exact.depth[i];
    const double sigma = TofSensor::fankhauser_sigma(z, incidence(c.exact, k, i));
    if (std::abs(double(c.measured.depth[i]) - z) <= kBeyond * sigma) continue;
    ++flying;
    const int u = static_cast<int>(i % static_cast<std::size_t>(k.width));
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
    const double d = c.measured.depth[i];
    const bool far_from_edge = std::abs(u - u_edge) > 2.0;
    const bool between = d >= kNearZ - kBeyond * sigma_near && d <= kFarZ + kBeyond * sigma_far;
    outside += far_from_edge;
    not_between += !between;
    if (far_from_edge || !between)
      std::printf("  pixel (%d, %zu): exact %.4f m, measured %.4f m, sigma %.3f mm\n", u, i / static_cast<std::size_t>(k.width),
                  z, d, 1e3 * sigma);
  }
  std::printf("tof flying pixels: %zu in columns [%d, %d] (edge at u=%.2f), %zu farther than 2 px, %zu not between\n",
              flying, u_min, u_max, u_edge, outside, not_between);
  EXPECT_GT(flying, static_cast<std::size_t>(k.height) / 2);  // the edge column mixes both surfaces
  EXPECT_EQ(outside, 0u);
  EXPECT_EQ(not_between, 0u);

  // Without supersampling every pixel is a single return: no flying pixels at all.
  const TofSensor single_ray(SensorParams{{"supersample", "1"}});
  const Capture s = capture(caster, single_ray);
  std::size_t beyond = 0;
  for (std::size_t i = 0; i < s.exact.size(); ++i)
    if (s.measured.valid[i] &&
        std::abs(double(s.measured.depth[i]) - s.exact.depth[i]) > kBeyond * TofSensor::fankhauser_sigma(s.exact.depth[i], incidence(s.exact, k, i)))
      ++beyond;
  EXPECT_EQ(beyond, 0u);
  EXPECT_EQ(valid_count(s.measured), k.pixel_count());
}

TEST(SensorTof, SingleFrequencyWrapsBeyondTheAmbiguityRange) {
  const Scene scene = grey_plane(2.5, 0.5f);
  const RayCaster caster(scene);
  const PinholeIntrinsics k = kinect_v2();
  const TofSensor wrap(SensorParams{{"freq1_mhz", "80"}, {"freq2_mhz", "0"}, {"freq3_mhz", "0"}});
  const double ambiguity = wrap.unambiguous_range();
  EXPECT_NEAR(ambiguity, 1.8737, 1e-4);
  const Capture c = capture(caster, wrap);
  double sum = 0.0, worst = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < c.exact.size(); ++i) {
    if (!c.measured.valid[i]) continue;
    const int u = static_cast<int>(i % static_cast<std::size_t>(k.width));
    const int v = static_cast<int>(i / static_cast<std::size_t>(k.width));
    const double ray_norm = k.ray_z1(u, v).norm();
    const double range = c.exact.range[i], wrapped = range - ambiguity;
    const double expected = wrapped / ray_norm;  // r mod c/(2f), back to z
    const double theta = incidence(c.exact, k, i);
    const double sigma = wrap.sigma(expected, wrapped, theta, 0.5 * std::cos(theta) / (range * range));
    const double e = double(c.measured.depth[i]) - expected;
    sum += e;
    worst = std::max(worst, std::abs(e) / sigma);
    ++n;
  }
  const std::size_t centre = c.exact.index(256, 212);
  std::printf("tof 80 MHz plane at 2.5 m: centre measures %.4f m (2.5 - %.4f = %.4f), mean error %.3f mm, worst %.2f sigma\n",
              double(c.measured.depth[centre]), ambiguity, 2.5 - ambiguity, 1e3 * sum / double(n), worst);
  EXPECT_GT(double(n) / double(c.exact.size()), 0.99);
  EXPECT_LT(std::abs(sum / double(n)), 1e-3);
  EXPECT_LT(worst, 6.0);

  const TofSensor invalid(SensorParams{{"freq1_mhz", "80"}, {"freq2_mhz", "0"}, {"freq3_mhz", "0"}, {"unwrap_fail", "invalid"}});
  EXPECT_EQ(valid_count(capture(caster, invalid).measured), 0u);

  // Kinect v2 triplet: 2.5 m is well inside 18.7 m and unwraps to the true depth.
  const TofSensor triplet;
  EXPECT_NEAR(triplet.unambiguous_range(), 18.737, 1e-3);
  const NoiseStats s = noise_stats(capture(caster, triplet), 0.5);
  EXPECT_GT(s.valid_fraction, 0.99);
  EXPECT_NEAR(s.measured / s.expected, 1.0, 0.15);
}

TEST(SensorTof, RangeLimits) {
  const TofSensor tof;
  for (const double z : {0.4, 4.8}) {
    const Scene scene = grey_plane(z, 0.5f);
    const RayCaster caster(scene);
    EXPECT_EQ(valid_count(capture(caster, tof).measured), 0u) << "z=" << z;
  }
  const Scene scene = grey_plane(2.0, 0.5f);
  const RayCaster caster(scene);
  EXPECT_EQ(valid_count(capture(caster, tof).measured), kinect_v2().pixel_count());
  // max_depth below the plane: nothing is measured.
  const TofSensor near_only(SensorParams{{"max_depth", "1.5"}});
  EXPECT_EQ(valid_count(capture(caster, near_only).measured), 0u);
}

TEST(SensorTof, LowAmplitudeAndSaturationAreInvalid) {
  const TofSensor tof;
  {
    const Scene black = grey_plane(2.0, 0.0f);
    const RayCaster caster(black);
    EXPECT_EQ(valid_count(capture(caster, tof).measured), 0u);
  }
  {
    const Scene dark = grey_plane(3.0, 0.02f);  // A = 0.02/9 = 0.0022 < min_amplitude 0.003
    const RayCaster caster(dark);
    EXPECT_EQ(valid_count(capture(caster, tof).measured), 0u);
  }
  {
    const Scene white = grey_plane(0.55, 1.0f);  // A = 1/0.3025 = 3.3 > max_amplitude 3 in the centre
    const RayCaster caster(white);
    const Capture c = capture(caster, tof);
    EXPECT_FALSE(c.measured.valid[c.exact.index(256, 212)]);
    const Scene grey = grey_plane(0.55, 0.5f);  // A = 1.65: measured
    const RayCaster grey_caster(grey);
    EXPECT_EQ(valid_count(capture(grey_caster, tof).measured), kinect_v2().pixel_count());
  }
}

TEST(SensorTof, DeterministicAndThreadCountIndependent) {
  const Scene scene = step_scene();
  const RayCaster one(scene, 1), two(scene, 2);
  const TofSensor tof;
  const Capture a = capture(one, tof, 11), b = capture(two, tof, 11), again = capture(one, tof, 11);
  const Capture other_seed = capture(one, tof, 12);
  EXPECT_EQ(a.measured.depth, b.measured.depth);
  EXPECT_EQ(a.measured.valid, b.measured.valid);
  EXPECT_EQ(a.measured.depth, again.measured.depth);
  EXPECT_NE(a.measured.depth, other_seed.measured.depth);
  EXPECT_EQ(a.measured.color, a.exact.color);
}

TEST(SensorTof, AdaptiveSupersamplingMatchesFullSupersampling) {
  // Only pixels near discontinuities are supersampled by default; supersampling every pixel
  // must give the same measurement up to the second-order footprint effect.
  const TofSensor adaptive, full(SensorParams{{"adaptive", "0"}});
  for (const bool sphere : {false, true}) {
    const Scene scene = sphere ? test::make_sphere_scene({0.2, -0.1, 2.0}, 0.6, 64, 128) : step_scene();
    const RayCaster caster(scene);
    const Capture a = capture(caster, adaptive), f = capture(caster, full);
    std::size_t mismatched = 0;
    double worst = 0.0, worst_sigma = 0.0, worst_theta = 0.0;
    for (std::size_t i = 0; i < a.exact.size(); ++i) {
        if (a.measured.valid[i] != f.measured.valid[i]) ++mismatched;
      else if (a.measured.valid[i]) {
        const double sigma = TofSensor::fankhauser_sigma(a.exact.depth[i], incidence(a.exact, kinect_v2(), i));
        const double d = std::abs(double(a.measured.depth[i]) - double(f.measured.depth[i]));
        worst = std::max(worst, d);
        if (d / sigma > worst_sigma) worst_theta = incidence(a.exact, kinect_v2(), i);
        worst_sigma = std::max(worst_sigma, d / sigma);
      }
    }
    std::printf("tof adaptive vs full (%s): %zu validity mismatches, worst depth difference %.4f mm, worst %.3f sigma (at incidence %.1f deg)\n",
                sphere ? "sphere" : "step", mismatched, 1e3 * worst, worst_sigma, worst_theta * 180.0 / 3.14159265358979);
    EXPECT_EQ(mismatched, 0u);
    // Near grazing incidence the footprint-mean θ of full supersampling differs from the centre θ,
    // so σ (not the depth) differs slightly: the same normal draw lands a fraction of σ apart.
    EXPECT_LT(worst_sigma, 0.5);
  }
}

TEST(SensorTof, ParametersAndBadValues) {
  const TofSensor tof;
  EXPECT_EQ(tof.name(), "tof");
  const nlohmann::json p = tof.parameters();
  for (const char* key : {"supersample", "adaptive", "edge_tolerance", "freq1_mhz", "freq2_mhz", "freq3_mhz", "unwrap_fail",
                          "min_depth", "max_depth", "reference_albedo", "min_amplitude", "max_amplitude"})
    EXPECT_TRUE(p.contains(key)) << key;
  EXPECT_EQ(p["supersample"], 4.0);
  EXPECT_EQ(p["unwrap_fail"], "wrap");
  const std::vector<SensorParams> bad = {
      {{"supersample", "0"}},       {{"supersample", "2.5"}},      {{"supersample", "x"}},
      {{"adaptive", "2"}},          {{"unwrap_fail", "clamp"}},    {{"freq1_mhz", "-1"}},
      {{"freq1_mhz", "0"}, {"freq2_mhz", "0"}, {"freq3_mhz", "0"}}, {{"min_depth", "5"}},
      {{"reference_albedo", "0"}},  {{"max_amplitude", "0"}},      {{"no_such_key", "1"}},
      {{"edge_tolerance", "-1"}}};
  for (const auto& params : bad) EXPECT_THROW(TofSensor{params}, Error) << params.begin()->first;
}


/// A concave corner: a back wall at z = 2 m (x < kCornerX) meeting a side wall x = kCornerX that
/// runs from z = 0.3 to 2 m toward the camera, both albedo 0.5. The corner line is at column
/// cx + fx·kCornerX/2 = 346.75.
constexpr double kCornerX = 0.5, kCornerZ = 2.0;
Scene corner_scene() {
  Scene scene;
  const int grey = add_grey(scene, 0.5f);
  scene.meshes.push_back(quad("back", -3.f, float(kCornerX), -3.f, 3.f, float(kCornerZ), grey, 1));
  Mesh side;
  side.name = "side";
  const auto x = float(kCornerX), z0 = 0.3f, z1 = float(kCornerZ);
  side.positions = {{x, -3.f, z0}, {x, -3.f, z1}, {x, 3.f, z1}, {x, 3.f, z0}};
  side.indices = {0, 1, 2, 0, 2, 3};
  side.material = grey;
  side.instance_id = 2;
  scene.meshes.push_back(side);
  scene.instance_names = {"back", "side"};
  return scene;
}

/// Mean of (b − a) depth over pixels valid in both, columns [u0, u1], rows [v0, v1]; `longer`
/// counts the pixels where b > a.
struct Shift {
  double mean = 0.0;
  double longer_fraction = 0.0;
  std::size_t pixels = 0;
};
Shift depth_shift(const Measurement& a, const Measurement& b, int u0, int u1, int v0, int v1) {
  const PinholeIntrinsics k = kinect_v2();
  Shift s;
  std::size_t longer = 0;
  for (int v = v0; v <= v1; ++v)
    for (int u = u0; u <= u1; ++u) {
      const auto i = static_cast<std::size_t>(v * k.width + u);
      if (!a.valid[i] || !b.valid[i]) continue;
      s.mean += double(b.depth[i]) - double(a.depth[i]);
      longer += b.depth[i] > a.depth[i];
      ++s.pixels;
    }
  if (s.pixels > 0) {
    s.mean /= double(s.pixels);
    s.longer_fraction = double(longer) / double(s.pixels);
  }
  return s;
}

// One-bounce multipath in a concave corner: the indirect paths are longer than the direct one, so
// the measured depth gets longer near the corner (the known ToF multipath bias, Fuchs 2010,
// Naik et al. 2015), most on the side wall, which the camera sees at ~76° incidence (weak direct
// return) while it is lit by the back wall. The same seed draws the same axial noise with and
// without multipath, so (on − off) is the bias plus a little noise.
TEST(SensorTof, MultipathLengthensDepthNearAConcaveCorner) {
  const Scene scene = corner_scene();
  const RayCaster caster(scene);
  const Capture off = capture(caster, TofSensor());
  const Capture on = capture(caster, TofSensor(SensorParams{{"multipath", "1"}}));
  const Measurement exact{off.exact.depth, std::vector<std::uint8_t>(off.exact.size(), 1), {}};
  // Back-wall pixels up to 47 px (~26 cm) left of the corner line (u = 346.75), central rows;
  // side-wall pixels just right of it.
  const Shift back = depth_shift(off.measured, on.measured, 300, 343, 160, 260);
  const Shift back_vs_exact = depth_shift(exact, on.measured, 300, 343, 160, 260);
  const Shift side = depth_shift(off.measured, on.measured, 349, 356, 160, 260);
  std::printf("[tof] multipath near the corner: back wall %+.2f mm vs without (%.1f %% of %zu px longer), "
              "%+.2f mm vs exact; side wall %+.2f mm vs without\n",
              1e3 * back.mean, 100 * back.longer_fraction, back.pixels, 1e3 * back_vs_exact.mean, 1e3 * side.mean);
  ASSERT_GT(back.pixels, 4000u);
  EXPECT_GT(back.mean, 2e-3);
  EXPECT_GT(back.longer_fraction, 0.95);
  EXPECT_GT(back_vs_exact.mean, 2e-3);  // longer than exact, not only longer than without multipath
  ASSERT_GT(side.pixels, 500u);
  EXPECT_GT(side.mean, 10e-3);
  EXPECT_GT(side.longer_fraction, 0.95);
}

// A single plane facing the camera has nothing to bounce off: multipath changes nothing.
TEST(SensorTof, MultipathLeavesAnIsolatedPlaneUnchanged) {
  const Scene scene = grey_plane(2.0, 0.5f);
  const RayCaster caster(scene);
  const Capture off = capture(caster, TofSensor());
  const Capture on = capture(caster, TofSensor(SensorParams{{"multipath", "1"}}));
  EXPECT_GT(valid_count(on.measured), on.exact.size() / 2);
  EXPECT_EQ(on.measured.valid, off.measured.valid);
  EXPECT_EQ(on.measured.depth, off.measured.depth);
}

TEST(SensorTof, MultipathDeterministicAndThreadCountIndependent) {
  const Scene scene = corner_scene();
  const RayCaster two(scene, 2), one(scene, 1);
  const TofSensor tof(SensorParams{{"multipath", "1"}, {"multipath_samples", "8"}});
  const Capture a = capture(two, tof, 9, 1), b = capture(one, tof, 9, 1), c = capture(two, tof, 10, 1);
  EXPECT_EQ(a.measured.depth, b.measured.depth);
  EXPECT_EQ(a.measured.valid, b.measured.valid);
  EXPECT_NE(a.measured.depth, c.measured.depth);
  const nlohmann::json p = tof.parameters();
  EXPECT_EQ(p.at("multipath").get<double>(), 1.0);
  EXPECT_EQ(p.at("multipath_samples").get<double>(), 8.0);
  EXPECT_EQ(TofSensor().parameters().at("multipath").get<double>(), 0.0);
  EXPECT_THROW(TofSensor(SensorParams{{"multipath", "2"}}), Error);
  EXPECT_THROW(TofSensor(SensorParams{{"multipath_samples", "0"}}), Error);
  EXPECT_THROW(TofSensor(SensorParams{{"multipath_samples", "2.5"}}), Error);
  EXPECT_THROW(TofSensor(SensorParams{{"multipath_scale", "-1"}}), Error);
}

}  // namespace
}  // namespace synthreg
