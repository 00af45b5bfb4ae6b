#include "synthreg/pbr.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "synthreg/error.hpp"
#include "synthreg/raycaster.hpp"

namespace synthreg {

namespace {

constexpr float kInvPi = std::numbers::inv_pi_v<float>;
constexpr float kDielectricF0 = 0.04f;  // ((ior - 1) / (ior + 1))^2 for ior = 1.5 (glTF 2.0 B.3.4)

ShadingLight to_shading(const Light& l) {
  ShadingLight s;
  s.type = l.type;
  s.position = l.position;
  s.to_light = -l.direction;
  s.spot_axis = l.direction;
  s.intensity = l.color * l.intensity;
  s.range = l.range;
  if (l.type == LightType::kSpot) {
    // KHR_lights_punctual, "Inner and Outer Cone Angles" (its recommended implementation).
    const double cos_outer = std::cos(double(l.outer_cone)), cos_inner = std::cos(double(l.inner_cone));
    s.spot_scale = 1.0 / std::max(0.001, cos_inner - cos_outer);
    s.spot_offset = -cos_outer * s.spot_scale;
  }
  return s;
}

ShadingLight default_light(const Vec3f& direction, float intensity, const char* name) {
  if (!direction.allFinite() || !(direction.squaredNorm() > 0.f) || !std::isfinite(intensity) || intensity < 0.f)
    throw Error(std::string("pbr shading: the default ") + name + " light needs a finite non-zero direction and intensity >= 0");
  ShadingLight s;
  s.to_light = direction.cast<double>().normalized();
  s.intensity = Vec3f::Constant(std::numbers::pi_v<float> * intensity);  // E_perp = pi I: Lambert's rho I (n·l)
  return s;
}

// Schlick's approximation (glTF 2.0 B.3.4): F0 + (1 - F0) (1 - |v·h|)^5.
float schlick_weight(float v_dot_h) {
  const float m = std::clamp(1.f - std::abs(v_dot_h), 0.f, 1.f);
  const float m2 = m * m;
  return m2 * m2 * m;
}

}  // namespace

PbrLights pbr_lights(const Scene& scene, const LambertLights& defaults) {
  PbrLights out;
  if (scene.lights.size() > kMaxPbrLights)
    throw Error("pbr shading: the scene has " + std::to_string(scene.lights.size()) + " lights, at most " +
                std::to_string(kMaxPbrLights) + " are supported");
  if (!scene.lights.empty()) {
    out.from_scene = true;
    for (const Light& l : scene.lights) out.lights.push_back(to_shading(l));
    return out;
  }
  if (!std::isfinite(defaults.ambient) || defaults.ambient < 0.f) throw Error("pbr shading: the ambient must be finite and >= 0");
  out.ambient = defaults.ambient;
  out.lights.push_back(default_light(defaults.key_direction, defaults.key_intensity, "key"));
  out.lights.push_back(default_light(defaults.fill_direction, defaults.fill_intensity, "fill"));
  return out;
}

Incident incident(const ShadingLight& light, const Vec3d& p) {
  Incident in;
  if (light.type == LightType::kDirectional) {
    in.l = light.to_light;
    in.distance = std::numeric_limits<double>::infinity();
    in.irradiance = light.intensity;
    return in;
  }
  const Vec3d to = light.position - p;
  const double d2 = to.squaredNorm();
  in.distance = std::sqrt(d2);
  if (!(in.distance > 0.0)) return in;  // the point is the light: no defined direction
  in.l = to / in.distance;
  // KHR_lights_punctual, "Range Property": inverse square, windowed by clamp(1 - (d/r)^4, 0, 1).
  double attenuation = 1.0 / d2;
  if (light.range > 0.0) {
    const double x = d2 / (light.range * light.range);
    attenuation *= std::clamp(1.0 - x * x, 0.0, 1.0);
  }
  if (light.type == LightType::kSpot) {
    const double a = std::clamp(light.spot_axis.dot(-in.l) * light.spot_scale + light.spot_offset, 0.0, 1.0);
    attenuation *= a * a;
  }
  in.irradiance = light.intensity * static_cast<float>(attenuation);
  return in;
}

Vec3f pbr_brdf_cos(const PbrSurface& s, const Vec3f& n, const Vec3f& v, const Vec3f& l) {
  const float n_dot_l = n.dot(l), n_dot_v = n.dot(v);
  if (!(n_dot_l > 0.f) || !(n_dot_v > 0.f)) return Vec3f::Zero();
  const Vec3f h_sum = l + v;
  const float h_norm = h_sum.norm();
  const Vec3f h = h_norm > 0.f ? Vec3f(h_sum / h_norm) : n;
  const float n_dot_h = std::max(n.dot(h), 0.f), v_dot_h = v.dot(h);
  // glTF 2.0 Appendix B.3.2: alpha = roughness^2; the Trowbridge-Reitz (GGX) distribution
  //   D = alpha^2 / (pi ((n·h)^2 (alpha^2 - 1) + 1)^2)
  // and the height-correlated Smith visibility V = G / (4 |n·l| |n·v|)
  //   V = 1 / ((|n·l| + sqrt(alpha^2 + (1 - alpha^2)(n·l)^2)) (|n·v| + sqrt(alpha^2 + (1 - alpha^2)(n·v)^2))).
  const float alpha = s.roughness * s.roughness, a2 = alpha * alpha;
  const float q = n_dot_h * n_dot_h * (a2 - 1.f) + 1.f;
  const float d = a2 * kInvPi / std::max(q * q, 1e-30f);
  const float vis = 1.f / ((n_dot_l + std::sqrt(a2 + (1.f - a2) * n_dot_l * n_dot_l)) *
                           (n_dot_v + std::sqrt(a2 + (1.f - a2) * n_dot_v * n_dot_v)));
  const float specular_lobe = d * vis;
  // B.3.5: dielectric = fresnel_mix(ior 1.5, Lambert rho/pi, specular), with
  // KHR_materials_specular's weight w; metal = conductor_fresnel(F0 = rho, specular);
  // material = mix(dielectric, metal, metallic).
  const float fw = schlick_weight(v_dot_h);
  const float f_dielectric = s.specular * (kDielectricF0 + (1.f - kDielectricF0) * fw);
  const Vec3f dielectric = (1.f - f_dielectric) * kInvPi * s.base_color + Vec3f::Constant(f_dielectric * specular_lobe);
  const Vec3f metal = (s.base_color + (Vec3f::Ones() - s.base_color) * fw) * specular_lobe;
  return ((1.f - s.metallic) * dielectric + s.metallic * metal) * n_dot_l;
}

Vec3f pbr_ambient(const PbrSurface& s, float ambient) {
  const float wf0 = s.specular * kDielectricF0;
  const Vec3f dielectric = (1.f - wf0) * s.base_color + Vec3f::Constant(wf0);
  return ambient * ((1.f - s.metallic) * dielectric + s.metallic * s.base_color);
}

Vec3f pbr_radiance(const PbrLights& lights, const PbrSurface& s, const Vec3d& p, const Vec3f& n, const Vec3f& v,
                   std::uint64_t visible) {
  Vec3f out = lights.ambient > 0.f ? pbr_ambient(s, lights.ambient) : Vec3f::Zero();
  for (std::size_t k = 0; visible != 0 && k < lights.lights.size(); ++k) {
    if (!(visible & (std::uint64_t{1} << k))) continue;
    const Incident in = incident(lights.lights[k], p);
    out += pbr_brdf_cos(s, n, v, in.l.cast<float>()).cwiseProduct(in.irradiance);
  }
  return out;
}

}  // namespace synthreg
