#pragma once
// Fixed-radius neighbourhoods of a cloud's own points (FPFH, radius normals) from a grid of cubes
// one radius wide: every neighbour of a point lies in the 3 × 3 × 3 cubes around its own, whose
// points are stored cube by cube, so a query reads 9 contiguous runs of points (three cubes along
// x each) instead of walking a tree. The answer is KdTree::hybrid's exactly: the first k points
// with squared distance <= r² in (distance, index) order, each distance summed as nanoflann sums
// it. Clouds the grid cannot hold (non-finite points, more than 2^20 cubes along an axis, a
// radius whose square is not a normal double) are searched with a KdTree instead, with the same
// answer. Indices are uint32: clouds of fewer than 2^32 - 1 points.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg::detail {

class RadiusGrid {
 public:
  /// Indexes `points` (kept by reference: they must outlive the grid) for queries of `radius`.
  RadiusGrid(const std::vector<Vec3d>& points, double radius);
  /// KdTree(points).hybrid(points[i], radius * radius, k, ...), indices as uint32.
  void hybrid_of(std::size_t i, std::size_t k, std::vector<std::uint32_t>& indices, std::vector<double>& squared) const;
  /// False when the points went to the KdTree fallback.
  [[nodiscard]] bool gridded() const { return tree_ == nullptr; }

 private:
  using Run = std::pair<std::uint32_t, std::uint32_t>;  ///< [begin, end) slots of sorted_
  const std::vector<Vec3d>& points_;
  double squared_radius_;
  std::vector<Vec3d> sorted_;                ///< the points cube by cube (cube key, then index)
  std::vector<std::uint32_t> original_;      ///< sorted_ slot → the caller's index
  std::vector<std::uint32_t> cube_of_;       ///< the caller's index → its cube
  std::vector<std::array<Run, 9>> runs_;     ///< per cube, its neighbours' slots (3 cubes along x each)
  std::unique_ptr<KdTree> tree_;             ///< the fallback, else null
};

}  // namespace synthreg::reg::detail
