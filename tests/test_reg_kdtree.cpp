// KdTree against brute force: nearest, k nearest and radius queries on random points with
// planted duplicates, including the tie rule (equal distances go to the lower index); the
// bounded queries; WarmMatcher against KdTree::nearest along ICP-like paths; RadiusGrid (FPFH's
// neighbourhoods) against KdTree::hybrid; the 33-D DescriptorTree (FPFH matching) and its
// four-lane kernels against brute force and the reference sum.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <nanoflann.hpp>

#include "../registration/color6d_kdtree.hpp"  // private to registration/: tested white-box here
#include "../registration/descriptor_tree.hpp"  // likewise
#include "../registration/tie_knn.hpp"          // likewise
#include "../registration/radius_grid.hpp"     // likewise
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {
namespace {

std::vector<Vec3d> random_points(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3d> points(n);
  for (Vec3d& p : points) p = Vec3d(u(rng), u(rng), u(rng));
  // Duplicates and exact copies on a lattice, so ties really occur.
  for (std::size_t i = 0; i + 7 < n; i += 7) points[i + 3] = points[i];
  for (std::size_t i = 0; i < n / 10; ++i) points[i * 10] = Vec3d(0.25 * double(i % 3), 0.25 * double(i % 2), 0.0);
  return points;
}

/// Brute-force (distance, index) order.
std::vector<std::pair<double, std::size_t>> brute(const std::vector<Vec3d>& points, const Vec3d& q) {
  std::vector<std::pair<double, std::size_t>> all;
  for (std::size_t i = 0; i < points.size(); ++i) all.emplace_back((points[i] - q).squaredNorm(), i);
  std::sort(all.begin(), all.end());
  return all;
}

std::vector<Vec3d> queries(const std::vector<Vec3d>& points, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  std::vector<Vec3d> out;
  for (int i = 0; i < 200; ++i) out.emplace_back(u(rng), u(rng), u(rng));
  for (std::size_t i = 0; i < points.size(); i += 13) out.push_back(points[i]);  // queries on data points
  out.emplace_back(0.125, 0.125, 0.0);  // equidistant from four lattice points
  return out;
}

TEST(RegKdTree, NearestMatchesBruteForceIncludingTies) {
  for (int leaf : {1, 4, 16}) {
    const auto points = random_points(2000, 7);
    const KdTree tree(points, leaf);
    ASSERT_EQ(tree.size(), points.size());
    for (const Vec3d& q : queries(points, 11)) {
      const auto truth = brute(points, q);
      std::size_t index = 0;
      double d = -1.0;
      ASSERT_TRUE(tree.nearest(q, index, d));
      EXPECT_EQ(d, truth[0].first);
      EXPECT_EQ(index, truth[0].second) << "leaf " << leaf;
    }
  }
}

TEST(RegKdTree, KnnMatchesBruteForce) {
  const auto points = random_points(3000, 3);
  const KdTree tree(points);
  for (std::size_t k : {1u, 5u, 20u, 64u}) {
    std::vector<std::size_t> idx(k);
    std::vector<double> d(k);
    for (const Vec3d& q : queries(points, 5)) {
      const auto truth = brute(points, q);
      ASSERT_EQ(tree.knn(q, k, idx.data(), d.data()), k);
      for (std::size_t j = 0; j < k; ++j) {
        EXPECT_EQ(d[j], truth[j].first);
        EXPECT_EQ(idx[j], truth[j].second);
      }
    }
  }
  // More neighbours asked than points exist.
  const std::vector<Vec3d> few = {Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0, 0, 0)};
  const KdTree small(few);
  std::size_t idx[5];
  double d[5];
  ASSERT_EQ(small.knn(Vec3d(0.1, 0, 0), 5, idx, d), 3u);
  EXPECT_EQ(idx[0], 0u);
  EXPECT_EQ(idx[1], 2u);
  EXPECT_EQ(idx[2], 1u);
}

TEST(RegKdTree, RadiusMatchesBruteForceInclusive) {
  const auto points = random_points(3000, 9);
  const KdTree tree(points);
  std::vector<std::size_t> idx;
  std::vector<double> d;
  for (double r : {0.05, 0.2, 0.5}) {
    for (const Vec3d& q : queries(points, 13)) {
      auto truth = brute(points, q);
      truth.erase(std::remove_if(truth.begin(), truth.end(), [&](const auto& e) { return e.first > r * r; }),
                  truth.end());
      tree.radius(q, r * r, idx, d);
      ASSERT_EQ(idx.size(), truth.size());
      for (std::size_t j = 0; j < idx.size(); ++j) {
        EXPECT_EQ(idx[j], truth[j].second);
        EXPECT_EQ(d[j], truth[j].first);
      }
    }
  }
  // A point exactly on the sphere is included.
  const std::vector<Vec3d> line = {Vec3d(0, 0, 0), Vec3d(0.5, 0, 0), Vec3d(1, 0, 0)};
  const KdTree t(line);
  t.radius(Vec3d(0, 0, 0), 0.25, idx, d);
  EXPECT_EQ(idx.size(), 2u);
}

TEST(RegKdTree, HybridIsTheFirstKOfTheRadiusSearch) {
  // Open3D's hybrid search, both ways it is found: the bounded k-nearest (k <= 256) and the
  // sorted radius search (larger k); with duplicates, points exactly on the sphere and points
  // just outside it, within the bounded search's 1e-9 slack (which must be cut off).
  auto points = random_points(3000, 21);
  // Around (2, 2, 2), outside the random cube: two points exactly 0.5 away (d² = 0.25 exactly),
  // two just beyond (d² = 0.25 + 1e-11: outside the radius, inside the bounded search's slack)
  // and two inside.
  const Vec3d centre(2.0, 2.0, 2.0);
  for (const Vec3d& offset : {Vec3d(0.5, 0, 0), Vec3d(0, -0.5, 0), Vec3d(0, 0, 0.5 + 1e-11), Vec3d(-0.5 - 1e-11, 0, 0),
                              Vec3d(0.1, 0, 0), Vec3d(0, 0.2, 0.1)})
    points.push_back(centre + offset);
  auto qs = queries(points, 23);
  qs.push_back(centre);
  for (int leaf : {1, 16}) {
    const KdTree tree(points, leaf);
    for (double r : {0.05, 0.3, 0.5, 0.6})
      for (std::size_t k : {0u, 1u, 10u, 100u, 257u, 5000u}) {
        std::vector<std::size_t> idx;
        std::vector<double> d;
        for (const Vec3d& q : qs) {
          auto truth = brute(points, q);
          truth.erase(std::remove_if(truth.begin(), truth.end(), [&](const auto& e) { return e.first > r * r; }),
                      truth.end());
          tree.hybrid(q, r * r, k, idx, d);
          ASSERT_EQ(idx.size(), std::min(k, truth.size())) << "r " << r << " k " << k << " leaf " << leaf;
          ASSERT_EQ(d.size(), idx.size());
          for (std::size_t j = 0; j < idx.size(); ++j) {
            EXPECT_EQ(idx[j], truth[j].second);
            EXPECT_EQ(d[j], truth[j].first);
          }
        }
      }
  }
}

TEST(RegKdTree, RadiusGridIsTheTreesHybridSearch) {
  // FPFH's and the radius normals' neighbourhoods come from RadiusGrid; it must give
  // KdTree::hybrid's answer exactly (same points, order, distances) for every point of the cloud:
  // random points with duplicates, a lattice of spacing 0.25 whose points lie exactly r = 0.25 or
  // 0.5 apart (d² exact: ties at the radius, inclusive), points just beyond the radius, large k
  // (the truncation with ties at the k-th distance) and k far below the count (partial sort).
  auto points = random_points(3000, 31);
  for (int x = 0; x < 6; ++x)
    for (int y = 0; y < 6; ++y)
      for (int z = 0; z < 2; ++z) points.emplace_back(1.5 + 0.25 * x, -0.75 + 0.25 * y, 0.25 * z);
  const Vec3d centre(2.0, 2.0, 2.0);
  for (const Vec3d& offset : {Vec3d(0, 0, 0), Vec3d(0.5, 0, 0), Vec3d(0, -0.5, 0), Vec3d(0, 0, 0.5 + 1e-11),
                              Vec3d(-0.5 - 1e-11, 0, 0), Vec3d(0.25, 0, 0), Vec3d(0, 0.25 + 1e-12, 0)})
    points.push_back(centre + offset);
  const KdTree tree(points);
  std::vector<std::size_t> want_idx;
  std::vector<double> want_d2;
  std::vector<std::uint32_t> idx;
  std::vector<double> d2;
  std::size_t truncated = 0, on_sphere = 0;
  for (double r : {0.05, 0.25, 0.5}) {
    const detail::RadiusGrid grid(points, r);
    ASSERT_TRUE(grid.gridded());
    for (std::size_t k : {0u, 1u, 7u, 30u, 100u, 300u}) {
      for (std::size_t i = 0; i < points.size(); ++i) {
        tree.hybrid(points[i], r * r, k, want_idx, want_d2);
        grid.hybrid_of(i, k, idx, d2);
        ASSERT_EQ(idx.size(), want_idx.size()) << "r " << r << " k " << k << " point " << i;
        ASSERT_EQ(d2.size(), idx.size());
        for (std::size_t j = 0; j < idx.size(); ++j) {
          ASSERT_EQ(idx[j], want_idx[j]) << "r " << r << " k " << k << " point " << i << " rank " << j;
          ASSERT_EQ(d2[j], want_d2[j]);
          on_sphere += d2[j] == r * r;
        }
        tree.hybrid(points[i], r * r, k + 1, want_idx, want_d2);
        truncated += want_idx.size() > k;
      }
    }
  }
  EXPECT_GT(on_sphere, 100u);  // the inclusive edge was exercised
  EXPECT_GT(truncated, 1000u);
  // Small clouds moved about: a cloud's extreme points sit a rounding away from their cube's
  // edge (the grid's origin is computed from them), and every point must still find itself.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> shift(-50.0, 50.0);
  for (int copy = 0; copy < 200; ++copy) {
    const Vec3d offset(shift(rng), shift(rng), shift(rng));
    std::vector<Vec3d> moved(points.begin(), points.begin() + 40);
    for (Vec3d& p : moved) p += offset;
    const KdTree moved_tree(moved);
    const detail::RadiusGrid moved_grid(moved, 0.3);
    for (std::size_t i = 0; i < moved.size(); ++i) {
      moved_tree.hybrid(moved[i], 0.09, 10, want_idx, want_d2);
      moved_grid.hybrid_of(i, 10, idx, d2);
      ASSERT_EQ(std::vector<std::size_t>(idx.begin(), idx.end()), want_idx) << "copy " << copy << " point " << i;
      ASSERT_EQ(d2, want_d2);
    }
  }
  // Extreme scales: a radius below the coordinates' ulp (the cube below the minimum cannot be
  // told from it), r² subnormal or infinite (the tree then), an all-duplicate cloud.
  const auto same_as_tree = [&](const std::vector<Vec3d>& cloud, double r, std::size_t k, const char* what) {
    const KdTree t(cloud);
    const detail::RadiusGrid g(cloud, r);
    std::size_t differing = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      t.hybrid(cloud[i], r * r, k, want_idx, want_d2);
      g.hybrid_of(i, k, idx, d2);
      differing += std::vector<std::size_t>(idx.begin(), idx.end()) != want_idx || d2 != want_d2;
    }
    EXPECT_EQ(differing, 0u) << what;
    return g.gridded();
  };
  std::vector<Vec3d> far_off;
  for (int i = 0; i < 30; ++i) far_off.emplace_back(1e9 + 1.2e-7 * (i % 5), 1e9 - 2.4e-7 * (i % 3), 1e9);
  EXPECT_TRUE(same_as_tree(far_off, 1e-8, 10, "radius below the ulp"));
  std::vector<Vec3d> tiny;
  for (int i = 0; i < 30; ++i) tiny.emplace_back(1e-160 * (i % 4), 1.0001e-160 * (i % 3), 0.0);
  EXPECT_FALSE(same_as_tree(tiny, 1e-160, 10, "subnormal r²"));
  EXPECT_FALSE(same_as_tree(points, 1e155, 5, "infinite r²"));
  EXPECT_TRUE(same_as_tree(std::vector<Vec3d>(50, Vec3d(0.3, -0.2, 0.1)), 0.1, 20, "duplicates"));
  // A far outlier needs more than 2^20 cubes along x: the grid gives way to a tree, same answers.
  points.emplace_back(1e6, 0.0, 0.0);
  const KdTree wide_tree(points);
  const detail::RadiusGrid sparse(points, 0.25);
  EXPECT_FALSE(sparse.gridded());
  for (std::size_t i = 0; i < points.size(); i += 17) {
    wide_tree.hybrid(points[i], 0.0625, 30, want_idx, want_d2);
    sparse.hybrid_of(i, 30, idx, d2);
    ASSERT_EQ(std::vector<std::size_t>(idx.begin(), idx.end()), want_idx);
    ASSERT_EQ(d2, want_d2);
  }
}

TEST(RegKdTree, ColorTreeBoundedSearchIsTheUnboundedOneWhereItMatters) {
  // nearest_within_3d must return nearest()'s point whenever that point is within the 3-D bound,
  // and may return false only when it is not (the colour-ICP callers reject such matches anyway).
  const auto points = random_points(2000, 31);
  Cloud target;
  target.points = points;
  std::mt19937 rng(37);
  std::uniform_real_distribution<float> c(0.2f, 0.7f);
  for (std::size_t i = 0; i < points.size(); ++i) target.colors.emplace_back(c(rng), c(rng), c(rng));
  std::uniform_real_distribution<float> wide(0.0f, 1.0f);
  std::size_t bounded_false = 0, both_found = 0;
  for (double weight : {0.0, 0.05, 0.5}) {
    const ColorKdTree tree(target, weight);
    for (const Vec3d& q : queries(points, 41)) {
      const Vec3f colour(wide(rng), wide(rng), wide(rng));  // also outside the target's colour box
      std::size_t j = 0;
      double d6 = 0.0;
      ASSERT_TRUE(tree.nearest(q, colour, j, d6));
      const double d3 = (points[j] - q).squaredNorm();
      for (double max_d : {0.01, 0.05, 0.2, 1.0}) {
        std::size_t jb = 0;
        double d6b = 0.0;
        if (tree.nearest_within_3d(q, colour, max_d * max_d, jb, d6b)) {
          EXPECT_EQ(jb, j);
          EXPECT_EQ(d6b, d6);
          ++both_found;
        } else {
          EXPECT_GT(d3, max_d * max_d) << "weight " << weight << " bound " << max_d;
          ++bounded_false;
        }
      }
    }
  }
  EXPECT_GT(bounded_false, 100u);  // the bound does cut searches short
  EXPECT_GT(both_found, 100u);
}

/// 33-D rows: continuous values of mixed magnitude (so that the order of the additions shows in
/// the last bits), rows drawn from a small set of values (many exact ties and duplicates), and
/// zero rows.
std::vector<Fpfh> random_descriptors(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> small(0, 2);
  std::vector<Fpfh> rows(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t d = 0; d < rows[i].size(); ++d) {
      if (i % 3 == 1) rows[i][d] = 50.0 * small(rng);
      else rows[i][d] = 100.0 * u(rng) * std::pow(10.0, -6.0 * u(rng));
    }
    if (i % 11 == 5) rows[i].fill(0.0);
    if (i % 7 == 6) rows[i] = rows[i / 2];
  }
  return rows;
}

/// Rows of low intrinsic dimension: two bins vary (on a coarse grid, so many rows tie), the rest
/// are 0 — the data a KD-tree prunes most, where a pruning test that is off shows.
std::vector<Fpfh> flat_descriptors(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> grid(0, 40);
  std::vector<Fpfh> rows(n);
  for (Fpfh& r : rows) {
    r.fill(0.0);
    r[3] = 2.5 * grid(rng);
    r[17] = 2.5 * grid(rng);
  }
  return rows;
}

/// `rows` as consecutive transposed groups of four, zero-padded.
std::vector<double> transposed_groups(const std::vector<Fpfh>& rows) {
  const std::size_t groups = (rows.size() + detail::kDescriptorLanes - 1) / detail::kDescriptorLanes;
  std::vector<double> out(groups * detail::kDescriptorLanes * kFpfhBins, 0.0);
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t d = 0; d < kFpfhBins; ++d)
      out[(i / detail::kDescriptorLanes) * detail::kDescriptorLanes * kFpfhBins + d * detail::kDescriptorLanes +
          i % detail::kDescriptorLanes] = rows[i][d];
  return out;
}

TEST(RegKdTree, DescriptorKernelsAreTheReferenceSum) {
  // Every lane of both kernels, for 1 to 16 groups at once (each group count takes its own code
  // path), must be descriptor_distance bit for bit. The inputs are such that the order of the
  // additions matters: a plain bin-by-bin sum differs from the reference in the last bits for many
  // of these pairs, so a kernel that summed in another order would fail.
  const std::vector<Fpfh> rows = random_descriptors(64, 3), asked = random_descriptors(50, 4);
  const std::vector<double> groups = transposed_groups(rows);
  std::size_t order_matters = 0, checked = 0;
  for (const Fpfh& q : asked)
    for (std::size_t count = 1; count <= rows.size() / detail::kDescriptorLanes; ++count) {
      std::vector<double> portable(count * detail::kDescriptorLanes), avx(count * detail::kDescriptorLanes);
      detail::leaf_distances_portable(q.data(), groups.data(), count, portable.data());
      if (detail::descriptor_avx_supported()) detail::leaf_distances_avx(q.data(), groups.data(), count, avx.data());
      for (std::size_t i = 0; i < count * detail::kDescriptorLanes; ++i) {
        const double reference = detail::descriptor_distance(q, rows[i]);
        double plain = 0.0;
        for (std::size_t d = 0; d < kFpfhBins; ++d) plain += (q[d] - rows[i][d]) * (q[d] - rows[i][d]);
        order_matters += plain != reference;
        ++checked;
        ASSERT_EQ(portable[i], reference) << "row " << i << " of " << count << " groups";
        if (detail::descriptor_avx_supported()) {
          ASSERT_EQ(avx[i], reference) << "row " << i << " of " << count << " groups";
        }
      }
    }
  EXPECT_GT(order_matters, checked / 10) << "the inputs do not tell summation orders apart";
  std::printf("[ measured ] %zu of %zu distances differ between bin-by-bin and blocked sums\n", order_matters, checked);
  if (!detail::descriptor_avx_supported()) GTEST_SKIP() << "no AVX on this CPU: only the portable kernel was checked";
}

/// nanoflann's own search over the same rows, counting the distances it computes (its metric is
/// descriptor_distance's sum, so the answers are comparable too).
struct CountedRows {
  const std::vector<Fpfh>* rows;
  mutable std::size_t calls = 0;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return rows->size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*rows)[i][dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};
struct CountingL2 {
  using ElementType = double;
  using DistanceType = double;
  const CountedRows& source;
  explicit CountingL2(const CountedRows& s) : source(s) {}
  [[nodiscard]] double evalMetric(const double* a, std::size_t b, std::size_t /*size*/) const {
    ++source.calls;
    Fpfh q;
    std::copy(a, a + kFpfhBins, q.begin());
    return detail::descriptor_distance(q, (*source.rows)[b]);
  }
  template <typename U, typename V>
  [[nodiscard]] double accum_dist(const U a, const V b, std::size_t /*dim*/) const {
    return (a - b) * (a - b);
  }
};

TEST(RegKdTree, DescriptorTreeIsBruteForceAndNanoflannsWalk) {
  // Nearest row by descriptor_distance, ties to the lower index, for every size from a lone leaf
  // to a deep tree, queries that are rows (distance 0, duplicated rows: ties), zero rows and
  // fresh draws; with the AVX and the portable kernel. And the walk is nanoflann's: the same
  // tree searched by nanoflann itself computes exactly as many distances for every query, so a
  // pruning test that is too strict (wrong answers only on rare data) or too loose (slower, the
  // same answers) fails here.
  for (const bool flat : {false, true})
    for (const std::size_t n : {std::size_t{1}, std::size_t{3}, std::size_t{17}, std::size_t{64}, std::size_t{65},
                                std::size_t{300}, std::size_t{3000}}) {
      const auto make = flat ? flat_descriptors : random_descriptors;
      const std::vector<Fpfh> rows = make(n, static_cast<unsigned>(n));
      std::vector<Fpfh> asked = make(300, static_cast<unsigned>(n + 1));
      asked.insert(asked.end(), rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(n, 200)));
      CountedRows counted{&rows};
      nanoflann::KDTreeSingleIndexAdaptor<CountingL2, CountedRows, kFpfhBins, std::size_t> theirs(
          kFpfhBins, counted, nanoflann::KDTreeSingleIndexAdaptorParams(detail::kDescriptorLeafSize));
      std::vector<std::size_t> identity(n);
      std::iota(identity.begin(), identity.end(), std::size_t{0});
      for (const bool avx : {true, false}) {
        const detail::DescriptorTree tree(rows, avx);
        EXPECT_EQ(tree.uses_avx(), avx && detail::descriptor_avx_supported());
        std::size_t mismatches = 0, ties = 0, walks_differ = 0;
        for (const Fpfh& q : asked) {
          double best = std::numeric_limits<double>::infinity();
          std::uint32_t at = 0, equal = 0;
          for (std::size_t j = 0; j < rows.size(); ++j) {
            const double d = detail::descriptor_distance(q, rows[j]);
            if (d < best) best = d, at = static_cast<std::uint32_t>(j), equal = 1;
            else if (d == best) ++equal;
          }
          ties += equal > 1;
          std::size_t evaluated = 0;
          mismatches += tree.nearest(q, &evaluated) != at;
          std::size_t their_index = 0;
          double their_distance = 0.0;
          detail::TieKnnResult result(1, &their_index, &their_distance, identity.data());
          counted.calls = 0;
          theirs.findNeighbors(result, q.data(), nanoflann::SearchParams());
          walks_differ += counted.calls != evaluated || their_index != at;
        }
        EXPECT_EQ(mismatches, 0u) << n << " rows, flat " << flat << ", avx " << avx;
        EXPECT_EQ(walks_differ, 0u) << n << " rows, flat " << flat << ", avx " << avx;
        if (n >= 300) {
          EXPECT_GT(ties, 20u) << "the queries must include ties";
        }
      }
    }
  const detail::DescriptorTree empty(std::vector<Fpfh>{});
  EXPECT_EQ(empty.nearest(Fpfh{}), 0u);
}

TEST(RegKdTree, EmptyTree) {
  const std::vector<Vec3d> none;
  const KdTree tree(none);
  std::size_t i = 0;
  double d = 0;
  EXPECT_FALSE(tree.nearest(Vec3d::Zero(), i, d));
  EXPECT_EQ(tree.knn(Vec3d::Zero(), 3, &i, &d), 0u);
  std::vector<std::size_t> idx{1};
  std::vector<double> dd{1.0};
  tree.radius(Vec3d::Zero(), 1.0, idx, dd);
  EXPECT_TRUE(idx.empty());
}

TEST(RegKdTree, MovedTreeStillAnswers) {
  const auto points = random_points(500, 1);
  KdTree a(points);
  KdTree b(std::move(a));
  std::size_t i = 0;
  double d = 0;
  ASSERT_TRUE(b.nearest(points[42], i, d));
  EXPECT_EQ(d, 0.0);
}

TEST(RegKdTree, BoundedQueriesAreTheUnboundedOnesCutAtTheBound) {
  const auto points = random_points(2000, 5);
  const KdTree tree(points);
  for (const Vec3d& q : queries(points, 3)) {
    const auto truth = brute(points, q);
    // Bounds below, at and above the nearest and second-nearest distances.
    for (double bound : {0.5 * truth[0].first, truth[0].first, truth[1].first, 0.01, 0.1, 1.0}) {
      std::size_t index = 0;
      double d = -1.0;
      const bool found = tree.nearest_within(q, bound, index, d);
      ASSERT_EQ(found, truth[0].first <= bound) << "bound " << bound;
      if (found) {
        EXPECT_EQ(index, truth[0].second);
        EXPECT_EQ(d, truth[0].first);
      }
      std::size_t idx[3];
      double d2[3];
      const std::size_t n = tree.knn_within(q, 3, bound, idx, d2);
      std::size_t expected = 0;
      while (expected < 3 && truth[expected].first <= bound) ++expected;
      ASSERT_EQ(n, expected) << "bound " << bound;
      for (std::size_t k = 0; k < n; ++k) {
        EXPECT_EQ(idx[k], truth[k].second);
        EXPECT_EQ(d2[k], truth[k].first);
      }
    }
  }
}

/// A rotation by `angle` about (1, 2, 3) and a translation, as an ICP iterate approaching the identity.
Mat4d small_motion(double angle, double shift) {
  Mat4d T = Mat4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, Vec3d(1, 2, 3).normalized()).toRotationMatrix();
  T.topRightCorner<3, 1>() = Vec3d(shift, -0.5 * shift, 0.25 * shift);
  return T;
}

TEST(RegKdTree, WarmMatcherEqualsNearestAlongIcpLikePaths) {
  const auto target = random_points(3000, 9);
  const KdTree tree(target);
  // Tied sources: target points (exact ties with the planted duplicates and lattice copies) and
  // the four-way tie point. Free sources: random points inside and far outside the target's box
  // (no neighbour within the distance).
  std::vector<Vec3d> tied, free;
  for (std::size_t i = 0; i < target.size(); i += 5) tied.push_back(target[i]);
  tied.emplace_back(0.125, 0.125, 0.0);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  for (int i = 0; i < 1000; ++i) free.emplace_back(u(rng), u(rng), u(rng));
  for (int i = 0; i < 50; ++i) free.emplace_back(5.0 + 0.1 * i, -4.0, 3.0);
  const WarmMatcher tied_matcher(tree, target, tied.size());
  const WarmMatcher free_matcher(tree, target, free.size());
  std::size_t late_calls = 0, late_searches = 0;
  // Coarse-to-fine distances as the schedule runs them; the motion shrinks geometrically within
  // each stage (converging ICP), jumps back up at each stage's start, and ends at exactly zero.
  for (double max_d : {0.5, 0.25, 0.1, 0.05}) {
    for (int it = 0; it <= 20; ++it) {
      const double scale = it == 20 ? 0.0 : std::pow(0.5, it);
      const Mat4d T = small_motion(0.02 * scale, 0.01 * scale);
      const std::size_t searched_before = free_matcher.searches();
      for (const auto& [sources, matcher] : {std::pair{&tied, &tied_matcher}, std::pair{&free, &free_matcher}}) {
        for (std::size_t i = 0; i < sources->size(); ++i) {
          const Vec3d p = T.topLeftCorner<3, 3>() * (*sources)[i] + T.topRightCorner<3, 1>();
          std::size_t j = 0, jt = 0;
          double d2 = -1.0, dt = -1.0;
          const bool got = matcher->match(i, p, max_d * max_d, j, d2);
          ASSERT_TRUE(tree.nearest(p, jt, dt));
          ASSERT_EQ(got, dt <= max_d * max_d) << "point " << i << " stage " << max_d << " iteration " << it;
          if (got) {
            ASSERT_EQ(j, jt) << "point " << i;
            ASSERT_EQ(d2, dt) << "point " << i;  // bit for bit: the sums feed the solver
          }
        }
      }
      if (it >= 10) {
        late_calls += free.size();
        late_searches += free_matcher.searches() - searched_before;
      }
    }
  }
  // The memo path really runs: once the motion is below a millimetre most matches are reused
  // (measured: about 10 % of these random points, between target points, still search) ...
  EXPECT_LT(late_searches, late_calls / 5) << late_searches << " searches in " << late_calls << " late calls";
  // ... while the first calls, the stage starts and the larger moves do search.
  EXPECT_GT(free_matcher.searches(), 4 * free.size());
  EXPECT_GT(tied_matcher.searches(), 4 * tied.size());
}

}  // namespace
}  // namespace synthreg::reg
