#pragma once
// What a registration method writes into results/<method>/ (docs/regrun.md),
// and what regeval reads. Writers here; tolerant readers (a broken row becomes an
// invalid_output row with its reason, never an exception) live beside them.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

/// A problem's outcome in a results file. Text only where files are read and written
/// (status_name, parse_status).
enum class EstimateStatus {
  ok,
  failed,
  timeout,         ///< over regrun's --timeout
  oom,             ///< out of memory (outside tools' results)
  invalid_output,  ///< a row (or estimate) that could not be used, with the reason
  missing,         ///< regeval: a problem without a row (never in estimates.csv)
};
/// "ok", "failed", "timeout", "oom", "invalid_output", "missing".
[[nodiscard]] const char* status_name(EstimateStatus status);
/// The status an estimates.csv row names (any but "missing"); nullopt for other text.
[[nodiscard]] std::optional<EstimateStatus> parse_status(const std::string& text);
inline std::ostream& operator<<(std::ostream& os, EstimateStatus s) { return os << status_name(s); }  // test messages

/// One row of estimates.csv.
struct Estimate {
  std::uint64_t id = 0;
  EstimateStatus status = EstimateStatus::ok;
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

/// A problem with a results file that could not be tied to one row (a bad header, a row
/// without a readable id). `line` is 1-based, 0 for the whole file.
struct ReadIssue {
  std::size_t line = 0;
  std::string message;
};

struct EstimatesFile {
  /// One entry per data row with a readable id. A broken row (wrong column count, a field that
  /// is not a finite number, an unknown status) is kept with status invalid_output and the
  /// reason "line N: ...", never thrown.
  std::vector<Estimate> rows;
  std::vector<std::size_t> lines;  ///< rows[k] came from line lines[k]
  std::vector<ReadIssue> issues;
};

/// Tolerant reader of estimates.csv: columns are found by the header's names (id, status,
/// runtime_s, t00..t23 required; others such as reason are optional). Throws synthreg::Error
/// only if the file cannot be opened.
[[nodiscard]] EstimatesFile read_estimates_csv(const std::filesystem::path& path);

struct IterationsFile {
  std::vector<IterationRecord> rows;  ///< rows that parsed; the rest are issues
  std::vector<ReadIssue> issues;
};
/// Tolerant reader of iterations.csv (id,iteration,rmse,fitness). Throws only if it cannot open.
[[nodiscard]] IterationsFile read_iterations_csv(const std::filesystem::path& path);

}  // namespace synthreg
