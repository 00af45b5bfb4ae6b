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

/// Distances from `query` to the four points of one transposed group (`group[d * 4 + lane]` is bin
/// d of the group's point `lane`), written to out[0..4). The portable kernel uses SSE2 (the x86-64
/// baseline) where the compiler targets it; the AVX one exists only on x86-64 and may be called
/// only where descriptor_avx_supported() is true. Both give descriptor_distance's values.
void group_distances_portable(const double* query, const double* group, double* out);
void group_distances_avx(const double* query, const double* group, double* out);
[[nodiscard]] bool descriptor_avx_supported();

/// Exact nearest-descriptor search over `rows` (copied; the tree does not keep a reference). Built
/// once, queried from several threads.
class DescriptorTree {
 public:
  /// `use_avx`: the AVX kernel when the CPU has it (tests turn it off to cover the portable one).
  explicit DescriptorTree(const std::vector<Fpfh>& rows, bool use_avx = true);
  ~DescriptorTree();
  DescriptorTree(const DescriptorTree&) = delete;
  DescriptorTree& operator=(const DescriptorTree&) = delete;

  /// Index of the row nearest to `query` (descriptor_distance; ties to the lower index). Rows
  /// must not be empty.
  [[nodiscard]] std::uint32_t nearest(const Fpfh& query) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace synthreg::reg::detail
