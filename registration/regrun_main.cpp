// regrun: run registration methods over a dataset's problems and write results/<method>/
// (docs/regrun.md). The command line becomes RunOptions; registration/run.cpp does the run.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>
#include <string>

#include "synthreg/cli_numbers.hpp"
#include "synthreg/allocator.hpp"
#include "synthreg/error.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/run.hpp"
#include "synthreg/shard.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::reg;

namespace {

/// The command line as given (run.hpp's RunOptions is what it becomes).
struct CommandLine {
  RunOptions run;
  std::string methods = "icp_p2p,icp_p2l,gicp,color_icp,color6d_icp,ikcp_k1,ikcp_k10";
  std::vector<std::string> params;
  std::string shard;            ///< --shard I/N | auto (docs/cluster.md); empty = every problem
  std::size_t shard_count = 0;  ///< --shard-count (Kubernetes)
  bool list_methods = false;
  bool quiet = false;
};

/// The progress bar on stderr (a terminal only).
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled) {}
  void show(std::size_t done, std::size_t total, const std::string& method) {
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    const std::size_t width = 30, filled = total ? width * done / total : width;
    std::fprintf(stderr, "\r[%s%s] %zu/%zu problems (%s)   ", std::string(filled, '#').c_str(),
                 std::string(width - filled, ' ').c_str(), done, total, method.c_str());
    if (done == total) std::fprintf(stderr, "\n");
    std::fflush(stderr);
  }

 private:
  bool enabled_;
  std::mutex mutex_;
};

void add_options(CLI::App& app, CommandLine& cl) {
  RunOptions& opt = cl.run;
  std::string& methods = cl.methods;
  app.add_option("dataset", opt.dataset, "Dataset folder written by synthgen");
  app.add_option("-m,--methods", methods, "Comma-separated methods (see --list-methods); GLOBAL+LOCAL runs a global method then a local one from its estimate, e.g. ransac+icp_p2l")->capture_default_str();
  app.add_option("-o,--output", opt.output, "Results folder; each method writes <output>/<method>/")->capture_default_str();
  app.add_option("--problems", opt.problems, "Problem ids to run, e.g. 0,3-7 (default: all of problems.csv)");
  app.add_option("-j,--threads", opt.threads, "Threads (0 = all cores); never changes the output")->capture_default_str();
  app.add_option("--timeout", opt.timeout_s, "Per-problem time limit in seconds (0 = none); over it: status timeout")
      ->capture_default_str();
  app.add_option("--param", cl.params, "Method parameter method.key=value (repeatable), e.g. ikcp_k10.sigma_c=0.2");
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
  app.add_flag("--list-methods", cl.list_methods, "List the method names and exit");
  app.add_option("--shard", cl.shard,
                 "Run only shard I/N of the problems (positions p % N == I of the problem list); auto: from Slurm or Kubernetes "
                 "(docs/cluster.md). Merge the shards' results with `regeval merge`");
  app.add_option("--shard-count", cl.shard_count,
                 "The shard count N for --shard auto: Kubernetes; Slurm re-runs of single tasks, the task id then being the "
                 "shard index (else $SYNTHREG_SHARD_COUNT)")
      ->check(CLI::Range(std::size_t{1}, kMaxShardCount));
  app.add_flag("-q,--quiet", cl.quiet, "Print nothing but errors");
  app.footer("Exit codes: 0 ok (per-problem failures are statuses), 1 error (e.g. a file that cannot be written: disk full), 2 bad\n"
             "usage, 130 / 143 interrupted by SIGINT / SIGTERM. Each finished problem is journaled in <output>/.partial/<method>/; an\n"
             "interrupted run leaves no results/<method>/ folder of the method it was running and no temporary folder, only the\n"
             "journal, which --resume continues (the results are then byte-identical to an uninterrupted run's, but for runtime_s).");
}

/// The usage checks that need no files (exit 2): method list, parameter syntax, problem
/// selection, shard. Throws synthreg::Error.
void parse_usage(CommandLine& cl) {
  RunOptions& o = cl.run;
  o.methods = parse_method_list(cl.methods);
  if (o.refine_depth) check_run_options(o);  // which methods refine depth
  o.params = parse_method_params(cl.params, o.methods);
  if (!o.problems.empty()) o.selection = parse_problem_selection(o.problems);
  if (cl.shard_count > 0 && cl.shard.empty()) throw Error("--shard-count needs --shard auto");
  if (!cl.shard.empty()) o.shard = parse_shard(cl.shard, cl.shard_count);
  check_run_options(o);
}

/// Ends the process: with std::_Exit if timed-out alignments still hold threads (their results
/// are not wanted).
int finish(int code) {
  std::fflush(stdout);
  std::fflush(stderr);
  if (abandoned_alignments() > 0) std::_Exit(code);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
  install_interrupt_handlers();
  CLI::App app{"regrun: run registration methods over a dataset's problems and write results/<method>/ "
               "(estimates.csv, iterations.csv, method.json; trajectory.txt and fused.ply with --multiview, depth/ with --refine-depth)."};
  app.set_version_flag("--version", std::string("regrun ") + SYNTHREG_VERSION);
  app.get_formatter()->column_width(38);
  CommandLine cl;
  add_options(app, cl);
  synthreg::decimal_numbers(app, synthreg::NumberKind::kUnsigned, {"--threads", "--shard-count"});
  synthreg::decimal_numbers(app, synthreg::NumberKind::kReal, {"--timeout", "--fused-voxel"});
  const RunOptions& opt = cl.run;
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
  if (cl.list_methods) {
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

  try {
    parse_usage(cl);
  } catch (const Error& e) {
    std::fprintf(stderr, "regrun: %s\n", e.what());
    return 2;
  }

  const fs::path journal_root = opt.output / ".partial";
  Progress progress(!cl.quiet && ::isatty(STDERR_FILENO));
  RunEvents events;
  if (!cl.quiet) events.message = [](const std::string& line) { std::printf("%s\n", line.c_str()); };
  events.progress = [&progress](std::size_t done, std::size_t total, const std::string& m) { progress.show(done, total, m); };
  try {
    run_methods(opt, events);
    return finish(0);
  } catch (const Interrupted& e) {
    std::fflush(stdout);
    std::error_code ec;
    if (fs::exists(journal_root, ec))
      std::fprintf(stderr, "regrun: %s: the finished problems are kept in %s; continue with --resume\n", e.what().c_str(),
                   journal_root.string().c_str());
    else
      std::fprintf(stderr, "regrun: %s: no results written\n", e.what().c_str());
    return finish(e.exit_code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regrun: error: %s\n", e.what());
    return finish(1);
  }
}
