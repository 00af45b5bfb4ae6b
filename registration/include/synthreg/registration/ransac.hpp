#pragma once
// RANSAC over FPFH correspondences, as Open3D's registration_ransac_based_on_feature_matching
// (0.16): 3-point samples of the feature correspondences, a rigid fit per sample (Umeyama
// without scale), cheap checkers (edge length, distance, optionally normals) before scoring,
// a hypothesis scored by its inlier correspondences (fitness = inliers / correspondences, ties
// broken by the lower inlier RMSE), and the confidence-based stop: after a better hypothesis
// with inlier ratio w the run ends at ⌈log(1 − confidence) / log(1 − w³)⌉ samples (Fischler &
// Bolles 1981), at most max_iterations. Unlike Open3D we refit the best hypothesis on all its
// inlier correspondences at the end.
//
// Determinism: sample k's three indices are a pure function of (seed, k) (KeyedRng), samples are
// scored in fixed blocks in parallel and the block's results reduced in sample order, applying
// the stop exactly as a serial run would: the result is the same at any thread count.
#include <cstdint>
#include <memory>
#include <vector>

#include "synthreg/registration/fpfh.hpp"
#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

struct RansacOptions {
  double max_correspondence_distance = 0.15;  ///< m; inlier bound and distance checker (the Comparative Evaluation thesis: 0.15 = 3 × voxel)
  bool mutual_filter = true;                  ///< keep only mutual nearest descriptors (≥ 9 of them, else all)
  double edge_length = 0.9;                   ///< similarity of sample edge lengths; 0 = checker off
  bool distance_check = true;                 ///< every sample pair within max_correspondence_distance after the fit
  double normal_angle_deg = 0.0;              ///< > 0: every sample's normals within this angle after the fit
  int max_iterations = 100000;                ///< samples at most
  double confidence = 0.999;
  std::uint64_t seed = 1;
  int threads = 0;
};

/// Registers `source` onto `target` given their descriptors (one per point) and normals when the
/// normal checker is on. T_target_source of the best hypothesis refit on its inliers; fitness and
/// rmse are the nearest-neighbour ones of the final pose within max_correspondence_distance (as the
/// local methods report them); the log holds one entry per improvement of the best hypothesis
/// (iteration = samples drawn so far) and one for the refit. Never throws: bad input → "failed".
[[nodiscard]] RegistrationResult ransac_on_features(const Cloud& source, const Cloud& target,
                                                    const std::vector<Fpfh>& source_features,
                                                    const std::vector<Fpfh>& target_features, const RansacOptions& options);

/// regrun method `ransac`: prepare_feature_cloud + compute_fpfh on each cloud, then
/// ransac_on_features. Keys (docs/registration.md "Global registration"): voxel_size,
/// normal_radius, normal_max_nn, feature_radius, feature_max_nn, max_correspondence_distance,
/// mutual_filter, edge_length, distance_check, normal_angle_deg, max_iterations, confidence,
/// seed, threads. Ignores T_guess.
[[nodiscard]] std::unique_ptr<Registration> make_ransac(const MethodParams& params);

}  // namespace synthreg::reg
