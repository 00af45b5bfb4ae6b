#pragma once
// A 3-D KD-tree over a cloud's positions, through nanoflann behind our own adaptor. The tree
// keeps its own copy of the positions in leaf order (contiguous leaf scans); indices are always
// the caller's. Distances are squared. Queries are const and thread-safe.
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
  /// The nearest point if it lies within `max_squared_distance` (the same point nearest() gives),
  /// else false; found faster, as the search starts with the bound: pass the correspondence
  /// distance, or the squared distance to any known point (e.g. the last iteration's match).
  /// The bound has a relative slack of 1e-9 (so rounding never loses a point at exactly the
  /// bound): a point just beyond it may be reported, and callers needing an exact cut compare.
  bool nearest_within(const Vec3d& query, double max_squared_distance, std::size_t& index,
                      double& squared_distance) const;
  /// Up to k nearest, sorted by distance; returns how many were written to `indices` and
  /// `squared_distances` (each must hold k entries).
  std::size_t knn(const Vec3d& query, std::size_t k, std::size_t* indices, double* squared_distances) const;
  /// Up to k nearest within `max_squared_distance` (with nearest_within's slack), sorted; the
  /// first ones of knn() that lie within the bound.
  std::size_t knn_within(const Vec3d& query, std::size_t k, double max_squared_distance, std::size_t* indices,
                         double* squared_distances) const;
  /// Open3D's hybrid search: the first (at most) k of radius()'s list, i.e. the k nearest with
  /// squared distance <= squared_radius, sorted, into `indices` / `squared_distances` (resized to
  /// the count). Exactly those of radius(), found with a bounded k-nearest search for small k.
  void hybrid(const Vec3d& query, double squared_radius, std::size_t k, std::vector<std::size_t>& indices,
              std::vector<double>& squared_distances) const;
  /// All points within sqrt(squared_radius), sorted by distance.
  void radius(const Vec3d& query, double squared_radius, std::vector<std::size_t>& indices,
              std::vector<double>& squared_distances) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Nearest-neighbour matching that remembers, per source point, where it last searched: the
/// nearest target point j0 at distance d0 from that position p0 and the clearance r1 (no other
/// target point nearer to p0 than r1: the second-nearest distance, or the search radius when
/// there is none within it). A source point that has moved by δ from p0 keeps j0 as its unique
/// nearest point while d0 + 2δ < r1 (triangle inequality: j0 is at most d0 + δ away, every other
/// point at least r1 − δ), so no search is needed; otherwise it searches its two nearest within
/// 1.5 × the correspondence distance and remembers them. The match, and its squared distance (the
/// tree's own formula), are exactly KdTree::nearest()'s; only the time changes. ICP moves the
/// source by micrometres near convergence, so most late iterations search nothing. A memo stays
/// valid across distance stages (it states where target points are, not which are accepted).
/// match(i, ...) may run concurrently for different i.
class WarmMatcher {
 public:
  WarmMatcher(const KdTree& tree, const std::vector<Vec3d>& target_points, std::size_t source_size);
  /// The nearest target point j of `p` (source point i moved) if d2 <= max_d2; else false.
  bool match(std::size_t i, const Vec3d& p, double max_d2, std::size_t& j, double& d2) const;
  /// How many match() calls searched the tree (the rest reused a memo). Not while matching.
  [[nodiscard]] std::size_t searches() const;

 private:
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  struct Memo {
    Vec3d p0 = Vec3d::Zero();
    std::size_t j0 = kNone;   ///< kNone: no target point within r1 of p0
    double d0 = 0.0;          ///< distance p0 → j0
    double r1 = -1.0;         ///< clearance; < 0: never searched
    std::size_t searches = 0;
  };
  const KdTree& tree_;
  const std::vector<Vec3d>& target_;
  mutable std::vector<Memo> memo_;  ///< per source point; each element used by one thread at a time
};

}  // namespace synthreg::reg
