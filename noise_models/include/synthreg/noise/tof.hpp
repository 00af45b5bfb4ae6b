#pragma once
// Continuous-wave time-of-flight camera (Kinect v2 class, AMCW). Notes and sources:
// docs/sensors/tof.md.
#include <array>

#include "synthreg/noise/sensor_model.hpp"

namespace synthreg {

/// An AMCW ToF camera measures the RANGE along each pixel ray from the phase of the returned
/// modulation, per modulation frequency, and reports z-depth = range / |ray_z1(u, v)|.
///
/// - Pixel footprint: N×N stratified sub-rays per pixel (`supersample`), their returns summed
///   as phasors A_i·e^{j·4π·f·r_i/c}, A_i = ρ_i·cosθ_i / r_i² (Keller & Kolb 2009). Mixed
///   footprints at depth edges give flying pixels. With `adaptive` = 1 only pixels whose 3×3
///   neighbourhood of the exact frame is not one smooth surface are supersampled; the others
///   take the exact centre return (their sub-ray sum equals it to second order).
/// - Phase unwrapping over the frequencies `freq1_mhz..freq3_mhz` (0 = unused; one frequency
///   = single-frequency mode, which shows phase wrapping) by brute force over wrap counts up to
///   the unambiguous range c / (2·gcd(f)). Returns beyond it wrap (`unwrap_fail=wrap`) or are
///   dropped (`unwrap_fail=invalid`).
/// - Axial noise: Fankhauser et al. 2015 σ_z(z, θ) at the amplitude of a reference surface
///   (albedo `reference_albedo`, same range and incidence), scaled by the shot-noise law
///   σ = σ_F · sqrt(A_ref / A).
/// - Invalid: z outside [min_depth, max_depth], amplitude below `min_amplitude`, intensity
///   above `max_amplitude` (saturation).
/// - Optional one-bounce multipath (`multipath` = 1, off by default): per pixel,
///   `multipath_samples` cosine-weighted secondary rays from the pixel-centre surface point add
///   the phasors of camera → P2 → P1 → camera paths before phase unwrapping.
/// Colour is the exact frame's colour (the Kinect v2 colour camera is a separate sensor).
/// Systematic wiggling is not modelled.
class TofSensor final : public SensorModel {
 public:
  explicit TofSensor(const SensorParams& params = {});
  [[nodiscard]] std::string name() const override { return "tof"; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] Measurement measure(const Frame& exact, const SensorContext& context) const override;

  /// Fankhauser et al. 2015 axial σ in metres at the reference amplitude; z in m, θ in rad.
  [[nodiscard]] static double fankhauser_sigma(double z, double theta);
  /// σ in metres for a return of amplitude `amplitude` (1/m² units of ρ·cosθ/r²) at measured
  /// z-depth z, range r and incidence θ: fankhauser_sigma(z, θ) · sqrt(A_ref / amplitude).
  [[nodiscard]] double sigma(double z, double range, double theta, double amplitude) const;
  /// c / (2·gcd(f)) in metres: the largest range the frequency set resolves.
  [[nodiscard]] double unambiguous_range() const { return unambiguous_range_; }

 private:
  struct Return;  // one pixel's mixed return, see tof.cpp
  [[nodiscard]] double unwrap(const std::array<double, 3>& wrapped) const;

  double supersample_ = 4;
  double adaptive_ = 1;
  double edge_tolerance_ = 0.002;
  std::array<double, 3> freq_mhz_{16.0, 80.0, 120.0};
  bool unwrap_invalid_ = false;
  double min_depth_ = 0.5;
  double max_depth_ = 4.5;
  double reference_albedo_ = 0.5;
  double min_amplitude_ = 0.003;
  double max_amplitude_ = 3.0;
  double multipath_ = 0;            // 1 = add one-bounce indirect returns
  double multipath_samples_ = 16;   // secondary rays per pixel
  double multipath_scale_ = 1.0;    // multiplies the indirect amplitude

  int frequency_count_ = 3;                // active frequencies, sorted ascending into freq_hz_
  std::array<double, 3> freq_hz_{};
  std::array<double, 3> wrap_length_{};    // c / (2 f) per active frequency
  double unambiguous_range_ = 0.0;
};

}  // namespace synthreg
