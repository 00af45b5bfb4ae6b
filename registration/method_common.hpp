#pragma once
// What the built-in methods share besides the solver: reading their key=value parameters over
// a preset, writing them back as JSON, and the factory of each method (for registry.cpp).
// Private to registration/.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"

namespace synthreg::reg {

/// A method-specific numeric parameter: its key, where it lives, and whether it must be an integer.
struct NumericParam {
  std::string key;
  double* value;
  bool integer = false;
};

/// Applies `params` over `preset`: the common options (max_correspondence_distance,
/// max_iterations, translation_tolerance, rotation_tolerance, kernel=none|huber|tukey,
/// kernel_scale, threads, optimizer=gn|lm) and the method's own numeric `extra` keys.
/// Throws synthreg::Error naming `method` for an unknown key or a bad value.
SolverSettings read_settings(const std::string& method, const MethodParams& params, SolverSettings preset,
                             const std::vector<NumericParam>& extra = {});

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
