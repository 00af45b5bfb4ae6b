#pragma once
// Two-stage registration GLOBAL+LOCAL (seed 003's recommended pipeline, e.g. ransac+icp_p2l):
// the global method aligns on its own downsampled copies, ignoring the initial guess, and the
// local method refines from the global estimate on the clouds as given.
#include <memory>
#include <string>

#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

/// Whether `name` is a global method (ransac, fgr when built): one that ignores T_guess and can
/// start a composite.
[[nodiscard]] bool is_global_method(const std::string& name);

/// The composite "GLOBAL+LOCAL". Parameters are keyed by stage: `global.KEY` goes to the global
/// method, `local.KEY` to the local one (e.g. local.max_iterations=30); any other key is an error.
/// Unless `local.coarse_correspondence_distance` is given, a local method with a distance schedule
/// starts it at the global method's max_correspondence_distance (0.15 m for ransac).
/// needs() = the local method's needs plus normals; parameters() = {"global": ..., "local": ...};
/// the log is the global stage's followed by the local stage's (iteration numbers continue);
/// status ok only if both stages are ok (a failed stage's reason is prefixed with its method).
/// Throws synthreg::Error for an unknown or non-global first stage, a global or composite second
/// stage, or a bad key.
[[nodiscard]] std::unique_ptr<Registration> make_composite(const std::string& name, const MethodParams& params);

}  // namespace synthreg::reg
