#include "synthreg/eval/depth_metrics.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "synthreg/error.hpp"

namespace synthreg::eval {

namespace {
bool gt_valid(double g, const DepthRange& r) { return std::isfinite(g) && g > 0 && g >= r.min_m && g <= r.max_m; }
bool pred_valid(double d) { return std::isfinite(d) && d > 0; }
}  // namespace

DepthErrors depth_errors(const std::vector<float>& pred, const std::vector<float>& gt, const DepthRange& range) {
  DepthErrors e;
  double abs_rel = 0, sq_rel = 0, sq_rel_k = 0, sq = 0, sq_log = 0, log_sum = 0, isq = 0, iabs = 0, abs = 0;
  std::size_t d1 = 0, d2 = 0, d3 = 0;
  for (std::size_t i = 0; i < gt.size() && i < pred.size(); ++i) {
    const double g = gt[i];
    if (!gt_valid(g, range)) continue;
    ++e.gt_pixels;
    const double d = pred[i];
    if (!pred_valid(d)) continue;
    ++e.pixels;
    const double diff = d - g, lg = std::log(d) - std::log(g), idiff = 1.0 / d - 1.0 / g;
    abs_rel += std::fabs(diff) / g;
    sq_rel += diff * diff / g;
    sq_rel_k += diff * diff / (g * g);
    sq += diff * diff;
    abs += std::fabs(diff);
    sq_log += lg * lg;
    log_sum += lg;
    isq += idiff * idiff;
    iabs += std::fabs(idiff);
    const double ratio = std::max(d / g, g / d);
    d1 += ratio < 1.25;
    d2 += ratio < 1.25 * 1.25;
    d3 += ratio < 1.25 * 1.25 * 1.25;
  }
  e.coverage = e.gt_pixels ? static_cast<double>(e.pixels) / static_cast<double>(e.gt_pixels) : std::numeric_limits<double>::quiet_NaN();
  if (e.pixels == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    e.abs_rel = e.sq_rel = e.sq_rel_kitti = e.rmse = e.rmse_log = e.silog = e.irmse = e.imae = e.mae = nan;
    e.delta1 = e.delta2 = e.delta3 = nan;
    return e;
  }
  const double n = static_cast<double>(e.pixels);
  e.abs_rel = abs_rel / n;
  e.sq_rel = sq_rel / n;
  e.sq_rel_kitti = sq_rel_k / n;
  e.rmse = std::sqrt(sq / n);
  e.mae = abs / n;
  e.rmse_log = std::sqrt(sq_log / n);
  const double ml = log_sum / n;
  e.silog = std::sqrt(std::max(0.0, sq_log / n - ml * ml));
  e.irmse = std::sqrt(isq / n);
  e.imae = iabs / n;
  e.delta1 = static_cast<double>(d1) / n;
  e.delta2 = static_cast<double>(d2) / n;
  e.delta3 = static_cast<double>(d3) / n;
  return e;
}

double fraction_improved(const std::vector<float>& refined, const std::vector<float>& input, const std::vector<float>& gt,
                         const DepthRange& range) {
  std::size_t both = 0, better = 0;
  for (std::size_t i = 0; i < gt.size() && i < refined.size() && i < input.size(); ++i) {
    const double g = gt[i], r = refined[i], s = input[i];
    if (!gt_valid(g, range) || !pred_valid(r) || !pred_valid(s)) continue;
    ++both;
    better += std::fabs(r - g) < std::fabs(s - g);
  }
  return both ? static_cast<double>(better) / static_cast<double>(both) : std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::uint8_t> seen_by_other_views(const PinholeIntrinsics& k, const std::vector<std::vector<float>>& exact,
                                              const std::vector<Mat4d>& T_world_camera, std::size_t view) {
  if (T_world_camera.size() != exact.size() || view >= exact.size())
    throw Error("seen_by_other_views: " + std::to_string(exact.size()) + " depth images, " + std::to_string(T_world_camera.size()) +
                " poses, view " + std::to_string(view));
  for (std::size_t w = 0; w < exact.size(); ++w)
    if (exact[w].size() != k.pixel_count())
      throw Error("seen_by_other_views: depth image " + std::to_string(w) + " has " + std::to_string(exact[w].size()) +
                  " pixels, the intrinsics " + std::to_string(k.pixel_count()));
  std::vector<std::uint8_t> seen(k.pixel_count(), 0);
  const std::vector<float>& own = exact[view];
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (std::size_t w = 0; w < exact.size(); ++w) {
    if (w == view) continue;
    const Mat4d T = rigid_inverse(T_world_camera[w]) * T_world_camera[view];
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d t = T.topRightCorner<3, 1>();
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u);
        if (seen[i] || !(own[i] > 0.f)) continue;
        seen[i] = depth_sees(k, exact[w], R * ((*rays)(u, v) * static_cast<double>(own[i])) + t);
      }
  }
  return seen;
}

}  // namespace synthreg::eval
