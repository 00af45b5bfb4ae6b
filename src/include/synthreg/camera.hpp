#pragma once
// Pinhole camera intrinsics, OpenCV convention: pixel (u, v) has its centre at integer
// coordinates, its ray in the camera frame is ((u - cx)/fx, (v - cy)/fy, 1).
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

struct PinholeIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 525.0;
  double fy = 525.0;
  double cx = 319.5;
  double cy = 239.5;

  /// Un-normalised ray direction with z = 1, so the hit distance along it is the z-depth.
  [[nodiscard]] Vec3d ray_z1(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  /// Projection of a camera-frame point (z > 0) to continuous pixel coordinates.
  [[nodiscard]] Vec2d project(const Vec3d& p) const { return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy}; }
  [[nodiscard]] std::size_t pixel_count() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
  /// Throws synthreg::Error (naming `where`) unless sizes are positive and values finite.
  void validate(const std::string& where) const;
};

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
