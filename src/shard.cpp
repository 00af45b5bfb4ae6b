#include "synthreg/shard.hpp"

#include <cstdlib>

#include "synthreg/error.hpp"

namespace synthreg {

namespace {

std::size_t parse_count(const std::string& what, const std::string& text) {
  if (text.empty() || text.size() > 9 || text.find_first_not_of("0123456789") != std::string::npos)
    throw Error(what + ": '" + text + "' is not a non-negative integer (at most " + std::to_string(kMaxShardCount) + ")");
  return static_cast<std::size_t>(std::stoull(text));
}

Shard checked(Shard s, const std::string& what) {
  if (s.count == 0) throw Error(what + ": the shard count must be at least 1");
  if (s.count > kMaxShardCount)
    throw Error(what + ": the shard count " + std::to_string(s.count) + " is above " + std::to_string(kMaxShardCount));
  if (s.index >= s.count)
    throw Error(what + ": shard index " + std::to_string(s.index) + " is not below the shard count " + std::to_string(s.count));
  return s;
}

}  // namespace

std::string Shard::text() const { return std::to_string(index) + "/" + std::to_string(count); }

std::optional<std::string> process_env(const std::string& name) {
  if (const char* v = std::getenv(name.c_str())) return std::string(v);
  return std::nullopt;
}

Shard parse_shard(const std::string& text, std::size_t count, const EnvLookup& env) {
  if (count > kMaxShardCount)
    throw Error("--shard-count " + std::to_string(count) + " is above " + std::to_string(kMaxShardCount));
  if (text != "auto") {
    const auto slash = text.find('/');
    if (slash == std::string::npos) throw Error("--shard: expected I/N (e.g. 2/7) or auto, got '" + text + "'");
    const Shard s = checked({parse_count("--shard", text.substr(0, slash)), parse_count("--shard", text.substr(slash + 1))}, "--shard");
    if (count != 0 && count != s.count)
      throw Error("--shard " + text + " and --shard-count " + std::to_string(count) + " disagree");
    return s;
  }
  const auto slurm_id = env("SLURM_ARRAY_TASK_ID");
  const auto k8s_index = env("JOB_COMPLETION_INDEX");
  if (slurm_id && k8s_index)
    throw Error("--shard auto: both SLURM_ARRAY_TASK_ID and JOB_COMPLETION_INDEX are set; give --shard I/N");
  // The count given by the user (--shard-count, else $SYNTHREG_SHARD_COUNT); 0 = none.
  const auto given_count = [&]() -> std::size_t {
    if (count != 0) return count;
    const auto env_count = env("SYNTHREG_SHARD_COUNT");
    return env_count ? parse_count("SYNTHREG_SHARD_COUNT", *env_count) : 0;
  };
  if (slurm_id) {
    const std::string what = "--shard auto (Slurm)";
    const std::size_t id = parse_count("SLURM_ARRAY_TASK_ID", *slurm_id);
    if (const std::size_t n = given_count(); n != 0) {
      // A given count: the task id is the shard index, whatever the array's extent. This is how
      // a single failed task is re-run (`sbatch --array=5`: MIN 5, COUNT 1), docs/cluster.md.
      // N tasks whose ids are all below N start at 0: a whole array of N from MIN > 0 is a mistake.
      const auto task_count = env("SLURM_ARRAY_TASK_COUNT");
      const auto min_text = env("SLURM_ARRAY_TASK_MIN");
      if (task_count && min_text && *task_count == std::to_string(n) && *min_text != "0")
        throw Error(what + ": with a shard count the task ids are the shard indices, but this array of " + *task_count +
                    " tasks starts at " + *min_text + ": use --array=0-" + std::to_string(n - 1));
      return checked({id, n}, what + " with shard count " + std::to_string(n) + " (the task id is the shard index)");
    }
    const auto task_count = env("SLURM_ARRAY_TASK_COUNT");
    if (!task_count) throw Error(what + ": SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not");
    if (const auto step = env("SLURM_ARRAY_TASK_STEP"); step && *step != "1")
      throw Error(what + ": SLURM_ARRAY_TASK_STEP is " + *step + "; shards need a contiguous array (--array=0-N-1)");
    const auto min_text = env("SLURM_ARRAY_TASK_MIN");
    const std::size_t min = min_text ? parse_count("SLURM_ARRAY_TASK_MIN", *min_text) : 0;
    if (id < min) throw Error(what + ": SLURM_ARRAY_TASK_ID " + *slurm_id + " is below SLURM_ARRAY_TASK_MIN " + *min_text);
    const std::size_t n = parse_count("SLURM_ARRAY_TASK_COUNT", *task_count);
    // A list array (--array=0,2,5) has COUNT 3 but ids up to 5: not the contiguous range 0..N-1.
    if (const auto max_text = env("SLURM_ARRAY_TASK_MAX")) {
      const std::size_t max = parse_count("SLURM_ARRAY_TASK_MAX", *max_text);
      if (max < min || max - min + 1 != n)
        throw Error(what + ": SLURM_ARRAY_TASK_MIN " + std::to_string(min) + " .. MAX " + *max_text + " is not " + *task_count +
                    " contiguous tasks (a list array?); shards need --array=0-N-1, or give --shard-count N to use the task id "
                    "as the shard index");
    }
    // One task of id > 0 is a re-run (`sbatch --array=5`), not a one-shard run: as 0/1 it would
    // render everything. (Re-runs of several tasks cannot be told from a shifted array: docs/cluster.md.)
    if (n == 1 && id != 0)
      throw Error(what + ": a one-task array with SLURM_ARRAY_TASK_ID " + *slurm_id +
                  " looks like a re-run of one shard: give --shard-count N (or SYNTHREG_SHARD_COUNT) to make the task id the "
                  "shard index, or --shard I/N");
    return checked({id - min, n}, what);
  }
  if (k8s_index) {
    const std::string what = "--shard auto (Kubernetes)";
    const std::size_t n = given_count();
    if (n == 0)
      throw Error(what + ": JOB_COMPLETION_INDEX is set but not the shard count: give --shard-count N or set "
                  "SYNTHREG_SHARD_COUNT to the Job's completions");
    return checked({parse_count("JOB_COMPLETION_INDEX", *k8s_index), n}, what);
  }
  throw Error("--shard auto: neither SLURM_ARRAY_TASK_ID (Slurm job array) nor JOB_COMPLETION_INDEX (Kubernetes Indexed Job) is set");
}

std::string missing_shard_list(const std::map<std::size_t, std::size_t>& present, std::size_t count) {
  constexpr std::size_t kMaxListed = 20;
  std::string out;
  std::size_t listed = 0;
  for (std::size_t i = 0; i < count && listed < kMaxListed; ++i)
    if (!present.count(i)) {
      out += (out.empty() ? "" : ", ") + std::to_string(i);
      ++listed;
    }
  const std::size_t missing = count - present.size();
  if (missing > listed) out += " (and " + std::to_string(missing - listed) + " more)";
  return out;
}

std::filesystem::path resolved_folder(const std::filesystem::path& p) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path out = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) out = fs::absolute(p);
  out = out.lexically_normal();
  while (!out.has_filename() && out.has_relative_path()) out = out.parent_path();
  return out;
}

bool is_same_or_inside(const std::filesystem::path& p, const std::filesystem::path& ancestor) {
  auto a = ancestor.begin();
  for (auto it = p.begin(); it != p.end() && a != ancestor.end(); ++it, ++a)
    if (*it != *a) return false;
  return a == ancestor.end();
}

}  // namespace synthreg
