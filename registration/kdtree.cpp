// KdTree: nanoflann's KDTreeSingleIndexAdaptor over the caller's vector<Vec3d>, kept in place
// (nanoflann pattern: the data stays where it is, an adaptor exposes it). All distances are
// squared Euclidean.
//
// Ties: nanoflann 1.4 keeps a leaf point only if it is strictly closer than the current worst
// result, and prunes a node when its incrementally summed (rounded) box distance exceeds the
// worst, so equal-distance points would be kept in tree order or lost to rounding. Our result
// sets report a search bound slightly above the true worst (relative 1e-9, far above the few
// ulps of rounding in nanoflann's sums) and order by (distance, index), so among equal
// distances the lower index always wins, independent of tree layout.
#include "synthreg/registration/kdtree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <nanoflann.hpp>

namespace synthreg::reg {

namespace {

struct PointsAdaptor {
  const std::vector<Vec3d>* points;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return points->size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return (*points)[i][static_cast<Eigen::Index>(dim)];
  }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointsAdaptor>, PointsAdaptor,
                                                 3, std::size_t>;

/// A bound a little above `d` so that no point at exactly distance `d` is pruned by rounding:
/// max(nextafter(d), d·(1 + 1e-9)). For a normal d the scaled value is the larger (1e-9 is far
/// above one ulp), so libm's nextafter, a call on nanoflann's innermost path, is only needed for
/// 0, subnormals, infinity and NaN.
double search_bound(double d) {
  const double scaled = d * (1.0 + 1e-9);
  return scaled > d ? scaled : std::nextafter(d, std::numeric_limits<double>::infinity());
}

/// (distance, index)-ordered bounded result set; `indices` and `dists` hold `capacity` entries.
class TieKnnResult {
 public:
  TieKnnResult(std::size_t capacity, std::size_t* indices, double* dists)
      : capacity_(capacity), indices_(indices), dists_(dists) {}
  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] bool full() const { return count_ == capacity_; }
  bool addPoint(double dist, std::size_t index) {
    if (full() && !less(dist, index, dists_[capacity_ - 1], indices_[capacity_ - 1])) return true;
    std::size_t i = count_ < capacity_ ? count_ : capacity_ - 1;
    while (i > 0 && less(dist, index, dists_[i - 1], indices_[i - 1])) {
      dists_[i] = dists_[i - 1];
      indices_[i] = indices_[i - 1];
      --i;
    }
    dists_[i] = dist;
    indices_[i] = index;
    if (count_ < capacity_) ++count_;
    if (full()) bound_ = search_bound(dists_[capacity_ - 1]);  // nanoflann asks for it at every node and leaf
    return true;
  }
  [[nodiscard]] double worstDist() const { return bound_; }

 private:
  static bool less(double d0, std::size_t i0, double d1, std::size_t i1) { return d0 < d1 || (d0 == d1 && i0 < i1); }
  std::size_t capacity_;
  std::size_t* indices_;
  double* dists_;
  std::size_t count_ = 0;
  double bound_ = std::numeric_limits<double>::max();  ///< search_bound of the worst kept, once full
};

/// Every point with squared distance <= radius (inclusive, unlike nanoflann's strict `<`).
class InclusiveRadiusResult {
 public:
  InclusiveRadiusResult(double squared_radius, std::vector<std::pair<std::size_t, double>>& out)
      : squared_radius_(squared_radius),
        search_bound_(search_bound(squared_radius)),
        out_(out) {}
  [[nodiscard]] std::size_t size() const { return out_.size(); }
  [[nodiscard]] bool full() const { return true; }
  bool addPoint(double dist, std::size_t index) {
    if (dist <= squared_radius_) out_.emplace_back(index, dist);
    return true;
  }
  [[nodiscard]] double worstDist() const { return search_bound_; }

 private:
  double squared_radius_;
  double search_bound_;
  std::vector<std::pair<std::size_t, double>>& out_;
};

}  // namespace

struct KdTree::Impl {
  PointsAdaptor adaptor;
  Tree tree;
  Impl(const std::vector<Vec3d>& points, int leaf_size)
      : adaptor{&points},
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(std::max(1, leaf_size)))) {
    if (!points.empty()) tree.buildIndex();
  }
};

KdTree::KdTree(const std::vector<Vec3d>& points, int leaf_size) : impl_(std::make_unique<Impl>(points, leaf_size)) {}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return impl_ ? impl_->adaptor.points->size() : 0; }

bool KdTree::nearest(const Vec3d& query, std::size_t& index, double& squared_distance) const {
  if (size() == 0) return false;
  std::size_t i = 0;
  double d = 0.0;
  TieKnnResult result(1, &i, &d);
  impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (result.size() == 0) return false;
  index = i;
  squared_distance = d;
  return true;
}

std::size_t KdTree::knn(const Vec3d& query, std::size_t k, std::size_t* indices, double* squared_distances) const {
  if (size() == 0 || k == 0) return 0;
  TieKnnResult result(k, indices, squared_distances);
  impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.size();
}

void KdTree::radius(const Vec3d& query, double squared_radius, std::vector<std::size_t>& indices,
                    std::vector<double>& squared_distances) const {
  indices.clear();
  squared_distances.clear();
  if (size() == 0 || !(squared_radius >= 0.0)) return;
  thread_local std::vector<std::pair<std::size_t, double>> found;
  found.clear();
  InclusiveRadiusResult result(squared_radius, found);
  impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) {
    return a.second < b.second || (a.second == b.second && a.first < b.first);
  });
  indices.reserve(found.size());
  squared_distances.reserve(found.size());
  for (const auto& [i, d] : found) {
    indices.push_back(i);
    squared_distances.push_back(d);
  }
}

}  // namespace synthreg::reg
