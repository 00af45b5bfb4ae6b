// ColorKdTree: nanoflann over a flat array of 6-D points (see color6d_kdtree.hpp).
#include "color6d_kdtree.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <nanoflann.hpp>

#include "tie_knn.hpp"

namespace synthreg::reg {

namespace {

struct Flat6Adaptor {
  const std::vector<double>* data;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return data->size() / 6; }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*data)[6 * i + dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};

using Tree6 =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Flat6Adaptor>, Flat6Adaptor, 6, std::size_t>;

/// 1-NN with lower-index ties (same rule as KdTree; tie_knn.hpp for the search bound),
/// optionally only within a squared distance (searched from the start with that bound).
class Nearest6 {
 public:
  explicit Nearest6(double max_squared = std::numeric_limits<double>::max())
      : bound_(max_squared == std::numeric_limits<double>::max() ? max_squared : detail::search_bound(max_squared)) {}
  [[nodiscard]] std::size_t size() const { return found_ ? 1 : 0; }
  [[nodiscard]] bool full() const { return found_; }
  bool addPoint(double dist, std::size_t index) {
    if (!found_ || dist < best_ || (dist == best_ && index < index_)) {
      best_ = dist;
      index_ = index;
      found_ = true;
    }
    return true;
  }
  [[nodiscard]] double worstDist() const {
    if (!found_) return bound_;
    return detail::search_bound(best_);
  }
  double bound_;
  double best_ = 0.0;
  std::size_t index_ = 0;
  bool found_ = false;
};

}  // namespace

struct ColorKdTree::Impl {
  std::vector<double> data;
  Flat6Adaptor adaptor{&data};
  double weight;
  Tree6 tree;
  double color_min[3] = {0.0, 0.0, 0.0}, color_max[3] = {0.0, 0.0, 0.0};  ///< box of the λ·colours
  Impl(std::vector<double>&& d, double w)
      : data(std::move(d)),
        weight(w),
        tree(6, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)) {
    adaptor.data = &data;
    if (data.empty()) return;
    tree.buildIndex();
    for (int k = 0; k < 3; ++k) color_min[k] = color_max[k] = data[3 + static_cast<std::size_t>(k)];
    for (std::size_t i = 0; i < data.size(); i += 6)
      for (int k = 0; k < 3; ++k) {
        color_min[k] = std::min(color_min[k], data[i + 3 + static_cast<std::size_t>(k)]);
        color_max[k] = std::max(color_max[k], data[i + 3 + static_cast<std::size_t>(k)]);
      }
  }
};

namespace {

std::vector<double> flatten(const Cloud& cloud, double w) {
  std::vector<double> d(6 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      d[6 * i + static_cast<std::size_t>(k)] = cloud.points[i][k];
      d[6 * i + 3 + static_cast<std::size_t>(k)] = w * static_cast<double>(cloud.colors[i][k]);
    }
  }
  return d;
}

}  // namespace

ColorKdTree::ColorKdTree(const Cloud& cloud, double color_weight)
    : impl_(std::make_unique<Impl>(flatten(cloud, color_weight), color_weight)) {}
ColorKdTree::~ColorKdTree() = default;

bool ColorKdTree::nearest(const Vec3d& p, const Vec3f& color, std::size_t& index, double& squared_distance_6d) const {
  return nearest_within_3d(p, color, std::numeric_limits<double>::infinity(), index, squared_distance_6d);
}

bool ColorKdTree::nearest_within_3d(const Vec3d& p, const Vec3f& color, double max_squared_3d, std::size_t& index,
                                    double& squared_distance_6d) const {
  if (impl_->data.empty()) return false;
  const double w = impl_->weight;
  const double q[6] = {p.x(), p.y(), p.z(), w * color.x(), w * color.y(), w * color.z()};
  // A point with 3-D distance² <= max_squared_3d is within max_squared_3d + (its colour gap)² in
  // 6-D, and no colour gap exceeds the one to the far corner of the target's colour box.
  double bound = std::numeric_limits<double>::max();
  if (std::isfinite(max_squared_3d)) {
    bound = max_squared_3d;
    for (int k = 0; k < 3; ++k) {
      const double gap = std::max(std::abs(q[3 + k] - impl_->color_min[k]), std::abs(q[3 + k] - impl_->color_max[k]));
      bound += gap * gap;
    }
  }
  Nearest6 result(bound);
  impl_->tree.findNeighbors(result, q, nanoflann::SearchParams());
  if (!result.found_) return false;
  index = result.index_;
  squared_distance_6d = result.best_;
  return true;
}

}  // namespace synthreg::reg
