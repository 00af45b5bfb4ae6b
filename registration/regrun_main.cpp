// regrun: run registration methods over a dataset's problems and write results/<method>/
// (DESIGN.md "Problems and results"; docs/regrun.md).
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <atomic>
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

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/problems_io.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/depth_refine.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/registration/multiview.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/results_io.hpp"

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
  bool quiet = false;
};

/// Writes one method's folder into a temporary sibling and renames it into place.
void write_method_folder(const fs::path& final_dir, const std::function<void(const fs::path&)>& write, bool overwrite) {
  if (fs::exists(final_dir) && !overwrite)
    throw Error(final_dir.string() + ": exists (use --overwrite to replace it)");
  fs::create_directories(final_dir.parent_path().empty() ? fs::path(".") : final_dir.parent_path());
  const fs::path tmp = final_dir.parent_path() / ("." + final_dir.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  try {
    write(tmp);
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

}  // namespace

int main(int argc, char** argv) {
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
  app.add_flag("--overwrite", opt.overwrite, "Replace existing results/<method>/ folders (atomically)");
  app.add_flag("--list-methods", list_methods, "List the method names and exit");
  app.add_flag("-q,--quiet", opt.quiet, "Print nothing but errors");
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

  // Usage checks that need no files: method list, parameter syntax, problem selection.
  std::map<std::string, MethodParams> params;
  std::set<std::uint64_t> selection;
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
        if (m.rfind("ikcp", 0) != 0) throw Error("--refine-depth: method '" + m + "' does not refine depth (only ikcp*)");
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
  } catch (const Error& e) {
    std::fprintf(stderr, "regrun: %s\n", e.what());
    return 2;
  }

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
    for (const std::string& m : opt.methods)
      if (fs::exists(opt.output / m) && !opt.overwrite)
        throw Error((opt.output / m).string() + ": exists (use --overwrite to replace it)");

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
    const std::vector<std::size_t> view_list(wanted.begin(), wanted.end());
    std::vector<ViewCloud> raw(ds.views.size());
    tbb::parallel_for(std::size_t{0}, view_list.size(), [&](std::size_t a) {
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
      const auto& method = registrations[mi];
      const std::string name = opt.methods[mi];
      const CloudNeeds needs = method->needs();
      // This method's clouds: prepared once per view, shared by every problem.
      std::vector<ViewCloud> prepared(ds.views.size());
      tbb::parallel_for(std::size_t{0}, view_list.size(), [&](std::size_t a) {
        const ViewCloud& in = raw[view_list[a]];
        ViewCloud& out = prepared[view_list[a]];
        if (!in.error.empty()) {
          out.error = in.error;
          return;
        }
        try {
          // A GLOBAL+LOCAL composite prepares the clouds its local stage wants (the global stage downsamples its own copy).
          const std::string stage = name.substr(name.find('+') == std::string::npos ? 0 : name.find('+') + 1);
          out.cloud = std::make_shared<Cloud>(prepare_view_cloud(*in.cloud, needs, stage.rfind("ikcp", 0) == 0, preprocess[mi]));
          if (out.cloud->empty()) out.error = "view " + std::to_string(view_list[a]) + ": no points left after preparation";
        } catch (const std::exception& e) {
          out.error = "view " + std::to_string(view_list[a]) + ": " + e.what();
        }
      });

      std::vector<Estimate> estimates(problems.size());
      std::vector<std::vector<IterationRecord>> iterations(problems.size());
      tbb::parallel_for(std::size_t{0}, problems.size(), [&](std::size_t pi) {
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
        progress.tick(name);
      });

      // Multi-view merging and depth refinement.
      std::optional<MultiviewResult> merged;
      std::vector<std::vector<float>> refined;
      if (opt.multiview) merged = run_multiview(ds, problems, *method, prepared);
      if (opt.refine_depth) refined = run_depth_refinement(ds, name, params[name], merged);

      std::vector<IterationRecord> all_iterations;
      for (const auto& v : iterations) all_iterations.insert(all_iterations.end(), v.begin(), v.end());
      nlohmann::json meta = {{"name", name},
                             {"version", SYNTHREG_VERSION},
                             {"tool", "regrun"},
                             {"parameters", method->parameters()},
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
                             {"direction", "estimates map source-camera coordinates into target-camera coordinates"}};
      if (opt.multiview) meta["multiview"] = merged->description;
      if (opt.refine_depth) meta["refine_depth"] = depth_refinement_description(name, params[name], merged.has_value());
      write_method_folder(opt.output / name, [&](const fs::path& dir) {
        write_estimates_csv(dir / "estimates.csv", estimates);
        write_iterations_csv(dir / "iterations.csv", all_iterations);
        std::ofstream(dir / "method.json", std::ios::binary) << json_text(meta);
        if (merged) {
          std::vector<StampedPose> poses;
          for (std::size_t v = 0; v < merged->T_world_camera.size(); ++v)
            poses.push_back({static_cast<double>(v), merged->T_world_camera[v]});
          write_tum(dir / "trajectory.txt", poses, "estimated trajectory (regrun --multiview, " + name + "; gauge: view 0 at its initial pose)");
          const Cloud fused = fused_cloud(ds, merged->T_world_camera, refined, opt.fused_voxel);
          PointCloud ply;
          ply.points.reserve(fused.size());
          for (const Vec3d& p : fused.points) ply.points.push_back(p.cast<float>());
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
            write_png_u16(dir / "depth" / file, ds.intrinsics.width, ds.intrinsics.height, 1, png);
          }
        }
      }, opt.overwrite);
      if (!opt.quiet) {
        std::size_t ok = 0;
        for (const Estimate& e : estimates) ok += e.status == "ok";
        std::printf("%s: %zu/%zu ok -> %s\n", name.c_str(), ok, estimates.size(), (opt.output / name).string().c_str());
      }
    }
    std::fflush(stdout);
    if (abandoned > 0) std::_Exit(0);  // timed-out runs still hold threads; their results are not wanted
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regrun: error: %s\n", e.what());
    std::fflush(stderr);
    if (abandoned > 0) std::_Exit(1);
    return 1;
  }
}
