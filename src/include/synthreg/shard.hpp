#pragma once
// Shards: one slice of a job split across machines (docs/cluster.md). synthgen renders the views
// i with i % count == index; regrun runs the problems at positions p % count == index of its
// problem list. `--shard I/N` names the slice; `--shard auto` reads it from a Slurm job array or
// a Kubernetes Indexed Job.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>

namespace synthreg {

struct Shard {
  std::size_t index = 0;  ///< 0-based, < count
  std::size_t count = 1;
  [[nodiscard]] bool holds(std::size_t position) const { return position % count == index; }
  /// "I/N".
  [[nodiscard]] std::string text() const;
};

/// Reads an environment variable; nullopt when unset. Tests pass their own.
using EnvLookup = std::function<std::optional<std::string>(const std::string& name)>;
/// The process environment.
[[nodiscard]] std::optional<std::string> process_env(const std::string& name);

/// The largest shard count (`--shard-count`, `--shard I/N`): nine digits.
inline constexpr std::size_t kMaxShardCount = 999999999;

/// Parses `--shard` text: "I/N" (0 <= I < N) or "auto". `count` is `--shard-count` (0 = not given;
/// at most kMaxShardCount). auto under Slurm: with a count (`count`, else $SYNTHREG_SHARD_COUNT)
/// SLURM_ARRAY_TASK_ID of that count (a re-run of single tasks, `sbatch --array=5`); without,
/// SLURM_ARRAY_TASK_ID − SLURM_ARRAY_TASK_MIN (0 if unset) of SLURM_ARRAY_TASK_COUNT, refusing a
/// stepped array (SLURM_ARRAY_TASK_STEP ≠ 1) and a list array (MAX − MIN + 1 ≠ COUNT). auto under
/// Kubernetes: JOB_COMPLETION_INDEX of `count` or $SYNTHREG_SHARD_COUNT (it gives only the index).
/// An explicit "I/N" and a given `count` must agree.
/// Throws synthreg::Error on malformed text or missing / inconsistent environment (the CLIs: bad usage).
[[nodiscard]] Shard parse_shard(const std::string& text, std::size_t count, const EnvLookup& env = process_env);

/// Merges (synthgen merge, regeval merge): "0, 1, 4 (and 7 more)", the indices below `count` that
/// are not keys of `present`, at most 20 named; `count` comes from an editable file and may be huge.
[[nodiscard]] std::string missing_shard_list(const std::map<std::size_t, std::size_t>& present, std::size_t count);

/// A folder for comparing: absolute, symlinks resolved (as far as it exists), no trailing separator.
[[nodiscard]] std::filesystem::path resolved_folder(const std::filesystem::path& p);

/// `p` is `ancestor` or lies inside it (both as resolved_folder gives them).
[[nodiscard]] bool is_same_or_inside(const std::filesystem::path& p, const std::filesystem::path& ancestor);

}  // namespace synthreg
