#pragma once
// Shared by ikcp.cpp (Algorithm 1) and depth_refine.cpp (Algorithm 2): the E-step of IKCP's
// soft matching (docs/ikcp.md "Cost"). Not installed.
#include <cmath>
#include <cstddef>
#include <vector>

#include "synthreg/registration/cloud.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg::ikcp_detail {

/// The target side of the cost: its KD-tree and per-point C_j + P_j (sensor covariance plus the
/// local planar covariance s²(I − n nᵀ)).
struct TargetModel {
  TargetModel(const Cloud& target, const IkcpOptions& options);
  const Cloud& cloud;
  KdTree tree;
  std::vector<Mat3d> covariance;
};

struct Match {
  std::size_t j = 0;
  double w = 0.0;   ///< soft weight w_ij
  Mat3d info;       ///< S_ij⁻¹
  Vec3d e;          ///< x − q_j
  Vec3d info_e;     ///< S_ij⁻¹ e
};

/// Scratch of one thread/chunk.
struct Scratch {
  explicit Scratch(std::size_t k) : index(k), d2(k), log_g(k), matches(k) {}
  std::vector<std::size_t> index;
  std::vector<double> d2;
  std::vector<double> log_g;
  std::vector<Match> matches;
};

/// Soft matches of the transformed source point x (target frame) with transformed source
/// covariance Cs (target frame; zero matrix allowed) and optional colour. Returns the number of
/// matches written to scratch.matches; `nearest_d2` receives the first neighbour's squared
/// distance (infinity if none within the gate).
std::size_t soft_match(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                       double sigma_m2, const IkcpOptions& options, Scratch& scratch, double& nearest_d2);

/// The weighting part of soft_match: scratch.index / scratch.d2 already hold the `found`
/// nearest target points of x, sorted by (squared distance, index).
std::size_t weigh_matches(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                          double sigma_m2, double gate2, const IkcpOptions& options, std::size_t found,
                          Scratch& scratch, double& nearest_d2);

/// As above with an explicit squared gate instead of options.max_correspondence_distance² (pose
/// refinement widens the gate with the annealed σ_m, docs/ikcp.md step 1).
std::size_t soft_match(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                       double sigma_m2, double gate2, const IkcpOptions& options, Scratch& scratch,
                       double& nearest_d2);

}  // namespace synthreg::reg::ikcp_detail
