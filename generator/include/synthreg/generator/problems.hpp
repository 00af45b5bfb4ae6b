#pragma once
// Registration problems (docs/dataset_format.md "problems.csv"): view pairs with controlled overlap
// and initial misplacement. A problem registers source view i onto target view j; T_init is the
// misplacement applied to the source after it is put at its true place in the target frame, so
// a method starts from T_init · T_gt and reports its full source→target estimate.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/problems_io.hpp"

namespace synthreg {

struct ProblemSpec {
  /// thesis: the Comparative Evaluation thesis — translation U[-t_hi, t_hi] per axis, angle U[rot_lo, rot_hi] about a
  ///         uniformly random axis, rotation about the target camera's origin;
  /// fontana: |t| ~ U[t_lo, t_hi] and angle ~ U[rot_lo, rot_hi], directions and axes uniform
  ///         on the sphere, rotation about the source centroid (Fontana et al. 2021, without
  ///         their non-uniform inclination quirk);
  /// grid:   every rotation magnitude × every translation magnitude in the lists, for every
  ///         pair, random directions; overlap is binned by the evaluator.
  std::string protocol = "thesis";
  double min_overlap = 0.3;
  double max_overlap = 1.0;
  int perturbations = 1;  ///< per pair (thesis, fontana)
  double t_lo = 0.0, t_hi = 0.5;
  double rot_lo_deg = 0.0, rot_hi_deg = 60.0;
  std::vector<double> grid_rot_deg = {0, 5, 10, 20, 30, 45, 60};
  std::vector<double> grid_trans_m = {0.0, 0.1, 0.25, 0.5};
  std::filesystem::path from;  ///< re-use this problems.csv instead of sampling
  /// Reads --protocol defaults: fontana's local bounds are t in [0, 1] m, angle in [0, 30] deg.
  void apply_protocol_defaults();
  void validate() const;
};


/// Samples problems. `overlap[s * n + t]` is the overlap of source s with target t;
/// `centroid_target[s * n + t]` is the source's exact-point centroid in target coordinates
/// (needed by fontana). Random numbers: KeyedRng(seed, 0, kProblems) at the problem id.
[[nodiscard]] std::vector<Problem> make_problems(const ProblemSpec& spec, std::size_t views,
                                                 const std::vector<double>& overlap,
                                                 const std::vector<Vec3d>& centroid_target, std::uint64_t seed);

}  // namespace synthreg
