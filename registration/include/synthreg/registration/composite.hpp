#pragma once
// Two-stage registration GLOBAL+LOCAL (the Comparative Evaluation thesis's recommended pipeline, e.g. ransac+icp_p2l):
// the global method aligns on its own downsampled copies, ignoring the initial guess, and the
// local method refines from the global estimate on the clouds as given.
#include <memory>
#include <string>

#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

/// The composite `name` ("GLOBAL+LOCAL") of the methods `global` and `local` (their table
/// entries: the stages are made by their factories). Parameters are keyed by stage: `global.KEY`
/// goes to the global method, `local.KEY` to the local one (e.g. local.max_iterations=30); any
/// other key is an error. Unless `local.coarse_correspondence_distance` is given, a local method
/// with a distance schedule (MethodInfo::schedule) starts it at the global method's inlier
/// distance (ransac's max_correspondence_distance, 0.15 m; fgr's fitness_distance).
/// needs() = the local method's needs plus normals; parameters() = {"global": ..., "local": ...};
/// the log is the global stage's followed by the local stage's (iteration numbers continue);
/// status ok only if both stages are ok (a failed stage's reason is prefixed with its method).
/// Throws synthreg::Error if `global` is not a global method or `local` not a local one, or for a
/// bad key.
[[nodiscard]] std::unique_ptr<Registration> make_composite(const std::string& name, const MethodInfo& global,
                                                           const MethodInfo& local, const MethodParams& params);

}  // namespace synthreg::reg
