#pragma once
// Fast Global Registration (Zhou, Park, Koltun 2016) on FPFH correspondences: regrun method `fgr`
// (registration/fgr.cpp; docs/registration.md "Global registration"). Ignores T_guess.
#include <memory>

#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

/// Keys: voxel_size, normal_radius, normal_max_nn, feature_radius, feature_max_nn (as ransac),
/// max_correspondence_distance (δ: μ stops at δ²), fitness_distance (reported fitness / RMSE only),
/// division_factor, iterations, mutual_filter, tuple_test, tuple_scale, max_tuples, seed, threads.
[[nodiscard]] std::unique_ptr<Registration> make_fgr(const MethodParams& params);

}  // namespace synthreg::reg
