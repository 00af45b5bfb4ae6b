#pragma once
// The exact nearest-descriptor search behind FPFH matching (fpfh.cpp's match_features): nanoflann
// builds a KD-tree over the 33-D descriptors and this search walks it. The walk is nanoflann's
// (same descent order, same incremental box distances, same pruning test), but a leaf's points
// are stored transposed, four to a group, and their distances are computed four at a time, one
// point per SIMD lane: each point's sum is still nanoflann's L2_Adaptor sum (blocks of four
// squares added left to right, each block added to the total, then the 33rd square), so every
// distance, and with the tie rule of tie_knn.hpp every answer, is the one nanoflann's own search
// gives. Row-at-a-time sums chain 33 dependent additions per distance; four lanes run four
// chains at once.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "synthreg/registration/fpfh.hpp"

namespace synthreg::reg::detail {

/// Squared L2 distance of two descriptors in nanoflann L2_Adaptor's order (the reference every
/// kernel below must equal bit for bit).
[[nodiscard]] double descriptor_distance(const Fpfh& a, const Fpfh& b);

/// Points per group of the transposed leaf layout.
inline constexpr std::size_t kDescriptorLanes = 4;
/// nanoflann's leaf_max_size for the descriptor tree: with four-lane leaves the inner nodes are
/// the cost, and 64 beat 16 and 32 (docs/results/peers.md "Global methods").
inline constexpr std::size_t kDescriptorLeafSize = 64;

/// Distances from `query` to the points of `groups` consecutive transposed groups of four
/// (`group[g * 132 + d * 4 + lane]` is bin d of point `lane` of group g), written to
/// out[0..4·groups). The portable kernel uses SSE2 (the x86-64 baseline) where the compiler
/// targets it; the AVX one exists only on x86-64 and may be called only where
/// descriptor_avx_supported() is true. Both give descriptor_distance's values: the project is
/// compiled with -ffp-contract=off (the top CMakeLists.txt), so no product and sum can be fused
/// into an FMA even when the build targets a CPU that has them.
void leaf_distances_portable(const double* query, const double* group, std::size_t groups, double* out);
void leaf_distances_avx(const double* query, const double* group, std::size_t groups, double* out);
[[nodiscard]] bool descriptor_avx_supported();

/// Exact nearest-descriptor search over `rows` (copied into the tree's own layout; no reference
/// to `rows` is kept). Built once, queried from several threads.
class DescriptorTree {
 public:
  /// `use_avx`: the AVX kernel when the CPU has it (tests turn it off to cover the portable one).
  explicit DescriptorTree(const std::vector<Fpfh>& rows, bool use_avx = true);
  ~DescriptorTree();
  DescriptorTree(const DescriptorTree&) = delete;
  DescriptorTree& operator=(const DescriptorTree&) = delete;

  /// Index of the row nearest to `query` (descriptor_distance; ties to the lower index); 0 when
  /// the tree is empty. `evaluated`, when given, receives the number of distances computed (the
  /// leaf points visited: nanoflann's own search visits the same ones; tests compare them).
  [[nodiscard]] std::uint32_t nearest(const Fpfh& query, std::size_t* evaluated = nullptr) const;
  /// Whether the AVX kernel is in use.
  [[nodiscard]] bool uses_avx() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace synthreg::reg::detail
