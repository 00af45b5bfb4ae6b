// What regrun is asked to do (run.hpp): the method list, their parameters, the problem
// selection, option checks, and each method's plan from what the output folder holds.
#include <algorithm>
#include <fstream>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/registration/journal.hpp"
#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/run.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {

std::vector<std::string> parse_method_list(const std::string& text) {
  std::vector<std::string> methods;
  std::stringstream ss(text);
  for (std::string m; std::getline(ss, m, ',');) {
    if (m.empty()) continue;
    if (std::find(methods.begin(), methods.end(), m) != methods.end()) throw Error("--methods names '" + m + "' twice");
    methods.push_back(m);
  }
  if (methods.empty()) throw Error("--methods is empty");
  return methods;
}

std::map<std::string, MethodParams> parse_method_params(const std::vector<std::string>& items,
                                                        const std::vector<std::string>& methods) {
  std::map<std::string, MethodParams> params;
  for (const std::string& p : items) {
    const std::size_t dot = p.find('.'), eq = p.find('=');
    if (dot == std::string::npos || eq == std::string::npos || dot == 0 || eq < dot + 2)
      throw Error("--param expects method.key=value, got '" + p + "'");
    const std::string method = p.substr(0, dot);
    if (std::find(methods.begin(), methods.end(), method) == methods.end())
      throw Error("--param '" + p + "': method '" + method + "' is not in --methods");
    params[method][p.substr(dot + 1, eq - dot - 1)] = p.substr(eq + 1);
  }
  return params;
}

void check_run_options(const RunOptions& o) {
  if (o.threads < 0 || o.timeout_s < 0 || !(o.fused_voxel >= 0))
    throw Error("--threads, --timeout and --fused-voxel must be >= 0");
  if (o.resume && o.overwrite)
    throw Error("--resume continues an interrupted run, --overwrite discards it: give one of them");
  if (o.methods.empty()) throw Error("--methods is empty");
  if (o.refine_depth)
    for (const std::string& m : o.methods)
      if (const std::optional<MethodInfo> info = find_method(m); !info || !info->refines_depth)
        throw Error("--refine-depth: method '" + m + "' does not refine depth (only ikcp*)");
  if (o.shard && (o.multiview || o.refine_depth))
    throw Error("--shard: --multiview and --refine-depth need every problem of the dataset; run them unsharded");
}

namespace {

/// --resume and a complete folder: kept if it is this run's result, else refused.
MethodPlan plan_finished(const RunOptions& o, const fs::path& final_dir, const nlohmann::json& method_json) {
  nlohmann::json done;
  try {
    std::ifstream in(final_dir / "method.json", std::ios::binary);
    done = nlohmann::json::parse(in);
  } catch (const std::exception&) {
    throw Error("--resume: " + final_dir.string() + " exists and has no readable method.json (use --overwrite to replace it)");
  }
  const nlohmann::json now = run_key(method_json, o.multiview, o.refine_depth);
  const nlohmann::json then = run_key(done, done.contains("multiview"), done.contains("refine_depth"));
  if (then != now)
    throw Error("--resume: " + final_dir.string() + " holds the results of a run with other settings (differing: " +
                run_key_differences(then, now) + "); --overwrite replaces it");
  return MethodPlan::finished;
}

}  // namespace

MethodPlan plan_method(const RunOptions& o, const std::string& m, const nlohmann::json& method_json, const nlohmann::json& key) {
  const fs::path final_dir = o.output / m;
  const Journal journal(o.output / ".partial" / m);
  const bool has_journal = fs::exists(journal.dir()), has_final = fs::exists(final_dir);
  if (!o.resume) {
    if (has_journal && !o.overwrite)
      throw Error(journal.dir().string() + ": holds an interrupted run of " + m + " (" + std::to_string(journal.records()) +
                  " problems done): continue it with --resume, or discard it with --overwrite");
    if (has_journal) check_output_folder(journal.dir(), OutputFolder::journal, true);
    check_output_folder(final_dir, OutputFolder::method, o.overwrite);
    return MethodPlan::fresh;
  }
  if (has_journal) {
    const nlohmann::json recorded = journal.key();
    if (recorded.is_null())
      throw Error((journal.dir() / "run.json").string() + ": missing or unreadable, cannot resume (discard the journal with --overwrite)");
    if (recorded != key)
      throw Error("--resume: " + journal.dir().string() + " is an interrupted run with other settings (differing: " +
                  run_key_differences(recorded, key) +
                  "); the methods' parameters and the dataset must be those of the interrupted run (--overwrite discards it)");
    check_output_folder(final_dir, OutputFolder::method, true);  // an older complete folder: replaced at the end
    return MethodPlan::resume;
  }
  if (has_final) return plan_finished(o, final_dir, method_json);
  return MethodPlan::fresh;
}

}  // namespace synthreg::reg
