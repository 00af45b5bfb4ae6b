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
