#pragma once
// The colour camera (docs/sensors/color_camera.md): what a real RGB-D colour stream does to the
// renderer's exact linear colour. `ideal` passes it through (the colour of every dataset before
// this model); `cmos` is the photometric chain of a consumer CMOS colour camera in the terms of
// EMVA 1288 (European Machine Vision Association, "Standard for characterization of image
// sensors and cameras", release 4.0, 2021):
//   scene radiance L = radiance_scale · colour (W m⁻² sr⁻¹ per channel band)
//   → photons per pixel μ_p = L · π / (4 N²) · V(u, v) · A · t · λ / (h c)   (camera equation, on-axis
//     irradiance of a distant object; V the vignetting, A the pixel area, t the exposure time)
//   → charge: min(Poisson(η μ_p) + μ_d, full well) electrons (μ_d a fixed dark offset)
//   → readout: + σ_d · N(0, 1) electrons (σ_d all temporal dark noise, EMVA's σ_d)
//   → DN: round(K · signal + black level) clipped to the ADC's range (K = system gain × analog gain)
//   → white balance (true gains times a per-view auto-white-balance error) → optional Bayer RGGB
//     mosaic and bilinear demosaic → display-linear colour in [0, 1] → optional JPEG → sRGB.
// Exposure is fixed or chosen per view by auto exposure (the noiseless mean green DN above dark
// reaches `ae_target` of the ADC range); the per-view exposure, gain and white-balance gains are
// returned for dataset.json. Every draw is keyed by (seed, view, pixel): output is independent of
// the thread count.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/geometry.hpp"
#include "synthreg/params.hpp"

namespace synthreg {

/// What the camera chose for one view (dataset.json `views[i].color_camera`).
struct ColorExposure {
  double exposure_s = 0.0;
  double analog_gain = 1.0;
  std::array<double, 3> wb_gains{1.0, 1.0, 1.0};       ///< applied: the true gains times the AWB error
  std::array<double, 3> wb_gains_true{1.0, 1.0, 1.0};  ///< those that make a white surface grey
  double mean_green_dn = 0.0;                          ///< noiseless mean green DN above dark (what AE meters)
};

/// One view through the camera.
struct ColorImage {
  std::vector<Vec3f> color;        ///< display-linear colour in [0, 1], what rgb/ encodes as sRGB
  std::vector<std::uint16_t> raw;  ///< DN before white balance: 1 per pixel (Bayer RGGB) or 3 (no mosaic)
  int raw_channels = 0;            ///< 0 for the ideal camera (no raw)
  ColorExposure exposure;
};

class ColorCamera {
 public:
  /// `ideal` or `cmos` with `key=value` overrides of its defaults; throws synthreg::Error naming
  /// an unknown model, an unknown key or a value out of its range.
  ColorCamera(const std::string& model, const KeyValues& params);

  [[nodiscard]] const std::string& name() const { return model_; }
  [[nodiscard]] bool is_ideal() const { return model_ == "ideal"; }
  /// Every parameter with its value, for dataset.json.
  [[nodiscard]] nlohmann::json parameters() const;
  /// The camera's image of the exact linear colour `radiance` (raster order, k's size) for view `view`.
  [[nodiscard]] ColorImage capture(const std::vector<Vec3f>& radiance, const PinholeIntrinsics& k, std::uint64_t seed,
                                   std::uint32_t view) const;

  /// Expected photo-electrons per second per unit of colour of channel c (0 R, 1 G, 2 B) on the
  /// optical axis without vignetting: η_c · radiance_scale · π / (4 N²) · A · λ_c / (h c).
  [[nodiscard]] double electrons_per_second(int channel) const;
  /// The vignetting factor of pixel (u, v) of the camera `rays` belong to: cos⁴ of its ray's angle
  /// to the optical axis (if enabled) times 1 + k1 ρ² + k2 ρ⁴, ρ the distance to the principal
  /// point over half the diagonal.
  [[nodiscard]] double vignetting(const PixelRays& rays, int u, int v) const;
  /// The DN of a pixel holding the full well at analog gain `gain` (ADC clipping included).
  [[nodiscard]] double full_well_dn(double gain) const;
  /// The dark level in DN: K · gain · μ_d + black level.
  [[nodiscard]] double dark_dn(double gain) const { return k_dn_per_e_ * gain * dark_e_ + black_level_dn_; }
  [[nodiscard]] double max_dn() const { return static_cast<double>((1 << static_cast<int>(adc_bits_)) - 1); }
  /// K at gain 1, DN per electron.
  [[nodiscard]] double system_gain() const { return k_dn_per_e_; }
  [[nodiscard]] double read_noise_e() const { return read_noise_e_; }

 private:
  [[nodiscard]] ColorExposure choose_exposure(const std::vector<double>& green_rate) const;
  [[nodiscard]] double mean_green_dn(const std::vector<double>& green_rate, double t, double gain) const;

  std::string model_;
  double radiance_scale_ = 0.05;  // W m⁻² sr⁻¹ per unit of linear colour, each channel's band
  double f_number_ = 2.0;
  double pixel_pitch_um_ = 3.0;
  std::array<double, 3> wavelength_nm_{600.0, 540.0, 460.0};
  std::array<double, 3> qe_{0.40, 0.55, 0.45};
  double full_well_e_ = 6000.0;
  double dark_e_ = 10.0;
  double read_noise_e_ = 4.0;
  double k_dn_per_e_ = 0.17;
  double adc_bits_ = 10.0;
  double black_level_dn_ = 32.0;
  double auto_exposure_ = 1.0;
  double exposure_s_ = 1.0 / 30.0;
  double min_exposure_s_ = 1e-5;
  double max_exposure_s_ = 1.0 / 30.0;
  double analog_gain_ = 1.0;
  double max_gain_ = 8.0;
  double ae_target_ = 0.18;
  double vignetting_cos4_ = 1.0;
  double vignetting_k1_ = 0.0;
  double vignetting_k2_ = 0.0;
  double awb_ = 1.0;
  double awb_error_ = 0.03;
  double bayer_ = 1.0;
  double jpeg_ = 0.0;
  double jpeg_quality_ = 90.0;
};

}  // namespace synthreg
