#pragma once
// IKCP: iterative K-closest-point registration with colour-supported soft matching and
// anisotropic sensor covariances — our reconstruction of Choi, Park, Hwang, Sensors 2020
// (Algorithm 1, pose refinement). The formulation and every constant: docs/ikcp.md.
#include <memory>
#include <string>
#include <vector>

#include "synthreg/registration/cloud.hpp"
#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

struct IkcpOptions {
  int k = 10;                            ///< neighbours per source point
  double sigma_c = 0.1;                  ///< colour std (linear RGB); <= 0: colour term off (σ_c → ∞)
  double outlier_mahalanobis = 3.0;      ///< outlier density = exp(−τ²/2); <= 0: no outlier component
  double surface_sigma = 0.01;           ///< m; in-plane std of the target's local planar covariance; 0 = off
  bool anneal = true;                    ///< add the EM misalignment variance σ_m² I to S_ij
  double anneal_rate = 0.7;              ///< σ_m ≥ σ_0·rate^iteration (deterministic annealing floor); 0 = EM only
  double max_correspondence_distance = 0.1;  ///< m; the gate's floor: max(this, τ σ_m), see docs/ikcp.md step 1
  double max_gate = 0.3;                 ///< m; the annealed gate's ceiling (capture range; docs/ikcp.md step 1)
  /// Over-relaxation of the EM iteration (docs/ikcp.md step 5); 0 = plain Gauss–Newton steps.
  double overrelax_max = 10.0;
  int max_iterations = 120;  // annealing from a 10° start; plain EM (overrelax_max=0) creeps and needs them all
  double translation_tolerance = 1e-7;   ///< m (tight: under annealing a small step is not yet convergence)
  double rotation_tolerance = 1e-7;      ///< rad
  double voxel_size = 0.02;              ///< m; what regrun downsamples to before align (0 = none)
  int threads = 0;                       ///< 0 = all available
};

/// One E-step's soft matches of one source point: up to K target indices with weights w_ij
/// (the outlier component takes the rest of the unit mass).
struct SoftMatch {
  std::size_t count = 0;
  std::vector<std::size_t> target;  ///< K entries, first `count` used
  std::vector<double> weight;
};

/// Algorithm 1. Source needs covariances (and colours if sigma_c > 0); target needs covariances,
/// normals if surface_sigma > 0, colours if sigma_c > 0. Failed status (never a throw) for
/// degenerate input. Deterministic at any thread count.
[[nodiscard]] RegistrationResult ikcp_align(const Cloud& source, const Cloud& target, const Mat4d& T_guess,
                                            const IkcpOptions& options);

/// Reads options from key=value parameters over the defaults for `name` (ikcp_k1/_k5/_k10 set k).
[[nodiscard]] IkcpOptions ikcp_options(const std::string& name, const MethodParams& params);
[[nodiscard]] nlohmann::json ikcp_parameters(const IkcpOptions& options);

/// The Registration wrapper, for names ikcp_k1, ikcp_k5, ikcp_k10 or any "ikcp*" with param k.
[[nodiscard]] std::unique_ptr<Registration> make_ikcp(const std::string& name, const MethodParams& params);

}  // namespace synthreg::reg
