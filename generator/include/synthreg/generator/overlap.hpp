#pragma once
#include <vector>

#include "synthreg/camera.hpp"

namespace synthreg {

/// Fraction of the source view's valid pixels that the target view sees, from exact z-depth:
/// each source pixel is back-projected, moved into the target camera and projected; it counts
/// when it lands inside the target image on a valid pixel whose depth agrees within
/// max(1 cm, 1 % of the depth) — a point hidden behind a nearer surface does not count.
/// Depth buffers are raster order, 0 = no surface. Returns 0 for a source with no valid pixel.
[[nodiscard]] double view_overlap(const PinholeIntrinsics& intrinsics, const std::vector<float>& source_depth,
                                  const Mat4d& T_world_source, const std::vector<float>& target_depth,
                                  const Mat4d& T_world_target);

}  // namespace synthreg

#include <memory>

#include "synthreg/geometry.hpp"

namespace synthreg {

/// The exact points of one scan in the world frame, indexed for scan_overlap (a nanoflann
/// KD-tree over the points, kept where they are). `origin` is the station; `angular_spacing`
/// the scanner's coarser beam spacing in radians (ScanModel::angular_spacing).
class ScanOverlapTarget {
 public:
  ScanOverlapTarget(const std::vector<Vec3f>& world_points, const Vec3d& origin, double angular_spacing);
  ~ScanOverlapTarget();
  ScanOverlapTarget(ScanOverlapTarget&&) noexcept;
  ScanOverlapTarget& operator=(ScanOverlapTarget&&) noexcept;
  /// Whether some target point lies within max(1 cm, 3 · angular_spacing · |p − origin|) of p:
  /// 3 × the local point spacing the target scanner has at p's distance.
  [[nodiscard]] bool covers(const Vec3d& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Overlap of two scans: the fraction of the source's exact world points covered by the target
/// (ScanOverlapTarget::covers). At most `max_samples` source points are tested, every k-th in
/// scan order (deterministic). Returns 0 for an empty source.
[[nodiscard]] double scan_overlap(const std::vector<Vec3f>& source_world, const ScanOverlapTarget& target,
                                  std::size_t max_samples = 20000);

}  // namespace synthreg
