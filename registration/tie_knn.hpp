#pragma once
// What the 3-D KdTree and the FPFH descriptor tree share on top of nanoflann: the result sets
// with our tie rule, and the leaf-order copy of the rows.
//
// nanoflann 1.4 keeps a leaf point only if it is strictly closer than the current worst result,
// and prunes a node when its incrementally summed (rounded) box distance exceeds the worst, so
// equal-distance points would be kept in tree order or lost to rounding. These result sets report
// a search bound slightly above the true worst (relative 1e-9, far above the few ulps of rounding
// in nanoflann's sums) and order by (distance, index), so among equal distances the lower index
// always wins, independent of tree layout.
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace synthreg::reg::detail {

/// A bound a little above `d` so that no point at exactly distance `d` is pruned by rounding:
/// max(nextafter(d), d·(1 + 1e-9)). For a normal d the scaled value is the larger (1e-9 is far
/// above one ulp), so libm's nextafter, a call on nanoflann's innermost path, is only needed for
/// 0, subnormals, infinity and NaN.
inline double search_bound(double d) {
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

/// After index.buildIndex() over `rows`: copies the rows into `leaf_rows` in nanoflann's leaf
/// order, keeps that permutation in `original` (leaf slot → the caller's index) and makes the
/// index's own permutation the identity, so that leaf scans read contiguous memory once the
/// caller points its adaptor at `leaf_rows`. The result sets above map slots back through
/// `original`; distances are those of the same coordinates, so every answer is unchanged.
template <class Index, class Row>
void to_leaf_order(Index& index, const std::vector<Row>& rows, std::vector<Row>& leaf_rows, std::vector<std::size_t>& original) {
  original.assign(index.vAcc.begin(), index.vAcc.end());
  leaf_rows.resize(rows.size());
  for (std::size_t slot = 0; slot < original.size(); ++slot) leaf_rows[slot] = rows[original[slot]];
  for (std::size_t slot = 0; slot < index.vAcc.size(); ++slot) index.vAcc[slot] = slot;
}

}  // namespace synthreg::reg::detail
