#pragma once
// The point cloud every registration method works on. Positions are double (sub-millimetre
// accuracy targets); optional attributes are either empty or one entry per point.
#include <cstddef>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg::reg {

struct Cloud {
  std::vector<Vec3d> points;
  std::vector<Vec3d> normals;       ///< unit, oriented toward the sensor (empty = none)
  std::vector<Vec3f> colors;        ///< linear RGB in [0, 1] (empty = none)
  std::vector<Mat3d> covariances;   ///< per-point covariance in m² (empty = none): sensor or local-surface
  std::vector<float> intensities;   ///< LiDAR return intensity (empty = none)
  /// For clouds made from a depth image: the pixel index (v·width + u) each point came from,
  /// so depth refinement can write back (empty = not from an image).
  std::vector<std::size_t> pixels;

  [[nodiscard]] std::size_t size() const { return points.size(); }
  [[nodiscard]] bool empty() const { return points.empty(); }
  [[nodiscard]] bool has_normals() const { return !normals.empty(); }
  [[nodiscard]] bool has_colors() const { return !colors.empty(); }
  [[nodiscard]] bool has_covariances() const { return !covariances.empty(); }
  /// Throws synthreg::Error (naming `where`) if an attribute's size differs from the point count
  /// or a position is not finite.
  void validate(const char* where) const;
};

/// The cloud transformed by T_target_source (points, normals and covariances; colours copied).
[[nodiscard]] Cloud transformed(const Cloud& cloud, const Mat4d& T_target_source);

}  // namespace synthreg::reg
