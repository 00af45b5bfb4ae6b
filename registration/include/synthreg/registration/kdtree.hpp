#pragma once
// A 3-D KD-tree over a cloud's positions, through nanoflann behind our own adaptor: the
// positions stay where they are (the tree keeps a reference — the vector must outlive it and
// not change). Distances are squared. Queries are const and thread-safe.
#include <cstddef>
#include <memory>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg::reg {

class KdTree {
 public:
  explicit KdTree(const std::vector<Vec3d>& points, int leaf_size = 16);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  [[nodiscard]] std::size_t size() const;
  /// The nearest point; returns false for an empty tree. Ties go to the lower index.
  bool nearest(const Vec3d& query, std::size_t& index, double& squared_distance) const;
  /// Up to k nearest, sorted by distance; returns how many were written to `indices` and
  /// `squared_distances` (each must hold k entries).
  std::size_t knn(const Vec3d& query, std::size_t k, std::size_t* indices, double* squared_distances) const;
  /// All points within sqrt(squared_radius), sorted by distance.
  void radius(const Vec3d& query, double squared_radius, std::vector<std::size_t>& indices,
              std::vector<double>& squared_distances) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace synthreg::reg
