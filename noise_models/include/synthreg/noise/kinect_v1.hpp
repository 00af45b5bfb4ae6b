#pragma once
#include "synthreg/noise/sensor_model.hpp"

namespace synthreg {

/// Kinect v1 (PrimeSense structured light). The rendered camera is the IR camera; the
/// projector sits `baseline` metres along the camera's +x axis. Per pixel, in this order
/// (docs/sensors/kinect_v1.md gives the sources):
///  1. invalid unless the exact surface is seen by the projector (occlusion ray), is not
///     darker than `min_albedo` (luminance of the linear albedo) and its incidence angle θ
///     is at most `max_incidence_deg`;
///  2. lateral noise (Nguyen et al. 2012): the exact depth image is sampled at the pixel
///     jittered by σ_L(θ) px, bilinearly in inverse depth, nearest across discontinuities;
///  3. axial noise (Nguyen et al. 2012): z += σ_z(z, θ)·N(0, 1);
///  4. disparity quantisation (Khoshelham & Oude Elberink 2012): d = fx·b/z rounded to
///     1/`subpixel` px, z = fx·b/d;
///  5. invalid outside [min_depth, max_depth].
/// Colour comes from a colour camera `rgb_offset_x` metres along +x, registered to the depth
/// pixels by reprojection (or from the IR centre with color_from_ir=1).
class KinectV1Sensor final : public SensorModel {
 public:
  explicit KinectV1Sensor(const SensorParams& params = {});
  [[nodiscard]] std::string name() const override { return "kinect_v1"; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] Measurement measure(const Frame& exact, const SensorContext& context) const override;

  /// Nguyen et al. 2012 axial σ in metres; z in metres, θ in radians (θ < π/2).
  [[nodiscard]] static double sigma_axial(double z, double theta);
  /// Nguyen et al. 2012 lateral σ in pixels; θ in radians (θ < π/2).
  [[nodiscard]] static double sigma_lateral_px(double theta);

  [[nodiscard]] double baseline() const { return baseline_; }
  [[nodiscard]] double subpixel() const { return subpixel_; }

 private:
  double baseline_ = 0.075;          ///< projector offset along camera +x, metres
  double min_depth_ = 0.5;           ///< metres
  double max_depth_ = 4.5;           ///< metres
  double max_incidence_deg_ = 75.0;  ///< grazing limit
  double min_albedo_ = 0.02;         ///< linear luminance below which the dot pattern is lost
  double subpixel_ = 8.0;            ///< disparity steps per pixel
  double lateral_scale_ = 1.0;       ///< multiplies σ_L (0 = no lateral noise)
  double axial_scale_ = 1.0;         ///< multiplies σ_z (0 = no axial noise)
  double edge_threshold_ = 0.05;     ///< relative depth jump that stops bilinear lateral sampling
  double shadow_epsilon_ = 1e-4;     ///< occlusion ray stops at t = 1 - epsilon (relative)
  double rgb_offset_x_ = 0.025;      ///< colour camera offset along IR camera +x, metres
  double color_from_ir_ = 0.0;       ///< 1 = exact colour from the IR centre
};

}  // namespace synthreg
