#include "synthreg/eval/cloud_metrics.hpp"

#include <cmath>
#include <algorithm>
#include <limits>

namespace synthreg::eval {

std::vector<Vec3d> back_project(const std::vector<float>& depth, const PinholeIntrinsics& k, std::size_t stride) {
  std::vector<Vec3d> points;
  if (stride == 0) stride = 1;
  std::size_t valid = 0;
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const double z = depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
      if (!(z > 0) || !std::isfinite(z)) continue;
      if (valid++ % stride != 0) continue;
      points.push_back(z * k.ray_z1(u, v));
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

// Sums over the points of ‖D·p + d‖² , ‖D·p + d‖ and ‖D·p + d‖·w for one affine error map, in
// chunks with Eigen's packet math (SIMD). The summation order is fixed by the chunking, so the
// result does not depend on threads.
struct ErrorSums {
  double sq = 0, len = 0, scaled = 0;
};

constexpr Eigen::Index kChunk = 1024;

void accumulate(const SourcePoints& s, const Mat3d& D, const Vec3d& d, Eigen::Index begin, Eigen::Index count, ErrorSums& out,
                Eigen::Array<double, kChunk, 1>& sq) {
  using Map = Eigen::Map<const Eigen::ArrayXd>;
  const Map x(s.x.data() + begin, count), y(s.y.data() + begin, count), z(s.z.data() + begin, count), w(s.inv_radius.data() + begin, count);
  auto head = sq.head(count);
  head = (D(0, 0) * x + D(0, 1) * y + D(0, 2) * z + d.x()).square() + (D(1, 0) * x + D(1, 1) * y + D(1, 2) * z + d.y()).square() +
         (D(2, 0) * x + D(2, 1) * y + D(2, 2) * z + d.z()).square();
  out.sq += head.sum();
  head = head.sqrt();  // once: sqrt is the bottleneck of the whole evaluation
  out.len += head.sum();
  out.scaled += (head * w).sum();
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
  // T_gt·p − T_est·p = D·p + d: one affine map per estimate; every estimate shares each chunk's loads.
  std::vector<Mat3d> D;
  std::vector<Vec3d> d;
  for (const Mat4d& T : T_est) {
    D.push_back(T_gt.topLeftCorner<3, 3>() - T.topLeftCorner<3, 3>());
    d.push_back(T_gt.topRightCorner<3, 1>() - T.topRightCorner<3, 1>());
  }
  std::vector<ErrorSums> sums(T_est.size());
  Eigen::Array<double, kChunk, 1> buffer;
  const auto n = static_cast<Eigen::Index>(s.size());
  for (Eigen::Index begin = 0; begin < n; begin += kChunk) {
    const Eigen::Index count = std::min(kChunk, n - begin);
    for (std::size_t k = 0; k < T_est.size(); ++k) accumulate(s, D[k], d[k], begin, count, sums[k], buffer);
  }
  for (std::size_t k = 0; k < T_est.size(); ++k) out[k] = finish(s, sums[k]);
  return out;
}

CloudErrors cloud_errors(const SourcePoints& s, const Mat4d& T_gt, const Mat4d& T_est) {
  return cloud_errors(s, T_gt, std::vector<Mat4d>{T_est})[0];
}

}  // namespace synthreg::eval
