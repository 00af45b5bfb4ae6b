#pragma once
// What a registration method writes into results/<method>/ (DESIGN.md "Problems and results"),
// and what regeval reads. Writers here; tolerant readers (a broken row becomes an
// invalid_output row with its reason, never an exception) live beside them.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

/// One row of estimates.csv.
struct Estimate {
  std::uint64_t id = 0;
  std::string status = "ok";       ///< ok | failed | timeout | invalid_output
  double runtime_s = 0.0;
  Mat4d T_target_source = Mat4d::Identity();  ///< the full estimate, source camera → target camera
  std::string reason;              ///< why status is not ok (written as a trailing column)
};

/// One row of iterations.csv: the state after an iteration of one problem.
struct IterationRecord {
  std::uint64_t id = 0;
  int iteration = 0;
  double rmse = 0.0;       ///< over the current inlier correspondences, metres
  double fitness = 0.0;    ///< inlier correspondences / source points
};

/// Writes `id,status,runtime_s,t00..t23,reason` with a header comment naming the direction.
/// Numbers are written so that they read back exactly.
void write_estimates_csv(const std::filesystem::path& path, const std::vector<Estimate>& estimates);
void write_iterations_csv(const std::filesystem::path& path, const std::vector<IterationRecord>& iterations);

}  // namespace synthreg
