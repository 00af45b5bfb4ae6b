#pragma once
// regrun as a library: run registration methods over a dataset's problems and write
// <output>/<method>/ (estimates.csv, iterations.csv, method.json; trajectory.txt and fused.ply
// with multiview, depth/ with refine_depth), journaling every finished problem so that an
// interrupted run can be resumed (journal.hpp; docs/regrun.md). The regrun tool parses its
// command line into RunOptions and calls run_methods; the fixture library and bindings can call
// the same code. Nothing here prints: what a user would see comes back through RunEvents.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/problem_selection.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/shard.hpp"

namespace synthreg::reg {

struct RunOptions {
  std::filesystem::path dataset;
  std::vector<std::string> methods;              ///< run in this order, each once
  std::map<std::string, MethodParams> params;    ///< per method (key=value, preprocess.* included)
  std::filesystem::path output = "results";
  std::string problems;                          ///< the selection as given ("" = all; recorded in method.json)
  std::set<std::uint64_t> selection;             ///< parse_problem_selection(problems)
  int threads = 0;                               ///< 0 = all cores; never changes the output
  double timeout_s = 0.0;                        ///< per problem; 0 = none; over it: status timeout
  bool multiview = false;
  double fused_voxel = 0.01;                     ///< m; multiview's fused.ply (0 = every point)
  bool refine_depth = false;
  bool overwrite = false;
  bool resume = false;
  std::optional<Shard> shard;                    ///< only the positions p % count == index
};

/// What a run reports as it goes (each may be empty). Called from worker threads: progress
/// concurrently, so it must be thread-safe.
struct RunEvents {
  std::function<void(const std::string& line)> message;  ///< one line, e.g. "gicp: 12/12 ok -> results/gicp"
  std::function<void(std::size_t done, std::size_t total, const std::string& method)> progress;
};

/// "a,b,,c" → {a, b, c}; throws synthreg::Error for a method named twice or an empty list.
[[nodiscard]] std::vector<std::string> parse_method_list(const std::string& text);
/// --param method.key=value items → per-method parameters; throws synthreg::Error for a malformed
/// item or a method not in `methods`.
[[nodiscard]] std::map<std::string, MethodParams> parse_method_params(const std::vector<std::string>& items,
                                                                      const std::vector<std::string>& methods);
/// Throws synthreg::Error for option combinations that can never run (before any file is read):
/// refine_depth with a method that does not refine depth, shard with multiview or refine_depth,
/// resume with overwrite, negative threads / timeout / fused_voxel.
void check_run_options(const RunOptions& options);

/// What a method of a run does: run from scratch, continue its journal, or nothing (its folder
/// is already the complete result of this run; resume only).
enum class MethodPlan { fresh, resume, finished };

/// Decides method `method`'s plan from what <output> holds: its journal (<output>/.partial/<method>,
/// whose run key must equal `key` to resume) and its folder (whose method.json must match
/// `method_json` to be kept). Throws synthreg::Error, changing nothing, for a journal without
/// resume or overwrite, a journal or folder of other settings, or a folder regrun did not write.
[[nodiscard]] MethodPlan plan_method(const RunOptions& options, const std::string& method, const nlohmann::json& method_json,
                                     const nlohmann::json& key);

/// Runs every method of `options` (all are created, and their parameters checked, and every plan
/// decided before anything runs). Throws synthreg::Error (bad parameters, a dataset that cannot
/// be read, a refused folder, a write error) or synthreg::Interrupted (the journal is kept).
void run_methods(const RunOptions& options, const RunEvents& events = {});

/// Alignments abandoned by a timeout that still hold a thread: a process should then end with
/// std::_Exit rather than wait for them.
[[nodiscard]] int abandoned_alignments();

}  // namespace synthreg::reg
