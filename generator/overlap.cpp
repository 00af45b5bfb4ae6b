#include "synthreg/generator/overlap.hpp"

#include <algorithm>
#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

double view_overlap(const PinholeIntrinsics& k, const std::vector<float>& source_depth, const Mat4d& T_world_source,
                    const std::vector<float>& target_depth, const Mat4d& T_world_target) {
  if (source_depth.size() != k.pixel_count() || target_depth.size() != k.pixel_count())
    throw Error("overlap: depth buffers do not match the intrinsics");
  const Mat4d T_target_source = rigid_inverse(T_world_target) * T_world_source;
  const Mat3d R = T_target_source.topLeftCorner<3, 3>();
  const Vec3d t = T_target_source.topRightCorner<3, 1>();
  std::size_t valid = 0, seen = 0;
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const float z = source_depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
      if (!(z > 0.f)) continue;
      ++valid;
      if (depth_sees(k, target_depth, R * ((*rays)(u, v) * static_cast<double>(z)) + t)) ++seen;
    }
  }
  return valid == 0 ? 0.0 : static_cast<double>(seen) / static_cast<double>(valid);
}

}  // namespace synthreg

// ---------------------------------------------------------------------------------------------
// Scans: nearest target point by KD-tree (nanoflann, data kept in place, squared distances).

#include <nanoflann.hpp>

namespace synthreg {
namespace {

struct FloatPoints {
  const std::vector<Vec3f>* points;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return points->size(); }
  [[nodiscard]] float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*points)[i][static_cast<int>(d)]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

using FloatTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, FloatPoints>, FloatPoints, 3, std::size_t>;

}  // namespace

struct ScanOverlapTarget::Impl {
  std::vector<Vec3f> points;
  FloatPoints adaptor{&points};
  Vec3d origin;
  double spacing;
  FloatTree tree;
  Impl(const std::vector<Vec3f>& p, const Vec3d& o, double s)
      : points(p), origin(o), spacing(s), tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(16)) {
    if (!points.empty()) tree.buildIndex();  // nanoflann 1.4 cannot build over no points
  }
};

ScanOverlapTarget::ScanOverlapTarget(const std::vector<Vec3f>& world_points, const Vec3d& origin, double angular_spacing) {
  if (!(angular_spacing > 0.0)) throw Error("overlap: scan angular spacing must be > 0");
  impl_ = std::make_unique<Impl>(world_points, origin, angular_spacing);
}
ScanOverlapTarget::~ScanOverlapTarget() = default;
ScanOverlapTarget::ScanOverlapTarget(ScanOverlapTarget&&) noexcept = default;
ScanOverlapTarget& ScanOverlapTarget::operator=(ScanOverlapTarget&&) noexcept = default;

bool ScanOverlapTarget::covers(const Vec3d& p) const {
  if (impl_->points.empty()) return false;
  const double radius = std::max(0.01, 3.0 * impl_->spacing * (p - impl_->origin).norm());
  const float query[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
  std::size_t index = 0;
  float d2 = 0.f;
  nanoflann::KNNResultSet<float, std::size_t> result(1);
  result.init(&index, &d2);
  impl_->tree.findNeighbors(result, query, nanoflann::SearchParams());
  return double(d2) <= radius * radius;
}

double scan_overlap(const std::vector<Vec3f>& source_world, const ScanOverlapTarget& target, std::size_t max_samples) {
  if (source_world.empty()) return 0.0;
  const std::size_t stride = std::max<std::size_t>(1, (source_world.size() + max_samples - 1) / std::max<std::size_t>(max_samples, 1));
  std::size_t tested = 0, covered = 0;
  for (std::size_t i = 0; i < source_world.size(); i += stride) {
    ++tested;
    if (target.covers(source_world[i].cast<double>())) ++covered;
  }
  return static_cast<double>(covered) / static_cast<double>(tested);
}

}  // namespace synthreg
