#include "synthreg/eval/cloud_metrics.hpp"

#include <cmath>

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>

namespace synthreg::eval {

std::vector<Vec3d> back_project(const std::vector<float>& depth, const PinholeIntrinsics& k, std::size_t stride) {
  std::vector<Vec3d> points;
  if (stride == 0) stride = 1;
  std::size_t valid = 0;
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const double z = depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
      if (!(z > 0) || !std::isfinite(z)) continue;
      if (valid++ % stride != 0) continue;
      points.push_back(z * (*rays)(u, v));
    }
  return points;
}

SourcePoints make_source_points(const std::vector<Vec3d>& points, double epsilon_rel) {
  SourcePoints s;
  const std::size_t n = points.size();
  s.x.resize(n), s.y.resize(n), s.z.resize(n), s.inv_radius.resize(n);
  if (n == 0) return s;
  // Centroid after shifting by the first point, so large coordinates keep their precision.
  Vec3d sum = Vec3d::Zero();
  Aabb box;
  for (const Vec3d& p : points) {
    sum += p - points[0];
    box.extend(p);
  }
  s.centroid = points[0] + sum / static_cast<double>(n);
  const double epsilon = epsilon_rel * box.extent().norm();
  for (std::size_t i = 0; i < n; ++i) {
    s.x[i] = points[i].x(), s.y[i] = points[i].y(), s.z[i] = points[i].z();
    const double r = (points[i] - s.centroid).norm();
    if (r < epsilon || !(r > 0)) {
      s.inv_radius[i] = 0;
      ++s.fontana_excluded;
    } else {
      s.inv_radius[i] = 1.0 / r;
      ++s.fontana_used;
    }
  }
  return s;
}

namespace {

// Sums over the points of ‖D·p + d‖², ‖D·p + d‖ and ‖D·p + d‖·w for one affine error map.
// Eight fixed lanes: point i always adds into lane i mod 8 and the lanes are combined in one
// order, so the sums do not depend on threads or on the vector width the compiler picked. The
// avx2 clone (no FMA: the same roundings as the default one) runs where the CPU has it; the
// lane loop is written for the auto-vectoriser (sqrt needs -fno-math-errno, CMakeLists.txt).
struct ErrorSums {
  double sq = 0, len = 0, scaled = 0;
};

constexpr std::size_t kLanes = 8;

__attribute__((target_clones("avx2", "default"))) ErrorSums accumulate(const SourcePoints& s, const Mat3d& D, const Vec3d& d) {
  const double* x = s.x.data();
  const double* y = s.y.data();
  const double* z = s.z.data();
  const double* w = s.inv_radius.data();
  const double a0 = D(0, 0), a1 = D(0, 1), a2 = D(0, 2), b0 = D(1, 0), b1 = D(1, 1), b2 = D(1, 2), c0 = D(2, 0), c1 = D(2, 1),
               c2 = D(2, 2), d0 = d.x(), d1 = d.y(), d2 = d.z();
  double sq[kLanes] = {}, len[kLanes] = {}, scaled[kLanes] = {};
  const std::size_t n = s.size();
  std::size_t i = 0;
  for (; i + kLanes <= n; i += kLanes)
    for (std::size_t k = 0; k < kLanes; ++k) {
      const double ex = a0 * x[i + k] + a1 * y[i + k] + a2 * z[i + k] + d0;
      const double ey = b0 * x[i + k] + b1 * y[i + k] + b2 * z[i + k] + d1;
      const double ez = c0 * x[i + k] + c1 * y[i + k] + c2 * z[i + k] + d2;
      const double e2 = ex * ex + ey * ey + ez * ez;
      const double e = std::sqrt(e2);
      sq[k] += e2;
      len[k] += e;
      scaled[k] += e * w[i + k];
    }
  for (std::size_t k = 0; i < n; ++i, ++k) {
    const double ex = a0 * x[i] + a1 * y[i] + a2 * z[i] + d0;
    const double ey = b0 * x[i] + b1 * y[i] + b2 * z[i] + d1;
    const double ez = c0 * x[i] + c1 * y[i] + c2 * z[i] + d2;
    const double e2 = ex * ex + ey * ey + ez * ez;
    const double e = std::sqrt(e2);
    sq[k] += e2;
    len[k] += e;
    scaled[k] += e * w[i];
  }
  ErrorSums out;
  for (std::size_t k = 0; k < kLanes; ++k) out.sq += sq[k], out.len += len[k], out.scaled += scaled[k];
  return out;
}

CloudErrors finish(const SourcePoints& s, const ErrorSums& e) {
  const double n = static_cast<double>(s.size());
  CloudErrors c;
  c.rmse_m = std::sqrt(e.sq / n);
  c.mae_m = e.len / n;
  c.fontana_err = s.fontana_used ? e.scaled / static_cast<double>(s.fontana_used) : std::numeric_limits<double>::quiet_NaN();
  return c;
}

}  // namespace

std::vector<CloudErrors> cloud_errors(const SourcePoints& s, const Mat4d& T_gt, const std::vector<Mat4d>& T_est) {
  std::vector<CloudErrors> out(T_est.size());
  if (s.size() == 0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (CloudErrors& e : out) e.rmse_m = e.mae_m = e.fontana_err = nan;
    return out;
  }
  // T_gt·p − T_est·p = D·p + d: one affine map per estimate.
  std::vector<Mat3d> D;
  std::vector<Vec3d> d;
  for (const Mat4d& T : T_est) {
    D.push_back(T_gt.topLeftCorner<3, 3>() - T.topLeftCorner<3, 3>());
    d.push_back(T_gt.topRightCorner<3, 1>() - T.topRightCorner<3, 1>());
  }
  for (std::size_t k = 0; k < T_est.size(); ++k) out[k] = finish(s, accumulate(s, D[k], d[k]));
  return out;
}

CloudErrors cloud_errors(const SourcePoints& s, const Mat4d& T_gt, const Mat4d& T_est) {
  return cloud_errors(s, T_gt, std::vector<Mat4d>{T_est})[0];
}

double threedmatch_p(const SourcePoints& s, const Mat4d& T_delta, std::size_t max_points) {
  const std::size_t n = s.size();
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t stride = max_points > 0 ? std::max<std::size_t>(1, (n + max_points - 1) / max_points) : 1;
  Eigen::Quaterniond q(Mat3d(T_delta.topLeftCorner<3, 3>()));
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Vec3d t = T_delta.topRightCorner<3, 1>(), r = q.vec();
  // erᵀ·Σ·er / N with Σ = Σ G_iᵀG_i equals the mean of ‖G_i·er‖² = ‖t + r × p_i‖².
  double sum = 0;
  std::size_t used = 0;
  for (std::size_t i = 0; i < n; i += stride, ++used) sum += (t + r.cross(Vec3d(s.x[i], s.y[i], s.z[i]))).squaredNorm();
  return sum / static_cast<double>(used);
}

}  // namespace synthreg::eval
