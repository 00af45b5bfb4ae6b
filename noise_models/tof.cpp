#include "synthreg/noise/tof.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <span>
#include <utility>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/rng.hpp"
#include "synthreg/sensor_noise.hpp"

namespace synthreg {
namespace {

constexpr double kSpeedOfLight = 299792458.0;  // m/s

/// IR reflectance stand-in: the mean of the linear RGB albedo (the scene has no 850 nm data).
double ir_albedo(const Vec3f& albedo) { return (double(albedo.x()) + double(albedo.y()) + double(albedo.z())) / 3.0; }

/// Whether the 3×3 neighbourhood of (u, v) in the exact frame is one smooth surface, so that the
/// footprint's phasor sum equals the centre return (to second order in the pixel size). Not
/// smooth: a neighbour differs in hit/miss, or the range has a kink or step (second difference
/// along a row, column or diagonal above `tolerance`·range; at the image border, where one side
/// is missing, a first difference above 10·`tolerance`·range). Creases between meshes at equal
/// depth stay smooth: mixing them changes nothing measurable.
bool smooth_neighbourhood(const Frame& frame, int u, int v, double tolerance) {
  const auto inside = [&](int x, int y) { return x >= 0 && y >= 0 && x < frame.width && y < frame.height; };
  const bool hit = frame.geometry[frame.index(u, v)] != kNoHit;
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du)
      if (inside(u + du, v + dv) && (frame.geometry[frame.index(u + du, v + dv)] != kNoHit) != hit) return false;
  if (!hit) return true;
  const double rc = frame.range[frame.index(u, v)];
  constexpr int kDirections[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
  for (const auto& d : kDirections) {
    const int au = u - d[0], av = v - d[1], bu = u + d[0], bv = v + d[1];
    const bool a_in = inside(au, av), b_in = inside(bu, bv);
    if (a_in && b_in) {
      const double second = double(frame.range[frame.index(au, av)]) + double(frame.range[frame.index(bu, bv)]) - 2.0 * rc;
      if (std::abs(second) > tolerance * rc) return false;
    } else if (a_in || b_in) {
      const double rn = a_in ? frame.range[frame.index(au, av)] : frame.range[frame.index(bu, bv)];
      if (std::abs(rn - rc) > 10.0 * tolerance * rc) return false;
    }
  }
  return true;
}

/// Albedo of a sub-ray hit. The exact frame only has albedo at pixel centres, so the sub-ray
/// takes it from the 3×3 neighbour on the same triangle, else on the same mesh and instance,
/// nearest in range; exact for untextured surfaces. Without such a neighbour: the material's
/// base colour factor (texture and vertex colours ignored).
double sub_ray_albedo(const Frame& frame, const Scene& scene, int u, int v, const WorldHit& hit, double range) {
  int best_class = 3;
  double best_dr = std::numeric_limits<double>::infinity();
  double albedo = 0.0;
  for (int dv = -1; dv <= 1; ++dv)
    for (int du = -1; du <= 1; ++du) {
      const int nu = u + du, nv = v + dv;
      if (nu < 0 || nv < 0 || nu >= frame.width || nv >= frame.height) continue;
      const std::size_t n = frame.index(nu, nv);
      if (frame.geometry[n] == kNoHit || frame.geometry[n] != hit.geometry || frame.instance[n] != hit.instance) continue;
      const int cls = frame.primitive[n] == hit.primitive ? 0 : 1;
      const double dr = std::abs(double(frame.range[n]) - range);
      if (cls < best_class || (cls == best_class && dr < best_dr)) {
        best_class = cls;
        best_dr = dr;
        albedo = ir_albedo(frame.albedo[n]);
      }
    }
  if (best_class < 3) return albedo;
  int material = -1;
  if (hit.geometry < scene.meshes.size()) material = scene.meshes[hit.geometry].material;
  else if (hit.primitive < scene.spheres.size()) material = scene.spheres[hit.primitive].material;
  if (material < 0 || static_cast<std::size_t>(material) >= scene.materials.size()) return 1.0;  // default white
  const Vec4f& base = scene.materials[static_cast<std::size_t>(material)].base_color;
  return (double(base.x()) + double(base.y()) + double(base.z())) / 3.0;
}

/// One-bounce multipath: P2 counts as lit when |P2 − C| matches the exact range at P2's pixel
/// within this fraction (the illuminator is taken to light what the camera sees).
constexpr double kLitTolerance = 0.02;

/// One pixel's one-bounce (camera → P2 → P1 → camera) returns, in the units of the direct
/// amplitude (1/m²): Σ_k A_k e^{jω_f ℓ_k} per frequency, Σ A_k and Σ A_k ℓ_k, with ℓ_k half the
/// path length (the range the phase of that path corresponds to).
struct IndirectReturn {
  std::array<double, 3> re{}, im{};
  double sum_a = 0.0;
  double sum_a_range = 0.0;
};

/// Orthonormal b1, b2 completing unit n (Duff et al. 2017, "Building an orthonormal basis,
/// revisited", JCGT 6(1)).
void orthonormal_basis(const Vec3d& n, Vec3d& b1, Vec3d& b2) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  b1 = Vec3d(1.0 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  b2 = Vec3d(b, sign + n.y() * n.y() * a, -n.y());
}

/// The one-bounce returns of every pixel (docs/sensors/tof.md, "Multipath"). From the exact
/// surface point P1 of the pixel centre (normal n1, IR albedo ρ1, range r1), `samples`
/// cosine-weighted directions, stratified in sin²θ, random in azimuth (KeyedRng kDepthNoise,
/// blocks 0..samples−1 of the pixel index; the depth noise draws from block 0x8000). A direction
/// that hits P2 (normal n2 facing P1) lit by the camera's illuminator at distance d2 adds
///   A_k = scale · ρ1 · ρ2 · cos θ2,src / d2² / samples,  ℓ_k = (r1 + |P1P2| + d2) / 2,
/// the Monte Carlo estimate (pdf cos θ1 / π) of ρ1 ∫ ρ2 cos θ1 cos θ2 cos θ2,src /
/// (π |P1P2|² d2²) dA2. ρ2 is the exact frame's albedo at P2's pixel; P2 is lit when it is in
/// the image and not hidden there (kLitTolerance).
template <class Parallel>
std::vector<IndirectReturn> one_bounce(const Frame& exact, const SensorContext& context, int samples, double scale,
                                       const std::array<double, 3>& omega, std::size_t freq_count, const Parallel& parallel) {
  const PinholeIntrinsics& K = context.intrinsics;
  const std::shared_ptr<const PixelRays> camera_rays = pixel_rays(K);  // every pixel's ray, once
  const Mat3d R = context.T_world_camera.block<3, 3>(0, 0);
  const Vec3d camera = context.T_world_camera.block<3, 1>(0, 3);
  const KeyedRng rng(context.seed, context.view, RngStream::kDepthNoise);
  const auto per_pixel = static_cast<std::size_t>(samples);
  std::vector<IndirectReturn> out(exact.size());
  std::vector<std::uint32_t> pixels;
  for (std::size_t i = 0; i < exact.size(); ++i)
    if (exact.geometry[i] != kNoHit && exact.range[i] > 0 && ir_albedo(exact.albedo[i]) > 0)
      pixels.push_back(static_cast<std::uint32_t>(i));
  const auto width = static_cast<std::uint32_t>(exact.width);
  const std::size_t chunk = std::max<std::size_t>(1, (std::size_t{1} << 18) / per_pixel);  // 2^18 rays per batch
  std::vector<WorldRay> rays;
  std::vector<WorldHit> hits;
  for (std::size_t first = 0; first < pixels.size(); first += chunk) {
    const std::size_t count = std::min(chunk, pixels.size() - first);
    rays.resize(count * per_pixel);
    hits.resize(count * per_pixel);
    parallel(count, 64, [&](std::size_t j) {
      const std::uint32_t i = pixels[first + j];
      const Vec3d p1 = camera + R * (double(exact.depth[i]) * (*camera_rays)(static_cast<int>(i % width), static_cast<int>(i / width)));
      const Vec3d n1 = (R * exact.normal[i].cast<double>()).normalized();
      Vec3d b1, b2;
      orthonormal_basis(n1, b1, b2);
      const double t_near = 1e-4 * double(exact.range[i]);  // clear of P1's own surface
      for (std::size_t s = 0; s < per_pixel; ++s) {
        const auto k = static_cast<std::uint32_t>(2 * s);
        const double sin2 = (double(s) + rng.uniform(i, k)) / double(per_pixel);
        const double phi = 2.0 * std::numbers::pi * rng.uniform(i, k + 1);
        const double sin_t = std::sqrt(sin2), cos_t = std::sqrt(std::max(0.0, 1.0 - sin2));
        const Vec3d direction = sin_t * std::cos(phi) * b1 + sin_t * std::sin(phi) * b2 + cos_t * n1;
        rays[j * per_pixel + s] = WorldRay{p1, direction, t_near, std::numeric_limits<double>::infinity()};
      }
    });
    context.caster.intersect(std::span<const WorldRay>(rays.data(), rays.size()), std::span<WorldHit>(hits.data(), hits.size()));
    parallel(count, 64, [&](std::size_t j) {
      const std::uint32_t i = pixels[first + j];
      const double r1 = exact.range[i];
      const double rho1 = ir_albedo(exact.albedo[i]);
      IndirectReturn& ret = out[i];
      for (std::size_t s = j * per_pixel; s < (j + 1) * per_pixel; ++s) {
        const WorldHit& hit = hits[s];
        if (!hit.hit() || !(hit.t > 0)) continue;
        const Vec3d p2 = rays[s].origin + hit.t * rays[s].direction;  // unit direction: t in metres
        const Vec3d to_camera = camera - p2;
        const double d2 = to_camera.norm();
        if (!(d2 > 0)) continue;
        const double cos_src = hit.normal.dot(to_camera) / (hit.normal.norm() * d2);
        if (!(cos_src > 0)) continue;  // the illuminator is behind P2's surface as P1 sees it
        const Vec3d p_camera = R.transpose() * (p2 - camera);
        if (!(p_camera.z() > 0)) continue;
        const Vec2d px = K.project(p_camera);
        if (!px.allFinite()) continue;  // beyond the lens model's fold
        const long pu = std::lround(px.x()), pv = std::lround(px.y());
        if (pu < 0 || pv < 0 || pu >= exact.width || pv >= exact.height) continue;
        const std::size_t q = exact.index(static_cast<int>(pu), static_cast<int>(pv));
        if (exact.geometry[q] == kNoHit || std::abs(double(exact.range[q]) - d2) > kLitTolerance * d2) continue;
        const double a = scale * rho1 * ir_albedo(exact.albedo[q]) * cos_src / (d2 * d2) / double(per_pixel);
        if (!(a > 0)) continue;
        const double half_path = 0.5 * (r1 + hit.t + d2);
        ret.sum_a += a;
        ret.sum_a_range += a * half_path;
        for (std::size_t f = 0; f < freq_count; ++f) {
          ret.re[f] += a * std::cos(omega[f] * half_path);
          ret.im[f] += a * std::sin(omega[f] * half_path);
        }
      }
    });
  }
  return out;
}

}  // namespace

/// One pixel's return after mixing its footprint.
struct TofSensor::Return {
  double range = 0.0;       ///< measured (unwrapped, possibly wrapped) range, m
  double amplitude = 0.0;   ///< min over frequencies of |Σ A_i e^{jφ_i}| / N², 1/m²
  double intensity = 0.0;   ///< incoherent mean Σ A_i / N² (what saturates), 1/m²
  double cos_theta = 0.0;   ///< amplitude-weighted mean cos of the incidence angle
  double true_range = 0.0;  ///< amplitude-weighted mean exact range (oracle for unwrap_fail=invalid)
};

TofSensor::TofSensor(const SensorParams& params) {
  // `unwrap_fail` is the one text parameter; ParamReader reads numbers, so take it out first.
  SensorParams numeric = params;
  if (const auto it = numeric.find("unwrap_fail"); it != numeric.end()) {
    if (it->second == "wrap") unwrap_invalid_ = false;
    else if (it->second == "invalid") unwrap_invalid_ = true;
    else throw Error("sensor 'tof': parameter unwrap_fail=" + it->second + " must be wrap or invalid");
    numeric.erase(it);
  }
  ParamReader reader("sensor 'tof'", numeric);
  reader.read("supersample", supersample_);
  reader.read("adaptive", adaptive_);
  reader.read("edge_tolerance", edge_tolerance_);
  reader.read("freq1_mhz", freq_mhz_[0]);
  reader.read("freq2_mhz", freq_mhz_[1]);
  reader.read("freq3_mhz", freq_mhz_[2]);
  reader.read("min_depth", min_depth_);
  reader.read("max_depth", max_depth_);
  reader.read("reference_albedo", reference_albedo_);
  reader.read("min_amplitude", min_amplitude_);
  reader.read("max_amplitude", max_amplitude_);
  reader.read("multipath", multipath_);
  reader.read("multipath_samples", multipath_samples_);
  reader.read("multipath_scale", multipath_scale_);
  reader.finish();

  if (supersample_ < 1 || supersample_ > 16 || supersample_ != std::floor(supersample_))
    throw Error("sensor 'tof': supersample must be an integer in [1, 16]");
  if (adaptive_ != 0 && adaptive_ != 1) throw Error("sensor 'tof': adaptive must be 0 or 1");
  if (edge_tolerance_ < 0) throw Error("sensor 'tof': edge_tolerance must be >= 0");
  if (min_depth_ < 0 || max_depth_ <= min_depth_) throw Error("sensor 'tof': need 0 <= min_depth < max_depth");
  if (!(reference_albedo_ > 0)) throw Error("sensor 'tof': reference_albedo must be > 0");
  if (min_amplitude_ < 0 || max_amplitude_ <= min_amplitude_)
    throw Error("sensor 'tof': need 0 <= min_amplitude < max_amplitude");
  if (multipath_ != 0 && multipath_ != 1) throw Error("sensor 'tof': multipath must be 0 or 1");
  if (multipath_samples_ < 1 || multipath_samples_ > 256 || multipath_samples_ != std::floor(multipath_samples_))
    throw Error("sensor 'tof': multipath_samples must be an integer in [1, 256]");
  if (!(multipath_scale_ >= 0) || !std::isfinite(multipath_scale_)) throw Error("sensor 'tof': multipath_scale must be finite and >= 0");

  std::array<double, 3> active{};
  frequency_count_ = 0;
  std::int64_t gcd_hz = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    const double f = freq_mhz_[k];
    if (f < 0 || f > 10000) throw Error("sensor 'tof': freq" + std::to_string(k + 1) + "_mhz must be in [0, 10000]");
    if (f == 0) continue;
    const std::int64_t hz = std::llround(f * 1e6);
    if (hz <= 0) throw Error("sensor 'tof': freq" + std::to_string(k + 1) + "_mhz is below 1 Hz");
    gcd_hz = std::gcd(gcd_hz, hz);
    active[static_cast<std::size_t>(frequency_count_++)] = double(hz);
  }
  if (frequency_count_ == 0) throw Error("sensor 'tof': at least one of freq1_mhz..freq3_mhz must be > 0");
  for (std::size_t k = 1; k < static_cast<std::size_t>(frequency_count_); ++k)  // ascending (3 items)
    for (std::size_t j = k; j > 0 && active[j] < active[j - 1]; --j) std::swap(active[j], active[j - 1]);
  for (std::size_t k = 0; k < static_cast<std::size_t>(frequency_count_); ++k) {
    freq_hz_[k] = active[k];
    wrap_length_[k] = kSpeedOfLight / (2.0 * active[k]);
  }
  unambiguous_range_ = kSpeedOfLight / (2.0 * double(gcd_hz));
}

nlohmann::json TofSensor::parameters() const {
  return {{"supersample", supersample_},
          {"adaptive", adaptive_},
          {"edge_tolerance", edge_tolerance_},
          {"freq1_mhz", freq_mhz_[0]},
          {"freq2_mhz", freq_mhz_[1]},
          {"freq3_mhz", freq_mhz_[2]},
          {"unwrap_fail", unwrap_invalid_ ? "invalid" : "wrap"},
          {"min_depth", min_depth_},
          {"max_depth", max_depth_},
          {"reference_albedo", reference_albedo_},
          {"min_amplitude", min_amplitude_},
          {"max_amplitude", max_amplitude_},
          {"multipath", multipath_},
          {"multipath_samples", multipath_samples_},
          {"multipath_scale", multipath_scale_},
          {"unambiguous_range", unambiguous_range_},
          {"sigma",
           "Fankhauser 2015 sigma_z(z,theta) * sqrt(A_ref/A), A = albedo*cos(theta)/r^2, "
           "A_ref = reference_albedo*cos(theta)/r^2; axial, independent per pixel"}};
}

double TofSensor::fankhauser_sigma(double z, double theta) { return tof_fankhauser_sigma(z, theta); }

double TofSensor::sigma(double z, double range, double theta, double amplitude) const {
  // Shot-noise law of AMCW ranging (Lange & Seitz 2001, background-free limit): σ ∝ 1/sqrt(A).
  // The Fankhauser fit holds for the reference surface at the same range and incidence.
  const double a_ref = reference_albedo_ * std::cos(theta) / (range * range);
  return fankhauser_sigma(z, theta) * std::sqrt(a_ref / amplitude);
}

double TofSensor::unwrap(const std::array<double, 3>& wrapped) const {
  // Brute force over the wrap counts of the lowest frequency; every other frequency takes its
  // nearest wrap count; the candidate with the smallest weighted spread wins. Weights f² are
  // the inverse variances (σ_phase-to-range ∝ 1/f).
  const auto count = static_cast<std::size_t>(frequency_count_);
  const double lowest = wrap_length_[0];
  const int candidates = std::max(1, static_cast<int>(std::ceil(unambiguous_range_ / lowest - 1e-9)));
  double best_spread = std::numeric_limits<double>::infinity();
  double best = wrapped[0];
  for (int n0 = 0; n0 < candidates; ++n0) {
    const double candidate = wrapped[0] + n0 * lowest;
    std::array<double, 3> unwrapped{};
    double sw = 0.0, swr = 0.0;
    for (std::size_t k = 0; k < count; ++k) {
      const double n = k == 0 ? 0.0 : std::round((candidate - wrapped[k]) / wrap_length_[k]);
      unwrapped[k] = k == 0 ? candidate : wrapped[k] + n * wrap_length_[k];
      const double w = (freq_hz_[k] / freq_hz_[0]) * (freq_hz_[k] / freq_hz_[0]);
      sw += w;
      swr += w * unwrapped[k];
    }
    const double fused = swr / sw;
    double spread = 0.0;
    for (std::size_t k = 0; k < count; ++k) {
      const double w = (freq_hz_[k] / freq_hz_[0]) * (freq_hz_[k] / freq_hz_[0]);
      spread += w * (unwrapped[k] - fused) * (unwrapped[k] - fused);
    }
    if (spread < best_spread) {
      best_spread = spread;
      best = fused;
    }
  }
  best = std::fmod(best, unambiguous_range_);
  return best < 0 ? best + unambiguous_range_ : best;
}

Measurement TofSensor::measure(const Frame& exact, const SensorContext& context) const {
  const PinholeIntrinsics& K = context.intrinsics;
  const std::shared_ptr<const PixelRays> camera_rays = pixel_rays(K);  // every pixel's ray, once
  if (exact.width != K.width || exact.height != K.height || exact.size() != K.pixel_count())
    throw Error("sensor 'tof': frame size does not match the intrinsics");
  const int N = static_cast<int>(supersample_);
  const auto sub_count = static_cast<std::size_t>(N * N);
  const auto freq_count = static_cast<std::size_t>(frequency_count_);

  // Per-pixel work runs in parallel over rows or chunks; every pixel's result depends on that
  // pixel's inputs only, so the output is the same on any thread count.
  tbb::task_arena arena(context.caster.threads() > 0 ? context.caster.threads() : int{tbb::task_arena::automatic});
  const auto parallel = [&](std::size_t count, std::size_t grain, auto&& body) {
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, grain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t j = r.begin(); j < r.end(); ++j) body(j);
      });
    });
  };

  // 1. Which pixels need their footprint mixed (all, or only those near discontinuities).
  //    A pixel whose whole 3×3 neighbourhood missed counts as smooth: empty in adaptive mode.
  std::vector<std::uint8_t> needs_mixing(exact.size(), 0);
  if (N > 1)
    parallel(static_cast<std::size_t>(exact.height), 8, [&](std::size_t row) {
      const int v = static_cast<int>(row);
      for (int u = 0; u < exact.width; ++u)
        needs_mixing[exact.index(u, v)] = adaptive_ == 0 || !smooth_neighbourhood(exact, u, v, edge_tolerance_);
    });
  std::vector<std::uint32_t> mixed;
  std::vector<std::int32_t> slot(exact.size(), -1);  // index into `mixed`, -1 = centre return
  for (std::size_t i = 0; i < exact.size(); ++i)
    if (needs_mixing[i]) {
      slot[i] = static_cast<std::int32_t>(mixed.size());
      mixed.push_back(static_cast<std::uint32_t>(i));
    }

  std::array<double, 3> omega{};  // phase per metre of range: 4π f / c
  for (std::size_t k = 0; k < freq_count; ++k) omega[k] = 4.0 * std::numbers::pi * freq_hz_[k] / kSpeedOfLight;

  // Wrapped range per frequency of the phasor sums (re, im) / norm; returns the smallest amplitude.
  const auto demodulate = [&](const std::array<double, 3>& re, const std::array<double, 3>& im, double norm,
                              std::array<double, 3>& wrapped) {
    double amplitude = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < freq_count; ++k) {
      amplitude = std::min(amplitude, std::hypot(re[k], im[k]) / norm);
      double phase = std::atan2(im[k], re[k]);
      if (phase < 0) phase += 2.0 * std::numbers::pi;
      wrapped[k] = phase / omega[k];
      if (wrapped[k] >= wrap_length_[k]) wrapped[k] = 0.0;
    }
    return amplitude;
  };

  // 1b. Optional one-bounce multipath of every pixel, mixed in below before unwrapping.
  const std::vector<IndirectReturn> indirect =
      multipath_ != 0 ? one_bounce(exact, context, static_cast<int>(multipath_samples_), multipath_scale_, omega, freq_count, parallel)
                      : std::vector<IndirectReturn>{};

  // 2. Mixed pixels in chunks (bounded memory): stratified sub-rays at the fixed offsets
  //    (a + 1/2)/N − 1/2, one intersect batch per chunk, then the phasor sum of each footprint
  //    (Keller & Kolb 2009). The ray and hit buffers are reused across chunks and calls on this
  //    thread; they are bound to local references because a lambda naming a thread_local would
  //    see the worker thread's copy.
  const Mat3d R = context.T_world_camera.block<3, 3>(0, 0);
  const Vec3d origin = context.T_world_camera.block<3, 1>(0, 3);
  thread_local std::vector<WorldRay> tl_rays;
  thread_local std::vector<WorldHit> tl_hits;
  std::vector<WorldRay>& rays = tl_rays;
  std::vector<WorldHit>& hits = tl_hits;
  std::vector<Return> mixed_returns(mixed.size());
  std::vector<std::uint8_t> mixed_signal(mixed.size(), 0);
  const std::size_t chunk = std::max<std::size_t>(1, (std::size_t{1} << 18) / sub_count);  // 2^18 rays per batch
  for (std::size_t first = 0; first < mixed.size(); first += chunk) {
    const std::size_t count = std::min(chunk, mixed.size() - first);
    rays.resize(count * sub_count);
    hits.resize(count * sub_count);
    parallel(count, 64, [&](std::size_t j) {
      const int u = static_cast<int>(mixed[first + j] % static_cast<std::uint32_t>(exact.width));
      const int v = static_cast<int>(mixed[first + j] / static_cast<std::uint32_t>(exact.width));
      for (int b = 0; b < N; ++b)
        for (int a = 0; a < N; ++a) {
          WorldRay& ray = rays[j * sub_count + static_cast<std::size_t>(b * N + a)];
          ray = WorldRay{};
          ray.origin = origin;
          ray.direction = R * K.ray_z1(u + (a + 0.5) / N - 0.5, v + (b + 0.5) / N - 0.5);
        }
    });
    context.caster.intersect(std::span<const WorldRay>(rays.data(), rays.size()), std::span<WorldHit>(hits.data(), hits.size()));
    parallel(count, 64, [&](std::size_t j) {
      const int u = static_cast<int>(mixed[first + j] % static_cast<std::uint32_t>(exact.width));
      const int v = static_cast<int>(mixed[first + j] / static_cast<std::uint32_t>(exact.width));
      std::array<double, 3> re{}, im{};
      double sum_a = 0.0, sum_a_cos = 0.0, sum_a_r = 0.0;
      for (std::size_t s = j * sub_count; s < (j + 1) * sub_count; ++s) {
        const WorldHit& hit = hits[s];
        if (!hit.hit()) continue;
        const double dir_norm = rays[s].direction.norm();
        const double r = hit.t * dir_norm;
        if (!(r > 0)) continue;
        const double cos_theta = std::abs(hit.normal.dot(rays[s].direction)) / (hit.normal.norm() * dir_norm);
        const double a = sub_ray_albedo(exact, context.caster.scene(), u, v, hit, r) * cos_theta / (r * r);
        if (!(a > 0)) continue;
        sum_a += a;
        sum_a_cos += a * cos_theta;
        sum_a_r += a * r;
        for (std::size_t k = 0; k < freq_count; ++k) {
          re[k] += a * std::cos(omega[k] * r);
          im[k] += a * std::sin(omega[k] * r);
        }
      }
      if (!(sum_a > 0)) return;
      // Multipath (step 1b), estimated from the pixel centre for the whole footprint.
      double indirect_a = 0.0, indirect_ar = 0.0;
      if (!indirect.empty()) {
        const IndirectReturn& ind = indirect[mixed[first + j]];
        for (std::size_t k = 0; k < freq_count; ++k) {
          re[k] += double(sub_count) * ind.re[k];
          im[k] += double(sub_count) * ind.im[k];
        }
        indirect_a = double(sub_count) * ind.sum_a;
        indirect_ar = double(sub_count) * ind.sum_a_range;
      }
      Return& ret = mixed_returns[first + j];
      std::array<double, 3> wrapped{};
      ret.amplitude = demodulate(re, im, double(sub_count), wrapped);
      ret.range = unwrap(wrapped);
      ret.intensity = (sum_a + indirect_a) / double(sub_count);
      ret.cos_theta = sum_a_cos / sum_a;
      ret.true_range = (sum_a_r + indirect_ar) / (sum_a + indirect_a);
      mixed_signal[first + j] = 1;
    });
  }

  // 3. Every pixel: its return (mixed, or the exact centre return of a smooth footprint),
  //    validity, then the axial noise.
  const KeyedRng rng(context.seed, context.view, RngStream::kDepthNoise);
  Measurement m;
  m.depth.assign(exact.size(), 0.f);
  m.valid.assign(exact.size(), 0);
  m.color = exact.color;
  parallel(static_cast<std::size_t>(exact.height), 8, [&](std::size_t row) {
    const int v = static_cast<int>(row);
    for (int u = 0; u < exact.width; ++u) {
      const std::size_t i = exact.index(u, v);
      const Vec3d ray = (*camera_rays)(u, v);
      const double ray_norm = ray.norm();
      Return ret;
      if (slot[i] >= 0) {
        const auto s = static_cast<std::size_t>(slot[i]);
        if (!mixed_signal[s]) continue;
        ret = mixed_returns[s];
      } else {
        if (exact.geometry[i] == kNoHit || !(exact.range[i] > 0)) continue;
        const double r = exact.range[i];
        const double cos_theta = std::abs(exact.normal[i].cast<double>().dot(ray)) / ray_norm;
        const double a = ir_albedo(exact.albedo[i]) * cos_theta / (r * r);
        if (!(a > 0)) continue;
        ret.range = std::fmod(r, unambiguous_range_);
        ret.amplitude = ret.intensity = a;
        ret.cos_theta = cos_theta;
        ret.true_range = r;
        if (!indirect.empty() && indirect[i].sum_a > 0) {  // multipath: direct + one-bounce phasors
          const IndirectReturn& ind = indirect[i];
          std::array<double, 3> re{}, im{}, wrapped{};
          for (std::size_t k = 0; k < freq_count; ++k) {
            re[k] = a * std::cos(omega[k] * r) + ind.re[k];
            im[k] = a * std::sin(omega[k] * r) + ind.im[k];
          }
          ret.amplitude = demodulate(re, im, 1.0, wrapped);
          ret.range = unwrap(wrapped);
          ret.intensity = a + ind.sum_a;
          ret.true_range = (a * r + ind.sum_a_range) / (a + ind.sum_a);
        }
      }
      if (!(ret.amplitude > 0) || ret.amplitude < min_amplitude_) continue;  // amplitude dropout (libfreenect2 ab_threshold)
      if (ret.intensity > max_amplitude_) continue;                          // IR saturation
      if (unwrap_invalid_ && ret.true_range >= unambiguous_range_) continue;
      const double z = ret.range / ray_norm;
      if (z < min_depth_ || z > max_depth_) continue;
      const double theta = std::acos(std::clamp(ret.cos_theta, 0.0, 1.0));
      const double noisy = z + sigma(z, ret.range, theta, ret.amplitude) * rng.normal(i);
      if (!(noisy > 0.0)) continue;
      m.depth[i] = static_cast<float>(noisy);
      m.valid[i] = 1;
    }
  });
  return m;
}

}  // namespace synthreg
