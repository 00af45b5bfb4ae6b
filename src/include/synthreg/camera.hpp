#pragma once
// Camera intrinsics, OpenCV convention: the pinhole camera matrix K = [fx 0 cx; 0 fy cy; 0 0 1]
// and OpenCV's lens distortion (lens_distortion.hpp). Pixel (u, v) has its centre at integer
// coordinates; without distortion its ray in the camera frame is ((u - cx)/fx, (v - cy)/fy, 1),
// with it the undistorted normalised point of ((u - cx)/fx, (v - cy)/fy). Every consumer of
// intrinsics (the ray caster, sensor models, clouds, overlap, registration, evaluation) goes
// through ray_z1 and project, so a distorted camera stays exact everywhere.
#include <memory>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/lens_distortion.hpp"

namespace synthreg {

struct PinholeIntrinsics {
  PinholeIntrinsics() = default;
  PinholeIntrinsics(int width_, int height_, double fx_, double fy_, double cx_, double cy_, LensDistortion distortion_ = {})
      : width(width_), height(height_), fx(fx_), fy(fy_), cx(cx_), cy(cy_), distortion(distortion_) {}

  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;
  LensDistortion distortion;  ///< none by default: a pinhole

  /// Un-normalised ray direction with z = 1, so the hit distance along it is the z-depth. With
  /// distortion the ray through the exact inverse of the lens model (NaN where it has none).
  [[nodiscard]] Vec3d ray_z1(double u, double v) const {
    if (distortion.is_none()) return {(u - cx) / fx, (v - cy) / fy, 1.0};
    const Vec2d xy = distortion.undistort({(u - cx) / fx, (v - cy) / fy});
    return {xy.x(), xy.y(), 1.0};
  }
  /// Projection of a camera-frame point (z > 0) to continuous pixel coordinates, through the
  /// lens model (cv::projectPoints); NaN for a point beyond the radius where the model folds.
  [[nodiscard]] Vec2d project(const Vec3d& p) const {
    if (distortion.is_none()) return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
    const Vec2d xy = distortion.distort({p.x() / p.z(), p.y() / p.z()});
    return {fx * xy.x() + cx, fy * xy.y() + cy};
  }
  [[nodiscard]] std::size_t pixel_count() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  friend bool operator==(const PinholeIntrinsics& a, const PinholeIntrinsics& b) {
    return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy && a.cx == b.cx && a.cy == b.cy &&
           a.distortion == b.distortion;
  }
  /// Throws synthreg::Error (naming `where`) unless sizes are positive and values finite, and,
  /// with distortion, unless every pixel has a ray: the lens model inverts on the image border,
  /// within the radius where it folds, with a positive Jacobian (the map does not fold inside).
  void validate(const std::string& where) const;
};

/// Every pixel's ray_z1 of one camera, computed once: through a lens model each ray is a Newton
/// solve (~0.2 µs), which the hot loops (rendering, overlap, clouds) would otherwise repeat per
/// pixel and per pair. For a pinhole it computes nothing and answers k.ray_z1(u, v) itself, so
/// results are bit-identical either way.
class PixelRays {
 public:
  explicit PixelRays(const PinholeIntrinsics& k);
  /// k.ray_z1(u, v) for a pixel of the image (0 <= u < width, 0 <= v < height).
  [[nodiscard]] Vec3d operator()(int u, int v) const {
    if (xy_.empty()) return k_.ray_z1(u, v);
    const Vec2d& xy = xy_[static_cast<std::size_t>(v) * static_cast<std::size_t>(k_.width) + static_cast<std::size_t>(u)];
    return {xy.x(), xy.y(), 1.0};
  }
  [[nodiscard]] const PinholeIntrinsics& intrinsics() const { return k_; }

 private:
  PinholeIntrinsics k_;
  std::vector<Vec2d> xy_;  ///< empty for a pinhole
};

/// The PixelRays of `k`, shared: the last few cameras' tables are kept, so a caller may ask once
/// per image or per pair. Thread-safe.
[[nodiscard]] std::shared_ptr<const PixelRays> pixel_rays(const PinholeIntrinsics& k);

/// Whether a view with z-depth image `depth` (raster order, 0 = no surface) sees the point `p`
/// given in its camera frame: p lies in front of the camera, projects (rounded to the nearest
/// pixel) inside the image onto a valid pixel, and that pixel's depth agrees with p's within
/// max(1 cm, 1 % of p's depth) — a point hidden behind a nearer surface is not seen.
/// `depth` must hold k.pixel_count() values.
[[nodiscard]] bool depth_sees(const PinholeIntrinsics& k, const std::vector<float>& depth, const Vec3d& p);

/// A named intrinsics preset for a common RGB-D camera.
struct CameraPreset {
  std::string name;
  std::string description;
  PinholeIntrinsics intrinsics;
};

[[nodiscard]] const std::vector<CameraPreset>& camera_presets();
/// Looks a preset up by name; throws synthreg::Error listing the known names.
[[nodiscard]] PinholeIntrinsics camera_preset(const std::string& name);

}  // namespace synthreg
