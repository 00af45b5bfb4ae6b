#include "descriptor_tree.hpp"

#include <algorithm>
#include <array>

#include <nanoflann.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__)
#include <immintrin.h>
#define SYNTHREG_DESCRIPTOR_AVX 1
#else
#define SYNTHREG_DESCRIPTOR_AVX 0
#endif

#include "tie_knn.hpp"

namespace synthreg::reg::detail {

namespace {

static_assert(kFpfhBins == 33, "the kernels below are written for 8 blocks of four bins and a 33rd");
constexpr std::size_t kGroupDoubles = kFpfhBins * kDescriptorLanes;  ///< one transposed group
constexpr std::size_t kLeafSize = kDescriptorLeafSize;
constexpr std::size_t kLeafGroups = kLeafSize / kDescriptorLanes;     ///< groups per kernel call

/// nanoflann's view of a list of descriptors (for the build only).
struct DescriptorAdaptor {
  const std::vector<Fpfh>* rows;
  [[nodiscard]] std::size_t kdtree_get_point_count() const { return rows->size(); }
  [[nodiscard]] double kdtree_get_pt(std::size_t i, std::size_t dim) const { return (*rows)[i][dim]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox& /*bb*/) const {
    return false;
  }
};

using Index = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Adaptor<double, DescriptorAdaptor, double>, DescriptorAdaptor,
                                                  kFpfhBins, std::size_t>;
using Node = Index::Node;

/// Distances to the points of `groups` consecutive groups (each kGroupDoubles), to out[0..4·groups).
using LeafKernel = void (*)(const double* query, const double* group, std::size_t groups, double* out);

// The kernels take G groups at once, bin by bin: one broadcast of the query's bin serves every
// group, and each group's lanes keep their own running block and total (the block of four squares
// is started by its first square and added to left to right, as nanoflann writes it), so the G
// sums proceed side by side in registers. G is fixed at compile time so that every loop unrolls
// into straight-line code without spills.

#if defined(__SSE2__)
/// Two registers a group: lanes 0-1 and 2-3.
template <std::size_t G>
void groups_sse2(const double* q, const double* g, double* out) {
  __m128d total[2 * G], block[2 * G];
  for (std::size_t r = 0; r < 2 * G; ++r) total[r] = _mm_setzero_pd();
  for (std::size_t b = 0; b < 32; b += 4) {
    for (std::size_t j = 0; j < 4; ++j) {
      const __m128d qj = _mm_set1_pd(q[b + j]);
      for (std::size_t r = 0; r < 2 * G; ++r) {
        const __m128d e = _mm_sub_pd(qj, _mm_loadu_pd(g + (r / 2) * kGroupDoubles + 4 * (b + j) + 2 * (r % 2)));
        const __m128d s = _mm_mul_pd(e, e);
        block[r] = j == 0 ? s : _mm_add_pd(block[r], s);
      }
    }
    for (std::size_t r = 0; r < 2 * G; ++r) total[r] = _mm_add_pd(total[r], block[r]);
  }
  const __m128d q32 = _mm_set1_pd(q[32]);
  for (std::size_t r = 0; r < 2 * G; ++r) {
    const __m128d e = _mm_sub_pd(q32, _mm_loadu_pd(g + (r / 2) * kGroupDoubles + 128 + 2 * (r % 2)));
    _mm_storeu_pd(out + 2 * r, _mm_add_pd(total[r], _mm_mul_pd(e, e)));
  }
}
#endif

void leaf_portable(const double* q, const double* g, std::size_t groups, double* out) {
#if defined(__SSE2__)
  for (; groups >= 2; groups -= 2, g += 2 * kGroupDoubles, out += 2 * kDescriptorLanes) groups_sse2<2>(q, g, out);
  if (groups == 1) groups_sse2<1>(q, g, out);
#else
  for (std::size_t k = 0; k < groups; ++k, g += kGroupDoubles, out += kDescriptorLanes)
    for (std::size_t lane = 0; lane < kDescriptorLanes; ++lane) {
      double total = 0.0;
      const auto sq = [&](std::size_t d) { return (q[d] - g[4 * d + lane]) * (q[d] - g[4 * d + lane]); };
      for (std::size_t b = 0; b < 32; b += 4) total += sq(b) + sq(b + 1) + sq(b + 2) + sq(b + 3);
      out[lane] = total + sq(32);
    }
#endif
}

#if SYNTHREG_DESCRIPTOR_AVX
// Only additions, subtractions and products, and the project is compiled with -ffp-contract=off, so
// nothing is fused into an FMA and each lane rounds exactly as the scalar sum does. One register a
// group.
template <std::size_t G>
__attribute__((target("avx"))) void groups_avx(const double* q, const double* g, double* out) {
  __m256d total[G], block[G];
  for (std::size_t r = 0; r < G; ++r) total[r] = _mm256_setzero_pd();
  for (std::size_t b = 0; b < 32; b += 4) {
    for (std::size_t j = 0; j < 4; ++j) {
      const __m256d qj = _mm256_broadcast_sd(q + b + j);
      for (std::size_t r = 0; r < G; ++r) {
        const __m256d e = _mm256_sub_pd(qj, _mm256_loadu_pd(g + r * kGroupDoubles + 4 * (b + j)));
        const __m256d s = _mm256_mul_pd(e, e);
        block[r] = j == 0 ? s : _mm256_add_pd(block[r], s);
      }
    }
    for (std::size_t r = 0; r < G; ++r) total[r] = _mm256_add_pd(total[r], block[r]);
  }
  const __m256d q32 = _mm256_broadcast_sd(q + 32);
  for (std::size_t r = 0; r < G; ++r) {
    const __m256d e = _mm256_sub_pd(q32, _mm256_loadu_pd(g + r * kGroupDoubles + 128));
    _mm256_storeu_pd(out + 4 * r, _mm256_add_pd(total[r], _mm256_mul_pd(e, e)));
  }
}

__attribute__((target("avx"))) void leaf_avx(const double* q, const double* g, std::size_t groups, double* out) {
  for (; groups >= 4; groups -= 4, g += 4 * kGroupDoubles, out += 4 * kDescriptorLanes) groups_avx<4>(q, g, out);
  switch (groups) {
    case 3: groups_avx<3>(q, g, out); break;
    case 2: groups_avx<2>(q, g, out); break;
    case 1: groups_avx<1>(q, g, out); break;
    default: break;
  }
}
#endif

}  // namespace

double descriptor_distance(const Fpfh& a, const Fpfh& b) {
  double total = 0.0;
  const auto sq = [&](std::size_t d) { return (a[d] - b[d]) * (a[d] - b[d]); };
  for (std::size_t d = 0; d < 32; d += 4) total += sq(d) + sq(d + 1) + sq(d + 2) + sq(d + 3);
  return total + sq(32);
}

void leaf_distances_portable(const double* query, const double* group, std::size_t groups, double* out) {
  leaf_portable(query, group, groups, out);
}

void leaf_distances_avx(const double* query, const double* group, std::size_t groups, double* out) {
#if SYNTHREG_DESCRIPTOR_AVX
  leaf_avx(query, group, groups, out);
#else
  leaf_portable(query, group, groups, out);
#endif
}

bool descriptor_avx_supported() {
#if SYNTHREG_DESCRIPTOR_AVX
  static const bool supported = __builtin_cpu_supports("avx") != 0;
  return supported;
#else
  return false;
#endif
}

struct DescriptorTree::Impl {
  DescriptorAdaptor adaptor;
  Index index;
  std::vector<std::size_t> original;        ///< leaf slot → row index
  std::vector<double> groups;               ///< the leaves' points, transposed by groups of four
  std::vector<std::uint32_t> first_group;   ///< at a leaf's first slot: its first group
  LeafKernel kernel = leaf_portable;

  explicit Impl(const std::vector<Fpfh>& rows)
      : adaptor{&rows},
        index(kFpfhBins, adaptor,
              nanoflann::KDTreeSingleIndexAdaptorParams(kLeafSize, nanoflann::KDTreeSingleIndexAdaptorFlags::SkipInitialBuildIndex)) {}

  /// Copies every leaf's rows (slots [left, right) of `leaf_rows`) into whole groups, padding
  /// lanes zero (their distances are computed and never read).
  void lay_out(const Node* node, const std::vector<Fpfh>& leaf_rows) {
    if (node->child1 != nullptr || node->child2 != nullptr) {
      lay_out(node->child1, leaf_rows);
      lay_out(node->child2, leaf_rows);
      return;
    }
    const std::size_t left = node->node_type.lr.left, right = node->node_type.lr.right;
    const std::size_t group = groups.size() / kGroupDoubles;
    first_group[left] = static_cast<std::uint32_t>(group);
    groups.resize(groups.size() + (right - left + kDescriptorLanes - 1) / kDescriptorLanes * kGroupDoubles, 0.0);
    for (std::size_t slot = left; slot < right; ++slot) {
      const std::size_t g = group + (slot - left) / kDescriptorLanes, lane = (slot - left) % kDescriptorLanes;
      for (std::size_t d = 0; d < kFpfhBins; ++d) groups[g * kGroupDoubles + d * kDescriptorLanes + lane] = leaf_rows[slot][d];
    }
  }

  /// nanoflann's searchLevel (1.4), with its leaf loop four points at a time.
  void search(const Node* node, double mindistsq, double* dists, const double* query, TieKnnResult& result,
              std::size_t& evaluated) const {
    if (node->child1 == nullptr && node->child2 == nullptr) {
      const std::size_t left = node->node_type.lr.left, count = node->node_type.lr.right - left;
      evaluated += count;
      const double worst = result.worstDist();
      const double* group = groups.data() + std::size_t{first_group[left]} * kGroupDoubles;
      for (std::size_t done = 0; done < count; done += kLeafSize, group += kLeafGroups * kGroupDoubles) {
        const std::size_t n = std::min(kLeafSize, count - done);
        std::array<double, kLeafSize> d;
        kernel(query, group, (n + kDescriptorLanes - 1) / kDescriptorLanes, d.data());
        for (std::size_t i = 0; i < n; ++i)
          if (d[i] < worst) result.addPoint(d[i], left + done + i);
      }
      return;
    }
    const auto& sub = node->node_type.sub;
    const auto idx = static_cast<std::size_t>(sub.divfeat);
    const double val = query[idx];
    const double diff1 = val - sub.divlow, diff2 = val - sub.divhigh;
    const bool low_first = diff1 + diff2 < 0;
    const Node* best = low_first ? node->child1 : node->child2;
    const Node* other = low_first ? node->child2 : node->child1;
    const double cut = low_first ? (val - sub.divhigh) * (val - sub.divhigh) : (val - sub.divlow) * (val - sub.divlow);
    search(best, mindistsq, dists, query, result, evaluated);
    const double dst = dists[idx];
    mindistsq = mindistsq + cut - dst;
    dists[idx] = cut;
    if (mindistsq <= result.worstDist()) search(other, mindistsq, dists, query, result, evaluated);
    dists[idx] = dst;
  }
};

DescriptorTree::DescriptorTree(const std::vector<Fpfh>& rows, bool use_avx) : impl_(std::make_unique<Impl>(rows)) {
  if (rows.empty()) return;
  impl_->index.buildIndex();
  std::vector<Fpfh> leaf_rows;
  to_leaf_order(impl_->index, rows, leaf_rows, impl_->original);
  impl_->first_group.assign(rows.size(), 0);
  impl_->lay_out(impl_->index.root_node, leaf_rows);
  impl_->adaptor.rows = nullptr;  // the build's only reader; the index is not searched through it
#if SYNTHREG_DESCRIPTOR_AVX
  if (use_avx && descriptor_avx_supported()) impl_->kernel = leaf_avx;
#else
  (void)use_avx;
#endif
}

DescriptorTree::~DescriptorTree() = default;

bool DescriptorTree::uses_avx() const {
#if SYNTHREG_DESCRIPTOR_AVX
  return impl_->kernel == leaf_avx;
#else
  return false;
#endif
}

std::uint32_t DescriptorTree::nearest(const Fpfh& query, std::size_t* evaluated) const {
  if (impl_->original.empty()) return 0;
  std::size_t index = 0;
  double squared = 0.0;
  TieKnnResult result(1, &index, &squared, impl_->original.data());
  // nanoflann's computeInitialDistances: the squared distance to the root's bounding box.
  std::array<double, kFpfhBins> dists{};
  double mindistsq = 0.0;
  for (std::size_t d = 0; d < kFpfhBins; ++d) {
    const auto& box = impl_->index.root_bbox[d];
    if (query[d] < box.low) mindistsq += dists[d] = (query[d] - box.low) * (query[d] - box.low);
    if (query[d] > box.high) mindistsq += dists[d] = (query[d] - box.high) * (query[d] - box.high);
  }
  std::size_t count = 0;
  impl_->search(impl_->index.root_node, mindistsq, dists.data(), query.data(), result, count);
  if (evaluated != nullptr) *evaluated = count;
  return static_cast<std::uint32_t>(index);
}

}  // namespace synthreg::reg::detail
