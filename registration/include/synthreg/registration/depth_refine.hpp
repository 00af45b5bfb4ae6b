#pragma once
// IKCP depth refinement (Algorithm 2) and its multi-view form (Algorithm 4), our reconstruction
// of Choi, Park, Hwang, Sensors 2020: docs/ikcp.md "Depth refinement". Poses are fixed; the
// variables are the measured depths; each pixel has a closed-form 1-D update
//   z* = (Σ_j w_ij gᵀΩ_ij (q_j − t) + ẑ/σ_a²) / (Σ_j w_ij gᵀΩ_ij g + 1/σ_a²),   g = R·ray_z1,
// guarded: skipped when the data curvature Σ w gᵀΩg is below `min_curvature_ratio`/σ_a² (a ray
// grazing the other surface), clamped to |z − ẑ| ≤ κ σ_a(ẑ).
#include <cstdint>
#include <vector>

#include "synthreg/camera.hpp"
#include "synthreg/geometry.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/sensor_noise.hpp"

namespace synthreg::reg {

struct DepthRefineOptions {
  IkcpOptions ikcp;                 ///< k, sigma_c, outlier_mahalanobis, surface_sigma, max_correspondence_distance, threads
  double kappa = 3.0;               ///< clamp |z − ẑ| ≤ κ σ_a(ẑ)
  double min_curvature_ratio = 0.05;
  int iterations = 3;               ///< re-match + update rounds per pass
  int sweeps = 2;                   ///< alternations source ↔ target (pair) or over all views (multi-view)
  int normal_neighbours = 20;       ///< kNN for the other cloud's normals
  double gate = 0.02;               ///< m; max_correspondence_distance used while refining (poses are already refined)
};

/// One RGB-D view as depth refinement sees it.
struct DepthView {
  std::vector<float> measured;      ///< ẑ, metres, 0 = none (never changed)
  std::vector<float> depth;         ///< current estimate, starts as `measured`
  std::vector<Vec3f> color;         ///< linear RGB per pixel (empty = none)
  Mat4d T_world_camera = Mat4d::Identity();
};

/// Reads the options from method parameters (the IKCP keys plus kappa, min_curvature_ratio,
/// depth_iterations, depth_sweeps, normal_neighbours, depth_gate). Throws on unknown keys.
[[nodiscard]] DepthRefineOptions depth_refine_options(const std::string& method, const MethodParams& params);
[[nodiscard]] nlohmann::json depth_refine_parameters(const DepthRefineOptions& options);

/// Algorithm 2 core: one pass of `options.iterations` updates of `view.depth` against `others`
/// (a cloud in the world frame with covariances, normals and colours as the options need).
/// Returns the number of pixels updated in the last iteration. Deterministic at any thread count.
std::size_t refine_view_depth(DepthView& view, const Cloud& others, const PinholeIntrinsics& k, const DepthNoise& noise,
                              const DepthRefineOptions& options);

/// The cloud of a view's current depth in the world frame, with sensor covariances (from the
/// measured depth), kNN-PCA normals oriented to the camera and colours: what the other views
/// are refined against.
[[nodiscard]] Cloud depth_view_cloud(const DepthView& view, const PinholeIntrinsics& k, const DepthNoise& noise,
                                     const DepthRefineOptions& options);

/// Algorithm 2 on a pair (source and target refined alternately) and Algorithm 4 on any number
/// of views (each view refined against the union of the others, `sweeps` rounds).
void refine_depths(std::vector<DepthView>& views, const PinholeIntrinsics& k, const DepthNoise& noise,
                   const DepthRefineOptions& options);

/// Normals by PCA of the k nearest neighbours, oriented toward `viewpoint`. Zero for < 3 neighbours.
[[nodiscard]] std::vector<Vec3d> knn_normals(const std::vector<Vec3d>& points, int k, const Vec3d& viewpoint, int threads);

}  // namespace synthreg::reg
