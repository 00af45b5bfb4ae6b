// ColorKdTree: nanoflann over a flat array of 6-D points (see color6d_kdtree.hpp).
#include "color6d_kdtree.hpp"

#include <cmath>
#include <limits>
#include <vector>

#include <nanoflann.hpp>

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

/// 1-NN with lower-index ties (same rule as KdTree; see kdtree.cpp for the search bound).
class Nearest6 {
 public:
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
    if (!found_) return std::numeric_limits<double>::max();
    return std::max(std::nextafter(best_, std::numeric_limits<double>::infinity()), best_ * (1.0 + 1e-9));
  }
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
  Impl(std::vector<double>&& d, double w)
      : data(std::move(d)), weight(w), tree(6, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    adaptor.data = &data;
    if (!data.empty()) tree.buildIndex();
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
  if (impl_->data.empty()) return false;
  const double w = impl_->weight;
  const double q[6] = {p.x(), p.y(), p.z(), w * color.x(), w * color.y(), w * color.z()};
  Nearest6 result;
  impl_->tree.findNeighbors(result, q, nanoflann::SearchParams());
  if (!result.found_) return false;
  index = result.index_;
  squared_distance_6d = result.best_;
  return true;
}

}  // namespace synthreg::reg
