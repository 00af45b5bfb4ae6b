#include "synthreg/eval/recon_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include <nanoflann.hpp>
#include <tbb/parallel_for.h>

#include "synthreg/error.hpp"
#include "synthreg/eval/statistics.hpp"

namespace synthreg::eval {

namespace {

struct PointsAdaptor {
  const std::vector<Vec3d>* points;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return points->size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*points)[i][static_cast<Eigen::Index>(dim)]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>, PointsAdaptor, 3, std::size_t>;

double mean_of(const std::vector<double>& v, bool squared) {
  double s = 0;
  for (double x : v) s += squared ? x * x : x;
  return s / static_cast<double>(v.size());
}

double fraction_below(const std::vector<double>& v, double tau) {
  std::size_t n = 0;
  for (double x : v) n += x < tau;
  return static_cast<double>(n) / static_cast<double>(v.size());
}

}  // namespace

std::vector<Vec3d> voxel_downsample_mean(const std::vector<Vec3d>& points, double voxel) {
  if (points.empty() || !(voxel > 0)) return points;
  Vec3d lo = points[0];
  for (const Vec3d& p : points) lo = lo.cwiseMin(p);
  const Vec3d origin = lo - Vec3d::Constant(0.5 * voxel);
  struct Cell {
    Vec3d sum = Vec3d::Zero();
    std::size_t n = 0;
  };
  std::map<std::tuple<long long, long long, long long>, Cell> cells;
  for (const Vec3d& p : points) {
    const Vec3d r = (p - origin) / voxel;
    Cell& c = cells[{static_cast<long long>(std::floor(r.x())), static_cast<long long>(std::floor(r.y())), static_cast<long long>(std::floor(r.z()))}];
    c.sum += p;
    ++c.n;
  }
  std::vector<Vec3d> out;
  out.reserve(cells.size());
  for (const auto& [key, c] : cells) out.push_back(c.sum / static_cast<double>(c.n));
  return out;
}

std::vector<double> nearest_distances(const std::vector<Vec3d>& query, const std::vector<Vec3d>& reference) {
  if (reference.empty()) throw Error("nearest_distances: the reference cloud is empty");
  const PointsAdaptor adaptor{&reference};
  Tree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  std::vector<double> d(query.size());
  tbb::parallel_for(std::size_t{0}, query.size(), [&](std::size_t i) {
    std::size_t index = 0;
    double d2 = 0;
    nanoflann::KNNResultSet<double, std::size_t> result(1);
    result.init(&index, &d2);
    tree.findNeighbors(result, query[i].data(), nanoflann::SearchParams());
    d[i] = std::sqrt(d2);
  });
  return d;
}

ReconErrors recon_errors(const std::vector<Vec3d>& recon, const std::vector<Vec3d>& truth, const ReconOptions& options) {
  if (recon.empty()) throw Error("reconstruction: the fused cloud has no points");
  if (truth.empty()) throw Error("reconstruction: the exact surface has no points (no valid exact depth)");
  if (!(options.tau_m > 0)) throw Error("reconstruction: tau must be > 0");
  ReconErrors e;
  e.tau_m = options.tau_m;
  e.voxel_m = options.voxel_m < 0 ? 0.5 * options.tau_m : options.voxel_m;
  const std::vector<Vec3d> r = voxel_downsample_mean(recon, e.voxel_m);
  const std::vector<Vec3d> g = voxel_downsample_mean(truth, e.voxel_m);
  e.points_recon = r.size(), e.points_gt = g.size();
  const std::vector<double> rg = nearest_distances(r, g), gr = nearest_distances(g, r);
  e.accuracy_mean_m = mean_of(rg, false);
  e.accuracy_median_m = quantile(rg, 0.5);
  e.completeness_mean_m = mean_of(gr, false);
  e.completeness_median_m = quantile(gr, 0.5);
  e.chamfer_l1_m = 0.5 * (e.accuracy_mean_m + e.completeness_mean_m);
  e.chamfer_l2_m2 = mean_of(rg, true) + mean_of(gr, true);
  e.precision = fraction_below(rg, options.tau_m);
  e.recall = fraction_below(gr, options.tau_m);
  e.fscore = e.precision + e.recall > 0 ? 2 * e.precision * e.recall / (e.precision + e.recall) : 0.0;
  for (int k = 1; k <= 40; ++k) {
    const double t = options.tau_m * k / 20.0;
    e.curve_tau_m.push_back(t);
    e.curve_precision.push_back(fraction_below(rg, t));
    e.curve_recall.push_back(fraction_below(gr, t));
  }
  return e;
}

}  // namespace synthreg::eval
