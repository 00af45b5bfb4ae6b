#pragma once
// Fast Point Feature Histograms (Rusu, Blodow, Beetz 2009, "Fast Point Feature Histograms (FPFH)
// for 3D registration"), with Open3D's conventions (compute_fpfh_feature, 0.16) so that our
// descriptors equal Open3D's on the same points, normals and search parameters:
//  - neighbours: Open3D's hybrid search — the `max_nn` nearest points within `radius`, the point
//    itself included in the count, then left out of the histograms;
//  - pair feature (Rusu 2009 Sec. III, Darboux frame u = n_s, v = d × u / |d × u|, w = u × v):
//    (α, φ, θ) binned as θ = atan2(w·n_t, u·n_t) ∈ [−π, π], α = v·n_t ∈ [−1, 1],
//    φ = u·d/|d| ∈ [−1, 1]; the source of the frame is the point whose normal makes the smaller
//    angle with the line between the two (d and the pair swapped otherwise, φ negated);
//    a coincident pair, or one whose frame is undefined (d ∥ n_s), counts as (0, 0, 0);
//  - SPFH: 3 × 11 equal bins over those ranges, each pair adding 100 / (neighbours) so every
//    sub-histogram of a point with neighbours sums to 100;
//  - FPFH (Rusu 2009 eq. (4), as Open3D): the neighbours' SPFH weighted by 1 / d² (the squared
//    distance; Open3D's choice, where the paper writes ω_k = distance), each sub-histogram of
//    that sum scaled to 100, plus the point's own SPFH (so each sub-histogram sums to 200 for a
//    point whose neighbours have neighbours). Neighbours at distance 0 are skipped. A point with
//    no neighbour gets the zero descriptor.
#include <array>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/registration/cloud.hpp"

namespace synthreg::reg {

inline constexpr int kFpfhBins = 33;  ///< 3 sub-histograms × 11 bins
using Fpfh = std::array<double, kFpfhBins>;

struct FpfhOptions {
  double radius = 0.25;  ///< m; the Comparative Evaluation thesis (5 × the 0.05 m voxel, as Open3D's tutorial)
  int max_nn = 100;      ///< nearest neighbours kept within the radius (point itself included)
  int threads = 0;       ///< 0 = all available; never changes the result
};

/// The pair feature (θ, α, φ, |d|) of (p1, n1) → (p2, n2) as above (Open3D's ComputePairFeatures
/// order: θ first); all four 0 for a coincident pair or an undefined frame.
[[nodiscard]] std::array<double, 4> fpfh_pair_feature(const Vec3d& p1, const Vec3d& n1, const Vec3d& p2, const Vec3d& n2);

/// Simplified point feature histograms of every point (the first stage of compute_fpfh).
/// Throws synthreg::Error if the cloud has no normals or the options are invalid.
[[nodiscard]] std::vector<Fpfh> compute_spfh(const Cloud& cloud, const FpfhOptions& options = {});

/// FPFH descriptors of every point, in point order. Deterministic at any thread count.
/// Throws synthreg::Error if the cloud has no normals or the options are invalid.
[[nodiscard]] std::vector<Fpfh> compute_fpfh(const Cloud& cloud, const FpfhOptions& options = {});

/// Unit normals by PCA of the `max_nn` nearest points within `radius` (Open3D's hybrid search,
/// the point included), facing `viewpoint`. Points with fewer than 3 such neighbours get the
/// direction toward the viewpoint (as estimate_normals). Used by the global methods on their
/// own downsampled copies (the Comparative Evaluation thesis: radius 0.1 m = 2 × voxel, max_nn 30).
void estimate_normals_radius(Cloud& cloud, double radius, int max_nn, const Vec3d& viewpoint = Vec3d::Zero(),
                             int threads = 0);

/// How a global method prepares its own copy of each input cloud (the Comparative Evaluation thesis, Open3D's tutorial):
/// voxel downsampling, then radius normals. voxel_size <= 0 uses the input as given (it must then
/// carry normals).
struct FeatureCloudOptions {
  double voxel_size = 0.05;    ///< m
  double normal_radius = 0.1;  ///< m (2 × voxel)
  int normal_max_nn = 30;
};

/// The downsampled copy with fresh normals facing the origin (clouds are in camera coordinates).
[[nodiscard]] Cloud prepare_feature_cloud(const Cloud& cloud, const FeatureCloudOptions& options, int threads = 0);

/// A pair's clouds as a feature method uses them, with their descriptors.
struct FeaturePair {
  Cloud source, target;
  std::vector<Fpfh> source_features, target_features;
};
/// prepare_feature_cloud and compute_fpfh for both clouds, with the checks every feature method
/// makes: enough points before and after downsampling, normals when the input is used as given,
/// at least 3 points per cloud with neighbours within the feature radius. Returns why the pair
/// cannot be matched ("" when it can; `out` is then filled).
[[nodiscard]] std::string prepare_feature_pair(const Cloud& source, const Cloud& target,
                                               const FeatureCloudOptions& cloud_options,
                                               const FpfhOptions& feature_options, int threads, FeaturePair& out);
/// prepare_feature_pair's cloud half (the checks and the downsampled clouds, no descriptors), for
/// a method with its own features (the Open3D peers). Returns why the pair cannot be matched.
[[nodiscard]] std::string prepare_feature_clouds(const Cloud& source, const Cloud& target,
                                                 const FeatureCloudOptions& cloud_options, int threads, Cloud& source_out,
                                                 Cloud& target_out);
/// prepare_feature_pair's descriptor check: "" if at least 3 of a cloud's `total` points have a
/// descriptor (neighbours within `radius`), else why not (`which`: "source" or "target").
[[nodiscard]] std::string check_described(std::size_t described, std::size_t total, const char* which, double radius);

/// Feature correspondences (source index, target index): each source point's nearest target
/// descriptor (L2 summed as nanoflann sums it, four bins at a time; exact; ties to the lower
/// index; found with a KD-tree over the descriptors), and with `mutual` only the pairs that are
/// also each other's nearest the other way (Open3D's mutual filter). Deterministic at any
/// thread count; in source order.
using FeatureMatch = std::pair<std::uint32_t, std::uint32_t>;
[[nodiscard]] std::vector<FeatureMatch> match_features(const std::vector<Fpfh>& source, const std::vector<Fpfh>& target,
                                                       bool mutual, int threads = 0);

}  // namespace synthreg::reg
