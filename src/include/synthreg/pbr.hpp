#pragma once
// View-dependent shading (`--shading pbr`): the glTF 2.0 metallic-roughness BRDF under punctual
// lights (KHR_lights_punctual), with shadows decided by the ray caster's occlusion rays.
//
// Units. A light's `irradiance` is E_perp, the illuminance on a surface facing it: a directional
// light's intensity in lux, a point or spot light's intensity (candela) / d^2 with the range and
// cone falloffs of KHR_lights_punctual. The shaded value is the outgoing radiance
//   L_o = sum_lights f(v, l) · E_perp · (n·l)  [+ the ambient term of the default lights],
// in cd/m^2 (nit) for scene lights, and the colour buffer holds L_o directly: one unit of colour
// is 1 nit, as the glTF sample viewer shows it at exposure 1. With the scene's lights there is
// no ambient term. The default lights (a scene without lights) are the Lambert model's two
// directional lights with E_perp = pi · intensity, so that a Lambertian surface of albedo rho
// has L_o = rho · intensity · (n·l), the Lambert model's value, and its ambient as a uniform
// environment (pbr_ambient below). docs/sensors/color_camera.md, "Shading".
#include <cstdint>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/scene.hpp"

namespace synthreg {

struct LambertLights;

/// A light in the form the shader uses, world frame.
struct ShadingLight {
  LightType type = LightType::kDirectional;
  Vec3d position = Vec3d::Zero();    ///< point, spot
  Vec3d to_light = Vec3d::UnitY();   ///< directional: unit vector toward the light
  Vec3d spot_axis = -Vec3d::UnitZ(); ///< spot: unit, where it shines
  Vec3f intensity = Vec3f::Ones();   ///< colour · intensity: lux (directional) or candela
  double range = 0.0;                ///< metres, 0 = infinite
  double spot_scale = 1.0, spot_offset = 0.0;  ///< KHR_lights_punctual's angular falloff
};

struct PbrLights {
  std::vector<ShadingLight> lights;  ///< at most kMaxPbrLights
  float ambient = 0.f;               ///< uniform environment radiance (default lights only)
  bool from_scene = false;           ///< the scene's KHR_lights_punctual lights, not the defaults
};

/// Visibility bits are one 64-bit mask per pixel.
inline constexpr std::size_t kMaxPbrLights = 64;

/// The scene's lights, or (none in the scene) the two directional lights and the ambient of
/// `defaults` as described above. Throws synthreg::Error for more than kMaxPbrLights lights or
/// a non-finite or negative default light.
[[nodiscard]] PbrLights pbr_lights(const Scene& scene, const LambertLights& defaults);

/// What a light delivers at point `p`: unit direction toward it, distance (infinity for a
/// directional light) and E_perp (zero outside a spot's cone or a point light's range).
struct Incident {
  Vec3d l = Vec3d::UnitY();
  double distance = 0.0;
  Vec3f irradiance = Vec3f::Zero();
};
[[nodiscard]] Incident incident(const ShadingLight& light, const Vec3d& p);

/// The material at a surface point.
struct PbrSurface {
  Vec3f base_color = Vec3f::Ones();  ///< linear
  float metallic = 0.f;
  float roughness = 1.f;             ///< perceptual; alpha = roughness^2
  float specular = 1.f;              ///< dielectric specular weight (KHR_materials_specular)
};

/// f(v, l) · (n·l) of glTF 2.0 Appendix B for unit n, v, l; zero when n·l <= 0 or n·v <= 0.
[[nodiscard]] Vec3f pbr_brdf_cos(const PbrSurface& s, const Vec3f& n, const Vec3f& v, const Vec3f& l);

/// The default lights' ambient: a uniform environment of radiance `ambient`, reflected with the
/// normal-incidence Fresnel as the specular albedo: ambient · mix((1 - w F0) rho + w F0, rho, metallic).
[[nodiscard]] Vec3f pbr_ambient(const PbrSurface& s, float ambient);

/// Whether light direction `l` can light the point: in front of both the geometric and the
/// shading normal (both facing the viewer). Only these lights get an occlusion ray.
[[nodiscard]] inline bool faces_light(const Vec3d& n_geometric, const Vec3f& n_shading, const Vec3d& l) {
  return n_geometric.dot(l) > 0.0 && n_shading.dot(l.cast<float>()) > 0.f;
}

/// L_o at a surface point seen from direction `v` (unit, toward the viewer): the ambient plus
/// every light whose bit is set in `visible` (lit side, not occluded).
[[nodiscard]] Vec3f pbr_radiance(const PbrLights& lights, const PbrSurface& s, const Vec3d& p, const Vec3f& n,
                                 const Vec3f& v, std::uint64_t visible);

}  // namespace synthreg
