#include "synthreg/results_io.hpp"

#include <fstream>

#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg {

namespace {

// A reason may not break the CSV: commas and line breaks become spaces.
std::string csv_safe(std::string text) {
  for (char& c : text)
    if (c == ',' || c == '\n' || c == '\r') c = ' ';
  return text;
}

}  // namespace

void write_estimates_csv(const std::filesystem::path& path, const std::vector<Estimate>& estimates) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << "# estimates: t00..t23 is the row-major 3x4 of the full estimated source->target transform\n"
         "# (source-camera coordinates into target-camera coordinates), not a correction of the initial guess\n"
         "id,status,runtime_s,t00,t01,t02,t03,t10,t11,t12,t13,t20,t21,t22,t23,reason\n";
  for (const Estimate& e : estimates) {
    std::string row = std::to_string(e.id) + "," + e.status + "," + exact_number(e.runtime_s);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) row.append(",").append(exact_number(e.T_target_source(r, c)));
    row.append(",").append(csv_safe(e.reason));
    out << row << '\n';
  }
  if (!out) throw Error(path.string() + ": write failed");
}

void write_iterations_csv(const std::filesystem::path& path, const std::vector<IterationRecord>& iterations) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << "id,iteration,rmse,fitness\n";
  for (const IterationRecord& r : iterations)
    out << r.id << ',' << r.iteration << ',' << exact_number(r.rmse) << ',' << exact_number(r.fitness) << '\n';
  if (!out) throw Error(path.string() + ": write failed");
}

}  // namespace synthreg
