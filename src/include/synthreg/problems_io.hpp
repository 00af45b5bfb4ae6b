#pragma once
// problems.csv (docs/dataset_format.md "problems.csv"): one registration problem per row. Here in the
// core library because the generator writes it and the registration and evaluation stages read it.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

struct Problem {
  std::uint64_t id = 0;
  std::size_t source = 0;
  std::size_t target = 0;
  double overlap = 0.0;                  ///< fraction of source pixels seen by the target
  Mat4d T_init = Mat4d::Identity();      ///< misplacement, in the target camera frame
  double rot_deg = 0.0;                  ///< angle of T_init's rotation
  double trans_m = 0.0;                  ///< length of T_init's translation
  std::uint64_t seed = 0;
};

/// Sets rot_deg and trans_m from T_init.
void set_magnitudes(Problem& problem);

void write_problems_csv(const std::filesystem::path& path, const std::vector<Problem>& problems);
/// Reads a problems.csv (ours or Fontana-style columns id,source,target,overlap,t1..t12 with
/// optional extras). Throws synthreg::Error naming the file, line and field.
[[nodiscard]] std::vector<Problem> read_problems_csv(const std::filesystem::path& path);

}  // namespace synthreg
