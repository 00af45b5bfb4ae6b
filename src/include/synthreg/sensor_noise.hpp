#pragma once
// Depth-sensor noise formulas as pure functions, shared by the generator's noise models (which
// draw noise with them) and the registration stage (which weights points by them), so each
// formula lives in one place. Sources: docs/sensors.md and docs/sensors/.
// Units: metres and radians; θ is the incidence angle between the ray and the surface normal.
#include <string>

#include <nlohmann/json.hpp>

namespace synthreg {

/// Kinect v1 axial (z-depth) standard deviation, Nguyen, Izadi, Lovell 2012:
/// 0.0012 + 0.0019 (z − 0.4)² + 0.0001/√z · θ²/(π/2 − θ)² m.
[[nodiscard]] double kinect_v1_sigma_axial(double z, double theta);
/// The same with its costly parts given: 1/√z and g = θ/(π/2 − θ) (the generator's per-pixel path
/// has both already).
[[nodiscard]] double kinect_v1_sigma_axial_parts(double z, double inv_sqrt_z, double g);
/// Kinect v1 lateral standard deviation in pixels, Nguyen 2012: 0.8 + 0.035 θ/(π/2 − θ).
[[nodiscard]] double kinect_v1_sigma_lateral_px(double theta);
/// ToF (Kinect v2 class) axial standard deviation for the reference surface, Fankhauser et al.
/// 2015: 1e-3 (1.5 − 0.5 z + 0.3 z² + 0.1 z^{3/2} θ²/(π/2 − θ)²) m, θ clamped below π/2 − 1e-6.
[[nodiscard]] double tof_fankhauser_sigma(double z, double theta);
/// The `gaussian` sensor: a + b z² m.
[[nodiscard]] double gaussian_sigma(double a, double b, double z);

/// The noise a dataset's depth images carry, as the registration stage models it: σ_a of the
/// z-depth and σ_l of the lateral position. Built from dataset.json's sensor block.
struct DepthNoise {
  std::string model = "ideal";  ///< ideal | gaussian | kinect_v1 | tof (anything else: ideal + warning-free floor)
  double a = 0.0, b = 0.0;      ///< gaussian coefficients
  double axial_scale = 1.0;     ///< kinect_v1 axial_scale
  double lateral_scale = 1.0;   ///< kinect_v1 lateral_scale
  /// Floor of σ_a in metres: the depth PNG's quantisation, one unit / √12 (1 mm PNGs: 0.29 mm).
  /// It is the whole noise of an ideal sensor, whose stored depth is still rounded to the unit.
  double floor = 0.0;
  /// Lateral σ in pixels for models without a lateral term (ideal, gaussian, tof): the pixel
  /// footprint, a uniform square of side 1 px: 1/√12 px.
  double footprint_px = 0.28867513459481287;

  /// σ_a(z, θ) in metres, never below `floor`.
  [[nodiscard]] double sigma_axial(double z, double theta) const;
  /// σ_l in metres at depth z for focal length f (pixels).
  [[nodiscard]] double sigma_lateral(double z, double theta, double focal_px) const;
};

/// Reads `{"model": ..., "parameters": {...}}` (the manifest's "sensor" object); `depth_scale`
/// is the PNG units per metre. Unknown models fall back to the ideal floor.
[[nodiscard]] DepthNoise depth_noise_from_manifest(const nlohmann::json& sensor, double depth_scale);

}  // namespace synthreg
