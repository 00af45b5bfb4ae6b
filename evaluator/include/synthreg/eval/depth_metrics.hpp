#pragma once
// Per-frame depth errors (docs/evaluation.md "Depth refinement"), monodepth2 / KITTI
// conventions. Depth in metres, 0 or non-finite = no measurement.
#include <cstdint>
#include <vector>

#include "synthreg/camera.hpp"

namespace synthreg::eval {

struct DepthRange {
  double min_m = 0.1;
  double max_m = 100.0;
};

struct DepthErrors {
  std::size_t pixels = 0;      ///< |M|: valid gt in range ∧ finite prediction > 0
  std::size_t gt_pixels = 0;   ///< valid gt in range
  double coverage = 0;         ///< |M| / gt_pixels
  double abs_rel = 0;          ///< mean |d − g| / g
  double sq_rel = 0;           ///< mean (d − g)² / g   (Eigen et al. / monodepth2)
  double sq_rel_kitti = 0;     ///< mean (d − g)² / g²  (KITTI devkit "squared relative")
  double rmse = 0, rmse_log = 0;
  double silog = 0;            ///< sqrt(mean δ² − (mean δ)²), δ = ln d − ln g (not ×100)
  double irmse = 0, imae = 0;  ///< on inverse depth, 1/m
  double mae = 0;
  double delta1 = 0, delta2 = 0, delta3 = 0;  ///< fraction with max(d/g, g/d) < 1.25^k (strict)
};

/// Errors of `pred` against `gt` (same size). All NaN except the counts when |M| = 0.
[[nodiscard]] DepthErrors depth_errors(const std::vector<float>& pred, const std::vector<float>& gt, const DepthRange& range);

/// The pixels of view `view` that another view also sees: exact depth > 0 and, back-projected
/// and moved into some other view w, `depth_sees(k, exact[w], ·)` (synthreg/camera.hpp — the
/// test of the generator's view-pair overlap). `exact` and `T_world_camera` hold every view's
/// exact z-depth and pose. 1 = seen, raster order.
[[nodiscard]] std::vector<std::uint8_t> seen_by_other_views(const PinholeIntrinsics& k, const std::vector<std::vector<float>>& exact,
                                                            const std::vector<Mat4d>& T_world_camera, std::size_t view);

/// Fraction of the pixels valid in both that `refined` brings closer to `gt` than `input` (strictly).
[[nodiscard]] double fraction_improved(const std::vector<float>& refined, const std::vector<float>& input,
                                       const std::vector<float>& gt, const DepthRange& range);

}  // namespace synthreg::eval
