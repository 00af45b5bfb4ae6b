#include "synthreg/sensor_noise.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace synthreg {
namespace {
constexpr double kHalfPi = std::numbers::pi / 2.0;

double number_or(const nlohmann::json& params, const char* key, double fallback) {
  if (!params.is_object() || !params.contains(key) || !params.at(key).is_number()) return fallback;
  return params.at(key).get<double>();
}
}  // namespace

double kinect_v1_sigma_axial_parts(double z, double inv_sqrt_z, double g) {
  // Nguyen, Izadi, Lovell 2012, axial model (the form valid over the full angle range).
  return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4) + 0.0001 * inv_sqrt_z * g * g;
}

double kinect_v1_sigma_axial(double z, double theta) {
  return kinect_v1_sigma_axial_parts(z, 1.0 / std::sqrt(z), theta / (kHalfPi - theta));
}

double kinect_v1_sigma_lateral_px(double theta) {
  // Nguyen, Izadi, Lovell 2012, lateral model in pixels.
  return 0.8 + 0.035 * theta / (kHalfPi - theta);
}

double tof_fankhauser_sigma(double z, double theta) {
  // Fankhauser et al., ICAR 2015: σ_z[mm] = 1.5 − 0.5·z + 0.3·z² + 0.1·z^{3/2}·θ²/(π/2 − θ)².
  const double t = std::min(theta, kHalfPi - 1e-6);
  const double grazing = t * t / ((kHalfPi - t) * (kHalfPi - t));
  return 1e-3 * (1.5 - 0.5 * z + 0.3 * z * z + 0.1 * std::pow(z, 1.5) * grazing);
}

double gaussian_sigma(double a, double b, double z) { return a + b * z * z; }

double DepthNoise::sigma_axial(double z, double theta) const {
  double s = 0.0;
  if (model == "gaussian") s = gaussian_sigma(a, b, z);
  else if (model == "kinect_v1") s = axial_scale * kinect_v1_sigma_axial(z, theta);
  else if (model == "tof") s = tof_fankhauser_sigma(z, theta);
  return std::max(s, floor);
}

double DepthNoise::sigma_lateral(double z, double theta, double focal_px) const {
  const double px = model == "kinect_v1" ? std::max(lateral_scale * kinect_v1_sigma_lateral_px(theta), footprint_px)
                                         : footprint_px;
  return z * px / focal_px;
}

DepthNoise depth_noise_from_manifest(const nlohmann::json& sensor, double depth_scale) {
  DepthNoise n;
  if (sensor.is_object()) {
    n.model = sensor.value("model", std::string("ideal"));
    const nlohmann::json params = sensor.contains("parameters") ? sensor.at("parameters") : nlohmann::json::object();
    n.a = number_or(params, "a", 0.001);
    n.b = number_or(params, "b", 0.0019);
    n.axial_scale = number_or(params, "axial_scale", 1.0);
    n.lateral_scale = number_or(params, "lateral_scale", 1.0);
  }
  n.floor = depth_scale > 0 ? 1.0 / (depth_scale * std::sqrt(12.0)) : 0.0;
  return n;
}

}  // namespace synthreg
