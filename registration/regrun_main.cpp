// regrun: run registration methods over a dataset's problems and write results/<method>/
// (DESIGN.md "Problems and results"; docs/regrun.md).
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "synthreg/allocator.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/problems_io.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/depth_refine.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/multiview.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/results_io.hpp"
#include "synthreg/sha256.hpp"
#include "synthreg/shard.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::reg;

namespace {

/// "1,4-7,10" → the ids; throws synthreg::Error on a malformed list.
std::set<std::uint64_t> parse_selection(const std::string& text) {
  std::set<std::uint64_t> ids;
  std::size_t pos = 0;
  const auto number = [&](const std::string& s) -> std::uint64_t {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18)
      throw Error("--problems: '" + s + "' is not a problem id");
    return std::stoull(s);
  };
  while (pos <= text.size()) {
    const std::size_t comma = std::min(text.find(',', pos), text.size());
    const std::string item = text.substr(pos, comma - pos);
    const std::size_t dash = item.find('-');
    if (dash == std::string::npos) {
      ids.insert(number(item));
    } else {
      const std::uint64_t lo = number(item.substr(0, dash)), hi = number(item.substr(dash + 1));
      if (hi < lo) throw Error("--problems: range '" + item + "' is empty");
      if (hi - lo > 10'000'000) throw Error("--problems: range '" + item + "' is too large");
      for (std::uint64_t i = lo; i <= hi; ++i) ids.insert(i);
    }
    pos = comma + 1;
  }
  return ids;
}

std::string json_text(const nlohmann::json& j) { return j.dump(2) + "\n"; }

using ViewCloud = PreparedView;  // a view's cloud or why there is none

class Progress {
 public:
  Progress(bool enabled, std::size_t total) : enabled_(enabled), total_(total) {}
  /// Problems done by an interrupted run (--resume) or a finished method: counted, not run.
  void skip(std::size_t n) { done_ += n; }
  void tick(const std::string& method) {
    const std::size_t done = ++done_;
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    const std::size_t width = 30, filled = total_ ? width * done / total_ : width;
    std::fprintf(stderr, "\r[%s%s] %zu/%zu problems (%s)   ", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total_, method.c_str());
    if (done == total_) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  std::size_t total_;
  std::atomic<std::size_t> done_{0};
  std::mutex mutex_;
};

/// Runs align on its own thread and waits at most `timeout_s` (0 = no limit). A timed-out run is
/// abandoned: it keeps the inputs alive through the shared pointers and its result is dropped;
/// `abandoned` counts them so that main() can exit without waiting for them.
std::atomic<int> abandoned{0};

std::optional<RegistrationResult> align_with_timeout(std::shared_ptr<const Registration> method,
                                                     std::shared_ptr<const Cloud> source, std::shared_ptr<const Cloud> target,
                                                     const Mat4d& guess, double timeout_s) {
  if (!(timeout_s > 0)) return method->align(*source, *target, guess);
  struct Shared {
    std::mutex mutex;
    std::condition_variable done;
    std::optional<RegistrationResult> result;
    std::string error;
    bool finished = false;
  };
  auto shared = std::make_shared<Shared>();
  std::thread worker([shared, method, source, target, guess] {
    std::optional<RegistrationResult> r;
    std::string error;
    try {
      r = method->align(*source, *target, guess);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::lock_guard lock(shared->mutex);
    shared->result = std::move(r);
    shared->error = std::move(error);
    shared->finished = true;
    shared->done.notify_all();
  });
  std::unique_lock lock(shared->mutex);
  const bool finished = shared->done.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return shared->finished; });
  lock.unlock();
  if (!finished) {
    worker.detach();
    ++abandoned;
    return std::nullopt;
  }
  worker.join();
  if (!shared->error.empty()) throw Error(shared->error);
  return shared->result;
}

struct RunOptions {
  fs::path dataset;
  std::vector<std::string> methods;
  fs::path output = "results";
  std::string problems;
  int threads = 0;
  double timeout_s = 0.0;
  std::vector<std::string> params;
  bool multiview = false;
  double fused_voxel = 0.01;
  bool refine_depth = false;
  bool overwrite = false;
  bool resume = false;
  bool quiet = false;
  std::string shard;            ///< --shard I/N | auto (docs/cluster.md); empty = every problem
  std::size_t shard_count = 0;  ///< --shard-count (Kubernetes)
};

/// Writes one method's folder into a temporary sibling and renames it into place. An
/// interruption or a write error while writing removes the temporary folder and leaves any
/// previous folder as it was; so does a previous folder check_output_folder refuses to replace
/// (checked before the run too, and again here: a run can take hours).
void write_method_folder(const fs::path& final_dir, const std::function<void(const fs::path&)>& write, bool overwrite) {
  fs::create_directories(final_dir.parent_path().empty() ? fs::path(".") : final_dir.parent_path());
  const fs::path tmp = final_dir.parent_path() / ("." + final_dir.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    write(tmp);
    check_interrupted();  // the last safe point: after the rename the folder is complete
    check_output_folder(final_dir, OutputFolder::method, overwrite);
  } catch (...) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw;
  }
  if (fs::exists(final_dir)) {
    const fs::path old = final_dir.parent_path() / ("." + final_dir.filename().string() + ".old-" + std::to_string(::getpid()));
    fs::rename(final_dir, old);
    fs::rename(tmp, final_dir);
    fs::remove_all(old);
  } else {
    fs::rename(tmp, final_dir);
  }
}


// ---- The resume journal (docs/regrun.md "Interruption and resume") ---------------------------
// <output>/.partial/<method>/run.json names the run (everything that decides its results);
// <output>/.partial/<method>/NNNNNN.json is problem NNNNNN's (its position in the run's problem
// list) estimate and iterations, written atomically when it finishes. Numbers are stored as
// exact_number text, which reads back to the same double, so a resumed run writes the same bytes.

constexpr int kJournalVersion = 1;

/// The fields of method.json that decide a method's results (what --resume must find unchanged).
nlohmann::json comparable(const nlohmann::json& meta, bool multiview, bool refine_depth) {
  nlohmann::json k = nlohmann::json::object();
  for (const char* f : {"name", "version", "tool", "parameters", "preprocess", "needs", "dataset", "problems", "problem_count", "timeout_s"})
    k[f] = meta.contains(f) ? meta[f] : nlohmann::json();
  if (meta.contains("shard")) k["shard"] = meta["shard"];  // --shard I/N: only in sharded runs' keys
  k["multiview"] = multiview;
  k["refine_depth"] = refine_depth;
  return k;
}

/// "parameters, dataset": the top-level fields in which two run keys differ.
std::string differences(const nlohmann::json& a, const nlohmann::json& b) {
  std::set<std::string> keys;
  for (const auto& [k, v] : a.items()) keys.insert(k);
  for (const auto& [k, v] : b.items()) keys.insert(k);
  std::string out;
  for (const std::string& k : keys) {
    const nlohmann::json va = a.contains(k) ? a[k] : nlohmann::json(), vb = b.contains(k) ? b[k] : nlohmann::json();
    if (va != vb) out += (out.empty() ? "" : ", ") + k;
  }
  return out.empty() ? "format" : out;
}

std::string record_name(std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu.json", index);
  return name;
}

/// The double that `text` (written by exact_number) stands for, if it reads back to the same text.
std::optional<double> exact_value(const nlohmann::json& j) {
  if (!j.is_string()) return std::nullopt;
  const std::string text = j.get<std::string>();
  double x = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
  if (ec != std::errc() || end != text.data() + text.size() || exact_number(x) != text) return std::nullopt;
  return x;
}

std::string record_json(std::size_t index, const Estimate& e, const std::vector<IterationRecord>& iterations) {
  nlohmann::json T = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.push_back(exact_number(e.T_target_source(r, c)));
  nlohmann::json its = nlohmann::json::array();
  for (const IterationRecord& it : iterations) its.push_back({it.iteration, exact_number(it.rmse), exact_number(it.fitness)});
  const nlohmann::json j = {{"index", index},      {"id", e.id},         {"status", e.status},    {"runtime_s", exact_number(e.runtime_s)},
                            {"T_target_source", T}, {"reason", e.reason}, {"iterations", its}};
  return j.dump() + "\n";
}

/// Reads a problem's record; false (the problem is run again) if it is missing, broken or not this problem's.
bool read_record(const fs::path& file, std::size_t index, std::uint64_t id, Estimate& e, std::vector<IterationRecord>& iterations) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("index").get<std::size_t>() != index || j.at("id").get<std::uint64_t>() != id) return false;
    Estimate out;
    out.id = id;
    out.status = j.at("status").get<std::string>();
    out.reason = j.at("reason").get<std::string>();
    const auto runtime = exact_value(j.at("runtime_s"));
    const nlohmann::json& T = j.at("T_target_source");
    if (!runtime || !T.is_array() || T.size() != 12) return false;
    out.runtime_s = *runtime;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        const auto v = exact_value(T[static_cast<std::size_t>(4 * r + c)]);
        if (!v) return false;
        out.T_target_source(r, c) = *v;
      }
    std::vector<IterationRecord> its;
    for (const nlohmann::json& row : j.at("iterations")) {
      const auto rmse = exact_value(row.at(1)), fitness = exact_value(row.at(2));
      if (!rmse || !fitness) return false;
      its.push_back({id, row.at(0).get<int>(), *rmse, *fitness});
    }
    e = std::move(out);
    iterations = std::move(its);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

/// The run key recorded in a journal's run.json; null if there is none or it cannot be read.
nlohmann::json journal_key(const fs::path& journal) {
  std::ifstream in(journal / "run.json", std::ios::binary);
  if (!in) return nullptr;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("format") != "regrun-journal" || j.at("format_version") != kJournalVersion) return nullptr;
    return j.at("run");
  } catch (const std::exception&) {
    return nullptr;
  }
}

std::size_t journal_records(const fs::path& journal) {
  std::size_t n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(journal, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string f = it->path().filename().string();
    n += f != "run.json" && f[0] != '.' && it->path().extension() == ".json";
  }
  return n;
}

/// What a method of this run does: run from scratch, continue its journal, or nothing (its
/// folder is already the complete result of this run; --resume only).
enum class Plan { fresh, resume, finished };

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
  install_interrupt_handlers();
  CLI::App app{"regrun: run registration methods over a dataset's problems and write results/<method>/ "
               "(estimates.csv, iterations.csv, method.json; trajectory.txt and fused.ply with --multiview, depth/ with --refine-depth)."};
  app.set_version_flag("--version", std::string("regrun ") + SYNTHREG_VERSION);
  app.get_formatter()->column_width(38);
  RunOptions opt;
  std::string methods = "icp_p2p,icp_p2l,gicp,color_icp,color6d_icp,ikcp_k1,ikcp_k10";
  bool list_methods = false;
  app.add_option("dataset", opt.dataset, "Dataset folder written by synthgen");
  app.add_option("-m,--methods", methods, "Comma-separated methods (see --list-methods); GLOBAL+LOCAL runs a global method then a local one from its estimate, e.g. ransac+icp_p2l")->capture_default_str();
  app.add_option("-o,--output", opt.output, "Results folder; each method writes <output>/<method>/")->capture_default_str();
  app.add_option("--problems", opt.problems, "Problem ids to run, e.g. 0,3-7 (default: all of problems.csv)");
  app.add_option("-j,--threads", opt.threads, "Threads (0 = all cores); never changes the output")->capture_default_str();
  app.add_option("--timeout", opt.timeout_s, "Per-problem time limit in seconds (0 = none); over it: status timeout")
      ->capture_default_str();
  app.add_option("--param", opt.params, "Method parameter method.key=value (repeatable), e.g. ikcp_k10.sigma_c=0.2");
  app.add_flag("--multiview", opt.multiview,
               "Also merge all views (Algorithm 3: each view registered to the merged cloud) and write trajectory.txt and fused.ply");
  app.add_option("--fused-voxel", opt.fused_voxel, "--multiview: voxel size of fused.ply (every view's depth, refined if asked, at the merged poses), m; 0 = every point")
      ->capture_default_str();
  app.add_flag("--refine-depth", opt.refine_depth,
               "Also refine every view's depth (Algorithm 4, IKCP methods only) and write depth/NNNNNN.png");
  app.add_flag("--overwrite", opt.overwrite,
               "Replace existing results/<method>/ folders (atomically) and discard an interrupted run's journal (<output>/.partial/<method>/): "
               "only empty folders or ones regrun wrote, holding nothing but regrun's files (docs/regrun.md)");
  app.add_flag("--resume", opt.resume,
               "Continue an interrupted run from <output>/.partial/: finished problems are not run again, methods already complete are "
               "kept; refused if the methods' parameters or the dataset differ");
  app.add_flag("--list-methods", list_methods, "List the method names and exit");
  app.add_option("--shard", opt.shard,
                 "Run only shard I/N of the problems (positions p % N == I of the problem list); auto: from Slurm or Kubernetes "
                 "(docs/cluster.md). Merge the shards' results with `regeval merge`");
  app.add_option("--shard-count", opt.shard_count,
                 "The shard count N for --shard auto: Kubernetes; Slurm re-runs of single tasks, the task id then being the "
                 "shard index (else $SYNTHREG_SHARD_COUNT)")
      ->check(CLI::Range(std::size_t{1}, kMaxShardCount));
  app.add_flag("-q,--quiet", opt.quiet, "Print nothing but errors");
  app.footer("Exit codes: 0 ok (per-problem failures are statuses), 1 error (e.g. a file that cannot be written: disk full), 2 bad\n"
             "usage, 130 / 143 interrupted by SIGINT / SIGTERM. Each finished problem is journaled in <output>/.partial/<method>/; an\n"
             "interrupted run leaves no results/<method>/ folder of the method it was running and no temporary folder, only the\n"
             "journal, which --resume continues (the results are then byte-identical to an uninterrupted run's, but for runtime_s).");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "regrun: " << e.what() << "\n" << app.help() << std::flush;
    return 2;
  }
  if (list_methods) {
    for (const std::string& n : registration_names()) std::printf("%s\n", n.c_str());
    return 0;
  }
  if (opt.dataset.empty()) {
    std::cerr << "regrun: a dataset folder is required\n" << app.help() << std::flush;
    return 2;
  }
  if (opt.threads < 0 || opt.timeout_s < 0 || !(opt.fused_voxel >= 0)) {
    std::cerr << "regrun: --threads, --timeout and --fused-voxel must be >= 0\n";
    return 2;
  }
  if (opt.resume && opt.overwrite) {
    std::cerr << "regrun: --resume continues an interrupted run, --overwrite discards it: give one of them\n";
    return 2;
  }

  // Usage checks that need no files: method list, parameter syntax, problem selection.
  std::map<std::string, MethodParams> params;
  std::set<std::uint64_t> selection;
  std::optional<Shard> shard;
  try {
    std::stringstream ss(methods);
    for (std::string m; std::getline(ss, m, ',');) {
      if (m.empty()) continue;
      if (std::find(opt.methods.begin(), opt.methods.end(), m) != opt.methods.end())
        throw Error("--methods names '" + m + "' twice");
      opt.methods.push_back(m);
    }
    if (opt.methods.empty()) throw Error("--methods is empty");
    if (opt.refine_depth)
      for (const std::string& m : opt.methods)
        if (const std::optional<MethodInfo> info = find_method(m); !info || !info->refines_depth)
          throw Error("--refine-depth: method '" + m + "' does not refine depth (only ikcp*)");
    for (const std::string& p : opt.params) {
      const std::size_t dot = p.find('.'), eq = p.find('=');
      if (dot == std::string::npos || eq == std::string::npos || dot == 0 || eq < dot + 2)
        throw Error("--param expects method.key=value, got '" + p + "'");
      const std::string method = p.substr(0, dot);
      if (std::find(opt.methods.begin(), opt.methods.end(), method) == opt.methods.end())
        throw Error("--param '" + p + "': method '" + method + "' is not in --methods");
      params[method][p.substr(dot + 1, eq - dot - 1)] = p.substr(eq + 1);
    }
    if (!opt.problems.empty()) selection = parse_selection(opt.problems);
    if (opt.shard_count > 0 && opt.shard.empty()) throw Error("--shard-count needs --shard auto");
    if (!opt.shard.empty()) {
      shard = parse_shard(opt.shard, opt.shard_count);
      if (opt.multiview || opt.refine_depth)
        throw Error("--shard: --multiview and --refine-depth need every problem of the dataset; run them unsharded");
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "regrun: %s\n", e.what());
    return 2;
  }

  const fs::path journal_root = opt.output / ".partial";
  try {
    // Every method is created (and its parameters checked) before anything runs.
    std::vector<std::shared_ptr<const Registration>> registrations;
    std::vector<ViewPreprocess> preprocess;  // --param method.preprocess.key=value (docs/regrun.md)
    for (const std::string& m : opt.methods) {
      preprocess.push_back(take_view_preprocess(m, params[m]));
      registrations.push_back(make_registration(m, params[m]));
    }

    const Dataset ds = open_dataset(opt.dataset);  // image or scan dataset
    // problems.csv as written, without the reader's view check: a problem naming a view that
    // does not exist becomes that problem's failed status, not an error of the whole run.
    const fs::path problems_csv = ds.root / "problems.csv";
    std::vector<Problem> problems;
    if (fs::exists(problems_csv)) problems = read_problems_csv(problems_csv);
    if (!selection.empty()) {
      std::set<std::uint64_t> present;
      std::vector<Problem> chosen;
      for (const Problem& p : problems)
        if (selection.count(p.id)) {
          chosen.push_back(p);
          present.insert(p.id);
        }
      for (const std::uint64_t id : selection)
        if (!present.count(id)) throw Error("--problems: problem " + std::to_string(id) + " is not in problems.csv");
      problems = std::move(chosen);
    }
    if (problems.empty() && !opt.multiview && !opt.refine_depth)
      throw Error((ds.root / "problems.csv").string() + ": no problems to run");
    // A shard runs the positions p % N == I of the problem list; `regeval merge` interleaves them back.
    const std::size_t all_problems = problems.size();
    if (shard) {
      std::vector<Problem> mine;
      for (std::size_t pi = 0; pi < problems.size(); ++pi)
        if (shard->holds(pi)) mine.push_back(problems[pi]);
      problems = std::move(mine);
    }

    // What each method's method.json says about the run, and the key --resume compares: the
    // method.json fields plus the dataset's dataset.json and problems.csv checksums.
    const std::string dataset_sha = sha256_file(ds.root / "dataset.json");
    const std::string problems_sha = fs::exists(problems_csv) ? sha256_file(problems_csv) : std::string();
    std::vector<nlohmann::json> metas, keys;
    for (std::size_t mi = 0; mi < registrations.size(); ++mi) {
      const std::string& name = opt.methods[mi];
      const CloudNeeds needs = registrations[mi]->needs();
      metas.push_back({{"name", name},
                       {"version", SYNTHREG_VERSION},
                       {"tool", "regrun"},
                       {"parameters", registrations[mi]->parameters()},
                       {"preprocess", preprocess[mi].to_json()},
                       {"needs",
                        {{"normals", needs.normals},
                         {"colors", needs.colors},
                         {"covariances", needs.covariances},
                         {"voxel_size", needs.voxel_size}}},
                       {"dataset",
                        {{"path", fs::absolute(opt.dataset).lexically_normal().string()},
                         {"scene_sha256", ds.scene_sha256},
                         {"sensor", ds.sensor}}},
                       {"problems", opt.problems.empty() ? std::string("all") : opt.problems},
                       {"problem_count", problems.size()},
                       {"timeout_s", opt.timeout_s},
                       {"direction", "estimates map source-camera coordinates into target-camera coordinates"}});
      if (shard)
        metas.back()["shard"] = {{"index", shard->index},
                                 {"count", shard->count},
                                 {"of_problems", all_problems},
                                 {"slicing", "positions p % count == index of the problem list"},
                                 {"dataset_json_sha256", dataset_sha},
                                 {"problems_csv_sha256", problems_sha}};
      nlohmann::json key = comparable(metas.back(), opt.multiview, opt.refine_depth);
      key["dataset"]["dataset_json_sha256"] = dataset_sha;
      key["dataset"]["problems_csv_sha256"] = problems_sha;
      if (opt.multiview) key["fused_voxel"] = exact_number(opt.fused_voxel);
      keys.push_back(std::move(key));
    }

    // Per method: run it, continue its journal (--resume) or keep its finished folder (--resume).
    // Decided for every method before anything runs, so a refusal changes nothing.
    std::vector<Plan> plans;
    for (std::size_t mi = 0; mi < opt.methods.size(); ++mi) {
      const std::string& m = opt.methods[mi];
      const fs::path final_dir = opt.output / m, journal = journal_root / m;
      const bool has_journal = fs::exists(journal), has_final = fs::exists(final_dir);
      if (!opt.resume) {
        if (has_journal && !opt.overwrite)
          throw Error(journal.string() + ": holds an interrupted run of " + m + " (" + std::to_string(journal_records(journal)) +
                      " problems done): continue it with --resume, or discard it with --overwrite");
        if (has_journal) check_output_folder(journal, OutputFolder::journal, true);
        check_output_folder(final_dir, OutputFolder::method, opt.overwrite);
        plans.push_back(Plan::fresh);
      } else if (has_journal) {
        const nlohmann::json recorded = journal_key(journal);
        if (recorded.is_null())
          throw Error((journal / "run.json").string() + ": missing or unreadable, cannot resume (discard the journal with --overwrite)");
        if (recorded != keys[mi])
          throw Error("--resume: " + journal.string() + " is an interrupted run with other settings (differing: " +
                      differences(recorded, keys[mi]) +
                      "); the methods' parameters and the dataset must be those of the interrupted run (--overwrite discards it)");
        check_output_folder(final_dir, OutputFolder::method, true);  // an older complete folder: replaced at the end
        plans.push_back(Plan::resume);
      } else if (has_final) {
        nlohmann::json done;
        try {
          std::ifstream in(final_dir / "method.json", std::ios::binary);
          done = nlohmann::json::parse(in);
        } catch (const std::exception&) {
          throw Error("--resume: " + final_dir.string() + " exists and has no readable method.json (use --overwrite to replace it)");
        }
        const nlohmann::json now = comparable(metas[mi], opt.multiview, opt.refine_depth);
        const nlohmann::json then = comparable(done, done.contains("multiview"), done.contains("refine_depth"));
        if (then != now)
          throw Error("--resume: " + final_dir.string() + " holds the results of a run with other settings (differing: " +
                      differences(then, now) + "); --overwrite replaces it");
        plans.push_back(Plan::finished);
      } else {
        plans.push_back(Plan::fresh);
      }
    }

    std::optional<tbb::global_control> limit;
    if (opt.threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(opt.threads));

    // Views the problems name, read once (the raw measurement cloud is shared by every method).
    std::set<std::size_t> wanted;
    for (const Problem& p : problems) {
      if (p.source < ds.views.size()) wanted.insert(p.source);
      if (p.target < ds.views.size()) wanted.insert(p.target);
    }
    if (opt.multiview || opt.refine_depth)
      for (std::size_t v = 0; v < ds.views.size(); ++v) wanted.insert(v);
    if (std::all_of(plans.begin(), plans.end(), [](Plan p) { return p == Plan::finished; })) wanted.clear();  // nothing to run
    const std::vector<std::size_t> view_list(wanted.begin(), wanted.end());
    std::vector<ViewCloud> raw(ds.views.size());
    tbb::parallel_for(std::size_t{0}, view_list.size(), [&](std::size_t a) {
      check_interrupted();
      ViewCloud& vc = raw[view_list[a]];
      try {
        auto c = std::make_shared<Cloud>(cloud_from_view(ds, view_list[a]));
        if (c->empty()) vc.error = "view " + std::to_string(view_list[a]) + " has no valid depth";
        vc.cloud = std::move(c);
      } catch (const std::exception& e) {
        vc.error = e.what();
      }
    });

    const bool bar = !opt.quiet && ::isatty(STDERR_FILENO);
    Progress progress(bar, problems.size() * registrations.size());
    for (std::size_t mi = 0; mi < registrations.size(); ++mi) {
      check_interrupted();
      const auto& method = registrations[mi];
      const std::string name = opt.methods[mi];
      const fs::path journal = journal_root / name;
      if (plans[mi] == Plan::finished) {
        progress.skip(problems.size());
        if (!opt.quiet) std::printf("%s: complete in %s, kept (--resume)\n", name.c_str(), (opt.output / name).string().c_str());
        continue;
      }
      // The journal: a fresh run starts a new one (an old one is only here with --overwrite).
      if (plans[mi] == Plan::fresh) {
        check_output_folder(journal, OutputFolder::journal, opt.overwrite);
        fs::remove_all(journal);
      }
      fs::create_directories(journal);
      if (plans[mi] == Plan::fresh) {
        try {
          write_file_atomic(journal / "run.json",
                            json_text({{"format", "regrun-journal"}, {"format_version", kJournalVersion}, {"run", keys[mi]}}));
        } catch (...) {
          std::error_code ec;  // a journal without its run.json could not be resumed: none at all
          fs::remove_all(journal, ec);
          fs::remove(journal_root, ec);
          throw;
        }
      }

      std::vector<Estimate> estimates(problems.size());
      std::vector<std::vector<IterationRecord>> iterations(problems.size());
      std::vector<char> done(problems.size(), 0);
      std::size_t resumed = 0;
      if (plans[mi] == Plan::resume) {
        for (std::size_t pi = 0; pi < problems.size(); ++pi)
          if (read_record(journal / record_name(pi), pi, problems[pi].id, estimates[pi], iterations[pi])) done[pi] = 1, ++resumed;
        std::error_code ec;  // records an interrupted write left half-done
        for (fs::directory_iterator it(journal, ec), end; !ec && it != end; it.increment(ec))
          if (it->path().filename().string()[0] == '.') fs::remove(it->path(), ec);
        progress.skip(resumed);
        if (!opt.quiet)
          std::printf("%s: resuming, %zu/%zu problems done by the interrupted run\n", name.c_str(), resumed, problems.size());
      }

      const CloudNeeds needs = method->needs();
      const bool sensor_samples = method_info(name).sensor_samples;  // a composite: its local stage's
      // This method's clouds: prepared once per view, shared by every problem.
      std::vector<ViewCloud> prepared(ds.views.size());
      const bool need_clouds = resumed < problems.size() || opt.multiview;
      if (need_clouds)
        tbb::parallel_for(std::size_t{0}, view_list.size(), [&](std::size_t a) {
          check_interrupted();
          const ViewCloud& in = raw[view_list[a]];
          ViewCloud& out = prepared[view_list[a]];
          if (!in.error.empty()) {
            out.error = in.error;
            return;
          }
          try {
            out.cloud = std::make_shared<Cloud>(prepare_view_cloud(*in.cloud, needs, sensor_samples, preprocess[mi]));
            if (out.cloud->empty()) out.error = "view " + std::to_string(view_list[a]) + ": no points left after preparation";
          } catch (const std::exception& e) {
            out.error = "view " + std::to_string(view_list[a]) + ": " + e.what();
          }
        });

      // Problems in parallel. Each is a safe point for an interruption (Interrupted is no
      // std::exception: the catch below never records it as a failed problem), and each
      // finished problem is journaled before it counts as done.
      tbb::parallel_for(std::size_t{0}, problems.size(), [&](std::size_t pi) {
        if (done[pi]) return;
        check_interrupted();
        const Problem& p = problems[pi];
        Estimate& est = estimates[pi];
        est.id = p.id;
        est.T_target_source = Mat4d::Identity();
        const auto t0 = std::chrono::steady_clock::now();
        try {
          for (const std::size_t v : {p.source, p.target})
            if (v >= ds.views.size())
              throw Error("view " + std::to_string(v) + " does not exist (the dataset has " + std::to_string(ds.views.size()) +
                          " views)");
          for (const std::size_t v : {p.source, p.target})
            if (!prepared[v].error.empty()) throw Error(prepared[v].error);
          const Mat4d guess = p.T_init * ds.T_target_source(p.source, p.target);
          est.T_target_source = guess;
          const std::optional<RegistrationResult> r =
              align_with_timeout(method, prepared[p.source].cloud, prepared[p.target].cloud, guess, opt.timeout_s);
          if (!r) {
            est.status = "timeout";
            est.reason = "over the --timeout of " + exact_number(opt.timeout_s) + " s";
          } else {
            est.status = r->status == "ok" ? "ok" : "failed";
            est.reason = r->reason;
            est.T_target_source = r->T_target_source;
            if (!est.T_target_source.allFinite()) {
              est.status = "failed";
              est.reason = "the method returned a non-finite transform";
              est.T_target_source = guess;
            }
            for (const IterationLog& l : r->log) iterations[pi].push_back({p.id, l.iteration, l.rmse, l.fitness});
          }
        } catch (const std::exception& e) {
          est.status = "failed";
          est.reason = e.what();
        }
        est.runtime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        write_file_atomic(journal / record_name(pi), record_json(pi, est, iterations[pi]));
        progress.tick(name);
      });

      // Multi-view merging and depth refinement (not journaled: redone in full by --resume).
      check_interrupted();
      std::optional<MultiviewResult> merged;
      std::vector<std::vector<float>> refined;
      if (opt.multiview) merged = run_multiview(ds, problems, *method, prepared);
      check_interrupted();
      if (opt.refine_depth) refined = run_depth_refinement(ds, name, params[name], merged);
      check_interrupted();

      std::vector<IterationRecord> all_iterations;
      for (const auto& v : iterations) all_iterations.insert(all_iterations.end(), v.begin(), v.end());
      nlohmann::json meta = metas[mi];
      if (opt.multiview) meta["multiview"] = merged->description;
      if (opt.refine_depth) meta["refine_depth"] = depth_refinement_description(name, params[name], merged.has_value());
      // Every file is a safe point; an interruption or a write error removes the temporary folder.
      write_method_folder(opt.output / name, [&](const fs::path& dir) {
        check_interrupted();
        write_estimates_csv(dir / "estimates.csv", estimates);
        check_interrupted();
        write_iterations_csv(dir / "iterations.csv", all_iterations);
        check_interrupted();
        write_file_checked(dir / "method.json", json_text(meta));
        if (merged) {
          std::vector<StampedPose> poses;
          for (std::size_t v = 0; v < merged->T_world_camera.size(); ++v)
            poses.push_back({static_cast<double>(v), merged->T_world_camera[v]});
          check_interrupted();
          write_tum(dir / "trajectory.txt", poses, "estimated trajectory (regrun --multiview, " + name + "; gauge: view 0 at its initial pose)");
          const Cloud fused = fused_cloud(ds, merged->T_world_camera, refined, opt.fused_voxel);
          PointCloud ply;
          ply.points.reserve(fused.size());
          for (const Vec3d& p : fused.points) ply.points.push_back(p.cast<float>());
          check_interrupted();
          write_ply(dir / "fused.ply", ply);
        }
        if (!refined.empty()) {
          fs::create_directories(dir / "depth");
          for (std::size_t v = 0; v < refined.size(); ++v) {
            std::vector<std::uint16_t> png(refined[v].size(), 0);
            for (std::size_t i = 0; i < png.size(); ++i) {
              const double units = std::round(static_cast<double>(refined[v][i]) * ds.depth_scale);
              png[i] = refined[v][i] > 0.f && units >= 1 && units <= 65535 ? static_cast<std::uint16_t>(units) : 0;
            }
            char file[32];
            std::snprintf(file, sizeof file, "%06zu.png", v);
            check_interrupted();
            write_png_u16(dir / "depth" / file, ds.intrinsics.width, ds.intrinsics.height, 1, png);
          }
        }
      }, opt.overwrite || plans[mi] == Plan::resume);
      // The method's folder is complete: its journal is no longer needed.
      fs::remove_all(journal);
      if (!opt.quiet) {
        std::size_t ok = 0;
        for (const Estimate& e : estimates) ok += e.status == "ok";
        std::printf("%s: %zu/%zu ok -> %s\n", name.c_str(), ok, estimates.size(), (opt.output / name).string().c_str());
      }
    }
    std::error_code ec;
    fs::remove(journal_root, ec);  // only if empty: journals of methods not in this run stay
    std::fflush(stdout);
    if (abandoned > 0) std::_Exit(0);  // timed-out runs still hold threads; their results are not wanted
    return 0;
  } catch (const Interrupted& e) {
    std::fflush(stdout);
    std::error_code ec;
    if (fs::exists(journal_root, ec))
      std::fprintf(stderr, "regrun: %s: the finished problems are kept in %s; continue with --resume\n", e.what().c_str(),
                   journal_root.string().c_str());
    else
      std::fprintf(stderr, "regrun: %s: no results written\n", e.what().c_str());
    std::fflush(stderr);
    if (abandoned > 0) std::_Exit(e.exit_code());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regrun: error: %s\n", e.what());
    std::fflush(stderr);
    if (abandoned > 0) std::_Exit(1);
    return 1;
  }
}
