#pragma once
// Lens distortion in OpenCV's conventions, so that coefficients calibrated with OpenCV (or
// published in its order, as the TUM RGB-D benchmark's are) apply unchanged and a scene point
// appears where cv::projectPoints puts it. Both models act on normalised coordinates
// (x, y) = (X/Z, Y/Z) of a camera-frame point; the pixel is then u = fx x'' + cx, v = fy y'' + cy
// (camera.hpp).
//  - Brown–Conrady (OpenCV calib3d, "Camera Calibration and 3D Reconstruction"; D. C. Brown,
//    "Decentering distortion of lenses", 1966), coefficients in OpenCV's order k1, k2, p1, p2, k3:
//      r² = x² + y²,  R = 1 + k1 r² + k2 r⁴ + k3 r⁶,
//      x'' = x R + 2 p1 x y + p2 (r² + 2 x²),   y'' = y R + p1 (r² + 2 y²) + 2 p2 x y.
//  - Kannala–Brandt (OpenCV's fisheye module; J. Kannala and S. S. Brandt, "A generic camera
//    model and calibration method for conventional, wide-angle, and fish-eye lenses", IEEE
//    TPAMI 28(8), 2006), coefficients k1..k4, no skew:
//      θ = atan(r),  θ_d = θ (1 + k1 θ² + k2 θ⁴ + k3 θ⁶ + k4 θ⁸),  (x'', y'') = (θ_d / r) (x, y).
// Rendering needs the inverse (pixel → ray), which has no closed form: undistort() runs Newton's
// method to machine precision. Beyond the radius where the radial part stops increasing the
// forward map folds back (two rays would share a pixel); there both directions answer NaN.
#include <array>
#include <limits>
#include <span>
#include <string>

#include "synthreg/geometry.hpp"

namespace synthreg {

class LensDistortion {
 public:
  enum class Model { none, brown_conrady, kannala_brandt };

  /// No distortion: distort and undistort are the identity.
  LensDistortion() = default;
  /// OpenCV's distCoeffs (k1, k2, p1, p2, k3). Throws synthreg::Error naming `where` if one is not finite.
  [[nodiscard]] static LensDistortion brown_conrady(const std::array<double, 5>& k1_k2_p1_p2_k3, const std::string& where);
  /// OpenCV fisheye's D (k1, k2, k3, k4). Throws synthreg::Error naming `where` if one is not finite.
  [[nodiscard]] static LensDistortion kannala_brandt(const std::array<double, 4>& k1_k2_k3_k4, const std::string& where);
  /// By model name ("brown_conrady", "kannala_brandt"; "none" with no coefficients), as dataset.json stores it.
  [[nodiscard]] static LensDistortion from_name(const std::string& model, std::span<const double> coefficients,
                                                const std::string& where);

  [[nodiscard]] Model model() const { return model_; }
  [[nodiscard]] bool is_none() const { return model_ == Model::none; }
  /// "none", "brown_conrady" or "kannala_brandt".
  [[nodiscard]] std::string name() const;
  /// The coefficients in OpenCV's order: 5 (Brown–Conrady), 4 (Kannala–Brandt) or none.
  [[nodiscard]] std::span<const double> coefficients() const;

  /// Undistorted normalised (x, y) → distorted (x'', y''); NaN beyond max_radius().
  [[nodiscard]] Vec2d distort(const Vec2d& xy) const;
  /// The inverse of distort(): the undistorted point within max_radius() that distorts to `xy_d`
  /// (to a residual of ~1e-15), or NaN if Newton's method finds none.
  [[nodiscard]] Vec2d undistort(const Vec2d& xy_d) const;
  /// det ∂distort/∂(x, y) at the undistorted point `xy`: positive where the map is locally one-to-one.
  [[nodiscard]] double jacobian_determinant(const Vec2d& xy) const;
  /// The undistorted radius r = √(x² + y²) at which the radial part first stops increasing (the
  /// map folds there), infinity if it never does; for Kannala–Brandt at most tan(θ) for θ < 90°.
  [[nodiscard]] double max_radius() const { return max_radius_; }

  friend bool operator==(const LensDistortion& a, const LensDistortion& b) { return a.model_ == b.model_ && a.c_ == b.c_; }

 private:
  [[nodiscard]] Vec2d distort_unchecked(const Vec2d& xy) const;
  [[nodiscard]] Vec2d undistort_brown_conrady(const Vec2d& xy_d) const;
  [[nodiscard]] Vec2d undistort_kannala_brandt(const Vec2d& xy_d) const;

  Model model_ = Model::none;
  std::array<double, 5> c_{};  ///< Brown–Conrady: k1 k2 p1 p2 k3; Kannala–Brandt: k1 k2 k3 k4 0
  double max_radius_ = std::numeric_limits<double>::infinity();
};

}  // namespace synthreg
