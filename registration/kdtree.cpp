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
//
// Layout: after nanoflann builds its index permutation, the tree keeps its own copy of the points
// in leaf order and points the permutation at that copy (identity), so a leaf scan reads
// contiguous memory instead of gathering from the caller's order; the result sets map leaf slots
// back to the caller's indices (`original`) before ordering ties. The distances nanoflann computes
// are those of the same coordinates, so every result is the same as without the copy.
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
/// `original` maps the tree's leaf slots to the caller's indices. With `max_squared_distance` the
/// search starts with its search_bound, so only points within it (up to that bound's relative
/// 1e-9) are reported: nanoflann adds a leaf point only below worstDist().
class TieKnnResult {
 public:
  TieKnnResult(std::size_t capacity, std::size_t* indices, double* dists, const std::size_t* original,
               double max_squared_distance = std::numeric_limits<double>::max())
      : capacity_(capacity),
        indices_(indices),
        dists_(dists),
        original_(original),
        bound_(max_squared_distance == std::numeric_limits<double>::max() ? max_squared_distance
                                                                          : search_bound(max_squared_distance)) {}
  [[nodiscard]] std::size_t size() const { return count_; }
  [[nodiscard]] bool full() const { return count_ == capacity_; }
  bool addPoint(double dist, std::size_t slot) {
    const std::size_t index = original_[slot];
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
  const std::size_t* original_;
  std::size_t count_ = 0;
  double bound_;  ///< search_bound of the worst kept once full, before that of the maximum distance
};

/// Every point with squared distance <= radius (inclusive, unlike nanoflann's strict `<`).
class InclusiveRadiusResult {
 public:
  InclusiveRadiusResult(double squared_radius, std::vector<std::pair<std::size_t, double>>& out,
                        const std::size_t* original)
      : squared_radius_(squared_radius),
        search_bound_(search_bound(squared_radius)),
        out_(out),
        original_(original) {}
  [[nodiscard]] std::size_t size() const { return out_.size(); }
  [[nodiscard]] bool full() const { return true; }
  bool addPoint(double dist, std::size_t slot) {
    if (dist <= squared_radius_) out_.emplace_back(original_[slot], dist);
    return true;
  }
  [[nodiscard]] double worstDist() const { return search_bound_; }

 private:
  double squared_radius_;
  double search_bound_;
  std::vector<std::pair<std::size_t, double>>& out_;
  const std::size_t* original_;
};

}  // namespace

struct KdTree::Impl {
  std::vector<Vec3d> leaf_points;    ///< the points in leaf order (the tree's own copy)
  std::vector<std::size_t> original;  ///< leaf slot → the caller's index
  PointsAdaptor adaptor;
  Tree tree;
  Impl(const std::vector<Vec3d>& points, int leaf_size)
      : adaptor{&points},
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(std::max(1, leaf_size)))) {
    if (points.empty()) return;
    tree.buildIndex();
    // nanoflann's permutation vAcc lists the caller's indices in leaf order; copy the points in
    // that order and make the permutation the identity over the copy.
    original.assign(tree.vAcc.begin(), tree.vAcc.end());
    leaf_points.resize(points.size());
    for (std::size_t slot = 0; slot < original.size(); ++slot) leaf_points[slot] = points[original[slot]];
    for (std::size_t slot = 0; slot < tree.vAcc.size(); ++slot) tree.vAcc[slot] = slot;
    adaptor.points = &leaf_points;
  }
};

KdTree::KdTree(const std::vector<Vec3d>& points, int leaf_size) : impl_(std::make_unique<Impl>(points, leaf_size)) {}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

std::size_t KdTree::size() const { return impl_ ? impl_->adaptor.points->size() : 0; }

bool KdTree::nearest(const Vec3d& query, std::size_t& index, double& squared_distance) const {
  return nearest_within(query, std::numeric_limits<double>::max(), index, squared_distance);
}

bool KdTree::nearest_within(const Vec3d& query, double max_squared_distance, std::size_t& index,
                            double& squared_distance) const {
  if (size() == 0 || !(max_squared_distance >= 0.0)) return false;
  std::size_t i = 0;
  double d = 0.0;
  TieKnnResult result(1, &i, &d, impl_->original.data(), max_squared_distance);
  impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  if (result.size() == 0) return false;
  index = i;
  squared_distance = d;
  return true;
}

std::size_t KdTree::knn(const Vec3d& query, std::size_t k, std::size_t* indices, double* squared_distances) const {
  if (size() == 0 || k == 0) return 0;
  TieKnnResult result(k, indices, squared_distances, impl_->original.data());
  impl_->tree.findNeighbors(result, query.data(), nanoflann::SearchParams());
  return result.size();
}

std::size_t KdTree::knn_within(const Vec3d& query, std::size_t k, double max_squared_distance, std::size_t* indices,
                              double* squared_distances) const {
  if (size() == 0 || k == 0 || !(max_squared_distance >= 0.0)) return 0;
  TieKnnResult result(k, indices, squared_distances, impl_->original.data(), max_squared_distance);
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
  InclusiveRadiusResult result(squared_radius, found, impl_->original.data());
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

WarmMatcher::WarmMatcher(const KdTree& tree, const std::vector<Vec3d>& target_points, std::size_t source_size)
    : tree_(tree), target_(target_points), memo_(source_size) {}

std::size_t WarmMatcher::searches() const {
  std::size_t n = 0;
  for (const Memo& m : memo_) n += m.searches;
  return n;
}

namespace {

/// ‖a − b‖² summed as nanoflann's L2_Simple_Adaptor sums it (x, then y, then z), so a match
/// reused without a search reports the distance a search would.
double tree_squared_distance(const Vec3d& a, const Vec3d& b) {
  const double dx = a.x() - b.x();
  const double dy = a.y() - b.y();
  const double dz = a.z() - b.z();
  double d = dx * dx;
  d += dy * dy;
  d += dz * dz;
  return d;
}

}  // namespace

bool WarmMatcher::match(std::size_t i, const Vec3d& p, double max_d2, std::size_t& j, double& d2) const {
  Memo& m = memo_[i];
  if (m.r1 >= 0.0) {
    const double moved = (p - m.p0).norm();
    // A relative 1e-9 and an absolute 1e-12 m of margin cover the rounding of these distances.
    const double clearance = m.r1 * (1.0 - 1e-9) - 1e-12;
    if (m.j0 == kNone) {
      if (std::sqrt(max_d2) + moved < clearance) return false;  // still nothing within reach
    } else if (m.d0 + 2.0 * moved < clearance) {
      j = m.j0;
      d2 = tree_squared_distance(p, target_[j]);
      return d2 <= max_d2;
    }
  }
  const double radius = 1.5 * std::sqrt(max_d2);
  std::size_t idx[2];
  double dist2[2];
  const std::size_t found = tree_.knn_within(p, 2, radius * radius, idx, dist2);
  m.p0 = p;
  ++m.searches;
  if (found == 0) {
    m.j0 = kNone;
    m.r1 = radius;
    return false;
  }
  m.j0 = idx[0];
  m.d0 = std::sqrt(dist2[0]);
  m.r1 = found == 2 ? std::sqrt(dist2[1]) : radius;
  j = idx[0];
  d2 = dist2[0];
  return d2 <= max_d2;
}

}  // namespace synthreg::reg
