// KdTree: nanoflann's KDTreeSingleIndexAdaptor over the caller's vector<Vec3d>, kept in place
// (nanoflann pattern: the data stays where it is, an adaptor exposes it). All distances are
// squared Euclidean.
//
// Ties: the result sets of tie_knn.hpp (search bound with a little slack, (distance, index)
// order), so among equal distances the lower index always wins, independent of tree layout.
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

#include "tie_knn.hpp"

namespace synthreg::reg {

namespace {

using detail::search_bound;
using detail::TieKnnResult;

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
        tree(3, adaptor,
             nanoflann::KDTreeSingleIndexAdaptorParams(static_cast<std::size_t>(std::max(1, leaf_size)),
                                                       nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)) {
    if (points.empty()) return;
    tree.buildIndex();
    detail::to_leaf_order(tree, points, leaf_points, original);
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

void KdTree::hybrid(const Vec3d& query, double squared_radius, std::size_t k, std::vector<std::size_t>& indices,
                    std::vector<double>& squared_distances) const {
  // The bounded k-nearest result set inserts in O(k); for large k collecting and sorting the
  // whole radius is cheaper. Both give radius()'s first k: (distance, index) order, inclusive.
  constexpr std::size_t kLargeK = 256;
  if (k > kLargeK) {
    radius(query, squared_radius, indices, squared_distances);
    indices.resize(std::min(k, indices.size()));
    squared_distances.resize(indices.size());
    return;
  }
  indices.resize(k);
  squared_distances.resize(k);
  std::size_t n = knn_within(query, k, squared_radius, indices.data(), squared_distances.data());
  while (n > 0 && !(squared_distances[n - 1] <= squared_radius)) --n;  // knn_within's slack
  indices.resize(n);
  squared_distances.resize(n);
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
