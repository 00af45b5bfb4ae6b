#pragma once
// What the built-in methods share besides the solver: reading their key=value parameters over
// a preset, writing them back as JSON, and the factory of each method (for method_table.cpp).
// Private to registration/.
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

/// A method-specific parameter for read_settings: its key, its type (a finite number, an integer
/// in [lo, hi], a 0/1 flag) and where it lives.
struct NumericParam {
  std::string key;
  double* real = nullptr;
  int* integer = nullptr;
  bool* flag = nullptr;
  int lo = 0, hi = 0;
};
[[nodiscard]] inline NumericParam real_param(std::string key, double* value) { return {std::move(key), value, nullptr, nullptr}; }
[[nodiscard]] inline NumericParam int_param(std::string key, int* value, int lo, int hi) {
  return {std::move(key), nullptr, value, nullptr, lo, hi};
}
[[nodiscard]] inline NumericParam flag_param(std::string key, bool* value) { return {std::move(key), nullptr, nullptr, value}; }

/// Applies `params` over `preset`: the common options (max_correspondence_distance,
/// max_iterations, translation_tolerance, rotation_tolerance, kernel=none|huber|tukey,
/// kernel_scale, threads, optimizer=gn|lm) and the method's own typed `extra` keys.
/// Throws synthreg::Error naming `method` for an unknown key or a bad value.
SolverSettings read_settings(const std::string& method, const MethodParams& params, SolverSettings preset,
                             const std::vector<NumericParam>& extra = {});

/// Coarse-to-fine schedule of the correspondence distance (docs/registration.md
/// "Correspondence-distance schedule"). Stage k matches within d_k = max(coarse · factor^k, fine),
/// fine = max_correspondence_distance; the last stage is the one at `fine`. Each stage runs the
/// method's own iteration (up to max_iterations, stopping on the increment tolerances) from the
/// previous stage's pose. coarse <= fine means one stage at `fine` (Open3D's single-distance ICP).
struct DistanceSchedule {
  double coarse = 0.15;  ///< m; the Comparative Evaluation thesis's correspondence distance (docs/registration.md: why not 0.5)
  double factor = 0.5;  ///< d_{k+1} / d_k
};

/// The schedule's keys (coarse_correspondence_distance, distance_factor_per_stage) for read_settings' `extra`.
[[nodiscard]] std::vector<NumericParam> schedule_params(DistanceSchedule& schedule);
/// Checks the schedule read by read_settings; throws synthreg::Error naming `method`.
void check_schedule(const std::string& method, const DistanceSchedule& schedule);
/// Writes the schedule's keys into a method's parameter JSON.
void schedule_json(const DistanceSchedule& schedule, nlohmann::json& j);
/// The stage distances, coarse to fine; the last is `fine`.
[[nodiscard]] std::vector<double> stage_distances(const DistanceSchedule& schedule, double fine);

/// One stage of a method: align from `T_guess` with `settings` (whose
/// max_correspondence_distance is the stage's) and `stage` (0 = coarsest, `last` = final).
using StageFunction =
    std::function<RegistrationResult(const SolverSettings& settings, const Mat4d& T_guess, std::size_t stage, bool last)>;

/// Runs `run_stage` over the schedule's stages. The log runs on across stages (iteration numbers
/// continue), `iterations` is the total; status, converged, rmse and fitness are the last stage's.
/// A stage that fails before the last is skipped (its pose is not used: e.g. no correspondences
/// at that distance), so the last stage decides the status.
[[nodiscard]] RegistrationResult run_schedule(const SolverSettings& settings, const DistanceSchedule& schedule,
                                              const Mat4d& T_guess, const StageFunction& run_stage);

/// The common options as written to method.json.
[[nodiscard]] nlohmann::json settings_json(const SolverSettings& settings);

/// A failed result with its reason (for checks before the solver runs).
[[nodiscard]] RegistrationResult failed_result(const Mat4d& T_guess, std::string reason);

/// The transform's rotation and translation, for factor code.
inline Mat3d rotation_of(const Mat4d& T) { return T.topLeftCorner<3, 3>(); }
inline Vec3d translation_of(const Mat4d& T) { return T.topRightCorner<3, 1>(); }

std::unique_ptr<Registration> make_icp_p2p(const MethodParams& params);
std::unique_ptr<Registration> make_icp_p2l(const MethodParams& params);
std::unique_ptr<Registration> make_gicp(const MethodParams& params);
std::unique_ptr<Registration> make_color_icp(const MethodParams& params);
std::unique_ptr<Registration> make_color6d_icp(const MethodParams& params);
std::unique_ptr<Registration> make_color6d_gicp(const MethodParams& params);
std::unique_ptr<Registration> make_multiscale_icp(const MethodParams& params);

}  // namespace synthreg::reg
