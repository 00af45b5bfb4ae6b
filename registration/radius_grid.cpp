// RadiusGrid: see radius_grid.hpp.
#include "radius_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace synthreg::reg::detail {

namespace {

constexpr int kAxisBits = 21;  // a key holds three 21-bit cube coordinates
constexpr double kMaxCubes = 1 << 20;

std::uint64_t key_of(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  return (z << (2 * kAxisBits)) | (y << kAxisBits) | x;
}

}  // namespace

RadiusGrid::RadiusGrid(const std::vector<Vec3d>& points, double radius)
    : points_(points), squared_radius_(radius * radius) {
  // Cubes a little wider than the radius: points within it then differ by at most one cube along
  // each axis even after the rounding of (p - lo) / side (relative 1e-9 against a few ulps of
  // at most 2^20 cubes, < 1e-9).
  const double side = radius * (1.0 + 1e-9);
  // r² must be a normal number: a subnormal or zero r² loses the relative margin above (points
  // two cubes apart could be within it), an infinite one keeps pairs at infinite distance, which
  // the tree drops.
  bool fits = points.size() < std::numeric_limits<std::uint32_t>::max() && side > 0.0 && std::isfinite(side) &&
              squared_radius_ >= std::numeric_limits<double>::min() && std::isfinite(squared_radius_);
  Vec3d lo = Vec3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3d& p : points) {
    if (!p.allFinite()) fits = false;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // Cube coordinates floor((p - lo) / side) + 1 >= 1 (p - lo is never negative, even rounded), so
  // that the neighbours' x - 1 never wraps.
  if (fits && !points.empty())
    for (int a = 0; a < 3; ++a) fits = fits && (hi[a] - lo[a]) / side + 4.0 < kMaxCubes;
  if (!fits) {
    tree_ = std::make_unique<KdTree>(points);
    return;
  }
  const std::size_t n = points.size();
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t c[3];
    for (int a = 0; a < 3; ++a) c[a] = static_cast<std::uint64_t>(std::floor((points[i][a] - lo[a]) / side)) + 1;
    keyed[i] = {key_of(c[0], c[1], c[2]), static_cast<std::uint32_t>(i)};
  }
  std::sort(keyed.begin(), keyed.end());
  sorted_.resize(n);
  original_.resize(n);
  cube_of_.resize(n);
  std::vector<std::uint64_t> keys;      // the occupied cubes' keys, ascending
  std::vector<std::uint32_t> begin;     // their first slots, and n at the end
  for (std::size_t s = 0; s < n; ++s) {
    if (keys.empty() || keys.back() != keyed[s].first) {
      keys.push_back(keyed[s].first);
      begin.push_back(static_cast<std::uint32_t>(s));
    }
    sorted_[s] = points[keyed[s].second];
    original_[s] = keyed[s].second;
    cube_of_[keyed[s].second] = static_cast<std::uint32_t>(keys.size() - 1);
  }
  begin.push_back(static_cast<std::uint32_t>(n));
  const std::uint64_t mask = (std::uint64_t{1} << kAxisBits) - 1;
  runs_.resize(keys.size());
  for (std::size_t c = 0; c < keys.size(); ++c) {
    const std::uint64_t x = keys[c] & mask, y = (keys[c] >> kAxisBits) & mask, z = keys[c] >> (2 * kAxisBits);
    std::size_t r = 0;
    for (std::uint64_t dz = 0; dz < 3; ++dz)
      for (std::uint64_t dy = 0; dy < 3; ++dy) {
        // Cubes (x - 1 .. x + 1, y', z') have consecutive keys: one run of slots.
        const auto first = std::lower_bound(keys.begin(), keys.end(), key_of(x - 1, y + dy - 1, z + dz - 1));
        const auto last = std::upper_bound(first, keys.end(), key_of(x + 1, y + dy - 1, z + dz - 1));
        runs_[c][r++] = {begin[static_cast<std::size_t>(first - keys.begin())],
                         begin[static_cast<std::size_t>(last - keys.begin())]};
      }
  }
}

void RadiusGrid::hybrid_of(std::size_t i, std::size_t k, std::vector<std::uint32_t>& indices,
                           std::vector<double>& squared) const {
  indices.clear();
  squared.clear();
  if (tree_) {
    thread_local std::vector<std::size_t> found;
    tree_->hybrid(points_[i], squared_radius_, k, found, squared);
    indices.assign(found.begin(), found.end());
    return;
  }
  if (k == 0) return;
  struct Hit {
    double d2;
    std::uint32_t index;
  };
  thread_local std::vector<Hit> hits, ordered;
  const std::array<Run, 9>& runs = runs_[cube_of_[i]];
  std::size_t candidates = 0;
  for (const Run& run : runs) candidates += run.second - run.first;
  hits.resize(candidates);
  const Vec3d& q = points_[i];
  std::size_t m = 0;
  for (const Run& run : runs)
    for (std::uint32_t s = run.first; s < run.second; ++s) {
      const Vec3d& p = sorted_[s];
      // nanoflann's L2_Simple_Adaptor: result += diff * diff, axis by axis from zero.
      const double dx = q.x() - p.x(), dy = q.y() - p.y(), dz = q.z() - p.z();
      double d2 = dx * dx;
      d2 += dy * dy;
      d2 += dz * dz;
      hits[m] = {d2, original_[s]};
      m += d2 <= squared_radius_ ? 1 : 0;  // kept without a branch: about half the candidates are
    }
  const auto less = [](const Hit& a, const Hit& b) { return a.d2 < b.d2 || (a.d2 == b.d2 && a.index < b.index); };
  if (m > 8 * k) {
    // Far more within the radius than wanted (a large radius, a volume): only the first k sorted.
    std::partial_sort(hits.begin(), hits.begin() + static_cast<std::ptrdiff_t>(k), hits.begin() + static_cast<std::ptrdiff_t>(m),
                      less);
    indices.resize(k);
    squared.resize(k);
    for (std::size_t h = 0; h < k; ++h) {
      indices[h] = hits[h].index;
      squared[h] = hits[h].d2;
    }
    return;
  }
  // Sorted by (distance, index): first a counting sort into buckets of equal width in d²
  // (floor(d² · buckets / r²) never decreases as d² grows, and a surface's neighbours spread
  // evenly in d²), then an insertion sort, which only has the few swaps inside buckets left.
  constexpr std::size_t kBuckets = 64;
  const double to_bucket = static_cast<double>(kBuckets) / squared_radius_;  // finite: r² is normal
  std::array<std::uint32_t, kBuckets + 1> start{};
  thread_local std::vector<std::uint8_t> bucket;
  bucket.resize(m);
  for (std::size_t h = 0; h < m; ++h) {
    bucket[h] = static_cast<std::uint8_t>(std::min<double>(kBuckets - 1, hits[h].d2 * to_bucket));
    ++start[bucket[h] + 1u];
  }
  for (std::size_t b = 1; b <= kBuckets; ++b) start[b] += start[b - 1];
  ordered.resize(m);
  for (std::size_t h = 0; h < m; ++h) ordered[start[bucket[h]]++] = hits[h];
  for (std::size_t h = 1; h < m; ++h) {
    const Hit x = ordered[h];
    std::size_t j = h;
    for (; j > 0 && less(x, ordered[j - 1]); --j) ordered[j] = ordered[j - 1];
    ordered[j] = x;
  }
  const std::size_t kept = std::min(k, m);
  indices.resize(kept);
  squared.resize(kept);
  for (std::size_t h = 0; h < kept; ++h) {
    indices[h] = ordered[h].index;
    squared[h] = ordered[h].d2;
  }
}

}  // namespace synthreg::reg::detail
