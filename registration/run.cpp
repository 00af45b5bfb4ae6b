// run_methods (run.hpp): plan every method, then per method prepare its clouds, run its
// problems (journaled), merge views / refine depth if asked, and write its folder.
#include "synthreg/dataset_identity.hpp"
#include "synthreg/problem_selection.hpp"
#include "synthreg/registration/run.hpp"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>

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
#include "synthreg/registration/journal.hpp"
#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/multiview.hpp"
#include "synthreg/results_io.hpp"
#include "synthreg/sha256.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {

namespace {

using ViewCloud = PreparedView;  // a view's cloud or why there is none

/// Runs align on its own thread and waits at most `timeout_s` (0 = no limit). A timed-out run is
/// abandoned: it keeps the inputs alive through the shared pointers and its result is dropped;
/// `abandoned` counts them (abandoned_alignments()).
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

/// One method of the run: what it is, what its method.json says and what it does.
struct MethodRun {
  std::string name;
  std::shared_ptr<const Registration> method;
  MethodParams params;  ///< without the preprocess.* keys (those are in `preprocess`)
  ViewPreprocess preprocess;
  nlohmann::json meta;  ///< method.json before the multiview / refine_depth fields
  nlohmann::json key;   ///< the journal's run key
  MethodPlan plan = MethodPlan::fresh;
};

/// What every method of the run shares.
struct RunContext {
  const RunOptions& options;
  const RunEvents& events;
  Dataset dataset;
  DatasetIdentity identity;            ///< method.json: the results travel with it
  std::vector<Problem> problems;
  std::vector<std::size_t> view_list;  ///< the views the run reads
  std::vector<ViewCloud> raw;          ///< per view: its measurement cloud (view_list only)
  std::size_t total = 0;               ///< problems × methods, for progress
  std::atomic<std::size_t> done{0};
};

void message(const RunEvents& events, const std::string& line) {
  if (events.message) events.message(line);
}

/// problems.csv as written, without the reader's view check (a problem naming a view that does
/// not exist becomes that problem's failed status), narrowed to the selection and the shard.
/// `all` is the count before sharding.
std::vector<Problem> run_problems(const Dataset& ds, const RunOptions& o, std::size_t& all) {
  const fs::path problems_csv = ds.root / "problems.csv";
  std::vector<Problem> problems;
  if (fs::exists(problems_csv)) problems = read_problems_csv(problems_csv);
  if (!o.selection.empty()) {
    std::vector<std::uint64_t> absent;
    problems = select_problems(problems, o.selection, std::nullopt, &absent);
    if (!absent.empty()) throw Error("--problems: problem " + std::to_string(absent.front()) + " is not in problems.csv");
  }
  if (problems.empty() && !o.multiview && !o.refine_depth) throw Error((ds.root / "problems.csv").string() + ": no problems to run");
  // A shard runs the positions p % N == I of the problem list; `regeval merge` interleaves them back.
  all = problems.size();
  if (o.shard) problems = select_problems(problems, {}, o.shard);
  return problems;
}

/// What a method's method.json says about the run, and the key --resume compares: the
/// method.json fields plus the dataset's dataset.json and problems.csv checksums.
void describe(MethodRun& m, const RunContext& c, std::size_t all_problems) {
  const RunOptions& o = c.options;
  const fs::path problems_csv = c.dataset.root / "problems.csv";
  const std::string dataset_sha = sha256_file(c.dataset.root / "dataset.json");
  const std::string problems_sha = fs::exists(problems_csv) ? sha256_file(problems_csv) : std::string();
  const CloudNeeds needs = m.method->needs();
  m.meta = {{"name", m.name},
            {"version", SYNTHREG_VERSION},
            {"tool", "regrun"},
            {"parameters", m.method->parameters()},
            {"preprocess", m.preprocess.to_json()},
            {"needs",
             {{"normals", needs.normals}, {"colors", needs.colors}, {"covariances", needs.covariances}, {"voxel_size", needs.voxel_size}}},
            {"dataset",
             {{"path", fs::absolute(o.dataset).lexically_normal().string()},
              {"scene_sha256", c.dataset.scene_sha256},
              {"sensor", c.dataset.sensor},
              {"identity", c.identity.to_json()}}},
            {"problems", o.problems.empty() ? std::string("all") : o.problems},
            {"problem_count", c.problems.size()},
            {"timeout_s", o.timeout_s},
            {"direction", "estimates map source-camera coordinates into target-camera coordinates"}};
  if (o.shard)
    m.meta["shard"] = {{"index", o.shard->index},
                       {"count", o.shard->count},
                       {"of_problems", all_problems},
                       {"slicing", "positions p % count == index of the problem list"},
                       {"dataset_json_sha256", dataset_sha},
                       {"problems_csv_sha256", problems_sha}};
  m.key = run_key(m.meta, o.multiview, o.refine_depth);
  m.key["dataset"]["dataset_json_sha256"] = dataset_sha;
  m.key["dataset"]["problems_csv_sha256"] = problems_sha;
  if (o.multiview) m.key["fused_voxel"] = exact_number(o.fused_voxel);
}

/// The views the problems name (every view for multiview / refine_depth; none if nothing runs),
/// read once: the raw measurement cloud is shared by every method.
void read_views(RunContext& c, bool nothing_to_run) {
  std::set<std::size_t> wanted;
  const std::size_t n = c.dataset.views.size();
  for (const Problem& p : c.problems) {
    if (p.source < n) wanted.insert(p.source);
    if (p.target < n) wanted.insert(p.target);
  }
  if (c.options.multiview || c.options.refine_depth)
    for (std::size_t v = 0; v < n; ++v) wanted.insert(v);
  if (nothing_to_run) wanted.clear();
  c.view_list.assign(wanted.begin(), wanted.end());
  c.raw.assign(n, {});
  tbb::parallel_for(std::size_t{0}, c.view_list.size(), [&](std::size_t a) {
    check_interrupted();
    ViewCloud& vc = c.raw[c.view_list[a]];
    try {
      auto cloud = std::make_shared<Cloud>(cloud_from_view(c.dataset, c.view_list[a]));
      if (cloud->empty()) vc.error = "view " + std::to_string(c.view_list[a]) + " has no valid depth";
      vc.cloud = std::move(cloud);
    } catch (const std::exception& e) {
      vc.error = e.what();
    }
  });
}

/// A method's clouds: prepared once per view (as the method table and needs() say), shared by
/// every problem.
std::vector<ViewCloud> prepare_views(const RunContext& c, const MethodRun& m) {
  const CloudNeeds needs = m.method->needs();
  const bool sensor_samples = method_info(m.name).sensor_samples;  // a composite: its local stage's
  std::vector<ViewCloud> prepared(c.dataset.views.size());
  tbb::parallel_for(std::size_t{0}, c.view_list.size(), [&](std::size_t a) {
    check_interrupted();
    const std::size_t v = c.view_list[a];
    const ViewCloud& in = c.raw[v];
    ViewCloud& out = prepared[v];
    if (!in.error.empty()) {
      out.error = in.error;
      return;
    }
    try {
      out.cloud = std::make_shared<Cloud>(prepare_view_cloud(*in.cloud, needs, sensor_samples, m.preprocess));
      if (out.cloud->empty()) out.error = "view " + std::to_string(v) + ": no points left after preparation";
    } catch (const std::exception& e) {
      out.error = "view " + std::to_string(v) + ": " + e.what();
    }
  });
  return prepared;
}

/// One problem: its estimate (status ok / failed / timeout) and iteration log.
void run_problem(const RunContext& c, const MethodRun& m, const std::vector<ViewCloud>& prepared, const Problem& p,
                 Estimate& est, std::vector<IterationRecord>& iterations) {
  const Dataset& ds = c.dataset;
  est.id = p.id;
  est.T_target_source = Mat4d::Identity();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    for (const std::size_t v : {p.source, p.target})
      if (v >= ds.views.size())
        throw Error("view " + std::to_string(v) + " does not exist (the dataset has " + std::to_string(ds.views.size()) + " views)");
    for (const std::size_t v : {p.source, p.target})
      if (!prepared[v].error.empty()) throw Error(prepared[v].error);
    const Mat4d guess = p.T_init * ds.T_target_source(p.source, p.target);
    est.T_target_source = guess;
    const std::optional<RegistrationResult> r =
        align_with_timeout(m.method, prepared[p.source].cloud, prepared[p.target].cloud, guess, c.options.timeout_s);
    if (!r) {
      est.status = EstimateStatus::timeout;
      est.reason = "over the --timeout of " + exact_number(c.options.timeout_s) + " s";
    } else {
      est.status = r->status == Status::ok ? EstimateStatus::ok : EstimateStatus::failed;
      est.reason = r->reason;
      est.T_target_source = r->T_target_source;
      if (!est.T_target_source.allFinite()) {
        est.status = EstimateStatus::failed;
        est.reason = "the method returned a non-finite transform";
        est.T_target_source = guess;
      }
      for (const IterationLog& l : r->log) iterations.push_back({p.id, l.iteration, l.rmse, l.fitness});
    }
  } catch (const std::exception& e) {
    est.status = EstimateStatus::failed;
    est.reason = e.what();
  }
  est.runtime_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// A method's results: per problem, in the run's problem order.
struct MethodResults {
  std::vector<Estimate> estimates;
  std::vector<std::vector<IterationRecord>> iterations;
  std::optional<MultiviewResult> merged;
  std::vector<std::vector<float>> refined;
};

void tick(RunContext& c, const std::string& method) {
  const std::size_t done = ++c.done;
  if (c.events.progress) c.events.progress(done, c.total, method);
}

/// The method's journal, started (fresh) or read back (resume); marks the problems it holds.
std::size_t open_journal(RunContext& c, const MethodRun& m, const Journal& journal, MethodResults& r, std::vector<char>& done) {
  if (m.plan == MethodPlan::fresh) {
    check_output_folder(journal.dir(), OutputFolder::journal, c.options.overwrite);
    journal.start(m.key);  // an old journal is only here with --overwrite
    return 0;
  }
  std::size_t resumed = 0;
  for (std::size_t pi = 0; pi < c.problems.size(); ++pi)
    if (journal.read(pi, c.problems[pi].id, r.estimates[pi], r.iterations[pi])) done[pi] = 1, ++resumed;
  journal.remove_partial_writes();
  c.done += resumed;
  message(c.events, m.name + ": resuming, " + std::to_string(resumed) + "/" + std::to_string(c.problems.size()) +
                        " problems done by the interrupted run");
  return resumed;
}

/// Runs a method's problems (those its journal does not hold) and, if asked, merges the views
/// and refines depth (not journaled: redone in full by a resumed run).
MethodResults run_method(RunContext& c, const MethodRun& m, const Journal& journal) {
  MethodResults r;
  r.estimates.resize(c.problems.size());
  r.iterations.resize(c.problems.size());
  std::vector<char> done(c.problems.size(), 0);
  const std::size_t resumed = open_journal(c, m, journal, r, done);
  std::vector<ViewCloud> prepared(c.dataset.views.size());
  if (resumed < c.problems.size() || c.options.multiview) prepared = prepare_views(c, m);
  // Problems in parallel. Each is a safe point for an interruption (Interrupted is no
  // std::exception: run_problem never records it as a failed problem), and each finished
  // problem is journaled before it counts as done. An interruption (or a write error) is not
  // thrown through parallel_for: TBB's cancellation would reach the methods' own parallel loops
  // in the problems still running, which would then end early with a wrong result ("no
  // correspondences") and be journaled as if finished. The problems running finish; no new
  // one starts; the first exception is rethrown after the loop.
  std::mutex first_mutex;
  std::exception_ptr first;
  std::atomic<bool> stop{false};
  tbb::parallel_for(std::size_t{0}, c.problems.size(), [&](std::size_t pi) {
    if (done[pi] || stop) return;
    try {
      check_interrupted();
      run_problem(c, m, prepared, c.problems[pi], r.estimates[pi], r.iterations[pi]);
      journal.write(pi, r.estimates[pi], r.iterations[pi]);
      tick(c, m.name);
    } catch (...) {
      std::lock_guard lock(first_mutex);
      if (!first) first = std::current_exception();
      stop = true;
    }
  });
  if (first) std::rethrow_exception(first);
  check_interrupted();
  if (c.options.multiview) r.merged = run_multiview(c.dataset, c.problems, *m.method, prepared);
  check_interrupted();
  if (c.options.refine_depth) r.refined = run_depth_refinement(c.dataset, m.name, m.params, r.merged);
  check_interrupted();
  return r;
}

/// trajectory.txt and fused.ply of a multi-view run.
void write_multiview(const RunContext& c, const MethodRun& m, const MethodResults& r, const fs::path& dir) {
  std::vector<StampedPose> poses;
  for (std::size_t v = 0; v < r.merged->T_world_camera.size(); ++v) poses.push_back({static_cast<double>(v), r.merged->T_world_camera[v]});
  check_interrupted();
  write_tum(dir / "trajectory.txt", poses, "estimated trajectory (regrun --multiview, " + m.name + "; gauge: view 0 at its initial pose)");
  const Cloud fused = fused_cloud(c.dataset, r.merged->T_world_camera, r.refined, c.options.fused_voxel);
  PointCloud ply;
  ply.points.reserve(fused.size());
  for (const Vec3d& p : fused.points) ply.points.push_back(p.cast<float>());
  check_interrupted();
  write_ply(dir / "fused.ply", ply);
}

/// depth/NNNNNN.png of a depth-refining run, in the dataset's depth units.
void write_refined_depth(const Dataset& ds, const std::vector<std::vector<float>>& refined, const fs::path& dir) {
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

/// The method's folder; every file is a safe point, and an interruption or a write error
/// removes the temporary folder.
void write_results(const RunContext& c, const MethodRun& m, const MethodResults& r) {
  std::vector<IterationRecord> all_iterations;
  for (const auto& v : r.iterations) all_iterations.insert(all_iterations.end(), v.begin(), v.end());
  nlohmann::json meta = m.meta;
  if (c.options.multiview) meta["multiview"] = r.merged->description;
  if (c.options.refine_depth) meta["refine_depth"] = depth_refinement_description(m.name, m.params, r.merged.has_value());
  write_method_folder(c.options.output / m.name, [&](const fs::path& dir) {
    check_interrupted();
    write_estimates_csv(dir / "estimates.csv", r.estimates);
    check_interrupted();
    write_iterations_csv(dir / "iterations.csv", all_iterations);
    check_interrupted();
    write_file_checked(dir / "method.json", meta.dump(2) + "\n");
    if (r.merged) write_multiview(c, m, r, dir);
    if (!r.refined.empty()) write_refined_depth(c.dataset, r.refined, dir);
  }, c.options.overwrite || m.plan == MethodPlan::resume);
}

/// Every method created (its parameters checked), described and planned before anything runs,
/// so that a refusal changes nothing.
std::vector<MethodRun> plan_run(RunContext& c) {
  const RunOptions& o = c.options;
  std::vector<MethodRun> runs;
  for (const std::string& name : o.methods) {
    MethodRun m;
    m.name = name;
    const auto it = o.params.find(name);
    if (it != o.params.end()) m.params = it->second;
    m.preprocess = take_view_preprocess(name, m.params);  // --param method.preprocess.key=value (docs/regrun.md)
    m.method = make_registration(name, m.params);
    runs.push_back(std::move(m));
  }
  c.dataset = open_dataset(o.dataset);  // image or scan dataset
  c.identity = dataset_identity(c.dataset);
  std::size_t all_problems = 0;
  c.problems = run_problems(c.dataset, o, all_problems);
  for (MethodRun& m : runs) describe(m, c, all_problems);
  for (MethodRun& m : runs) m.plan = plan_method(o, m.name, m.meta, m.key);
  return runs;
}

}  // namespace

void run_methods(const RunOptions& options, const RunEvents& events) {
  check_run_options(options);
  RunContext c{options, events, {}, {}, {}, {}, {}, 0, {}};
  std::vector<MethodRun> runs = plan_run(c);
  std::optional<tbb::global_control> limit;
  if (options.threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));
  read_views(c, std::all_of(runs.begin(), runs.end(), [](const MethodRun& m) { return m.plan == MethodPlan::finished; }));
  c.total = c.problems.size() * runs.size();
  const fs::path journal_root = options.output / ".partial";
  for (const MethodRun& m : runs) {
    check_interrupted();
    if (m.plan == MethodPlan::finished) {
      c.done += c.problems.size();
      message(events, m.name + ": complete in " + (options.output / m.name).string() + ", kept (--resume)");
      continue;
    }
    const Journal journal(journal_root / m.name);
    const MethodResults r = run_method(c, m, journal);
    write_results(c, m, r);
    fs::remove_all(journal.dir());  // the method's folder is complete: its journal is no longer needed
    std::size_t ok = 0;
    for (const Estimate& e : r.estimates) ok += e.status == EstimateStatus::ok;
    message(events, m.name + ": " + std::to_string(ok) + "/" + std::to_string(r.estimates.size()) + " ok -> " +
                        (options.output / m.name).string());
  }
  std::error_code ec;
  fs::remove(journal_root, ec);  // only if empty: journals of methods not in this run stay
}

int abandoned_alignments() { return abandoned.load(); }

}  // namespace synthreg::reg
