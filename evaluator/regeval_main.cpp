// regeval: scores the outputs of registration and depth-refinement methods against a
// synthgen dataset's exact ground truth (docs/evaluation.md).
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>

#include "synthreg/cli_numbers.hpp"
#include "synthreg/problem_selection.hpp"
#include "synthreg/allocator.hpp"
#include "synthreg/error.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/eval/evaluate.hpp"
#include "synthreg/eval/report.hpp"
#include "synthreg/eval/results_merge.hpp"
#include "synthreg/eval/summary.hpp"

namespace {

// regeval merge SHARD_RESULTS... -o RESULTS
int merge_main(int argc, char** argv) {
  CLI::App app{"regeval merge: join the results folders of `regrun --shard I/N` runs into one results folder, as one unsharded\n"
               "regrun writes it (rows in problem order; byte-identical but for runtime_s). Then score it: regeval RESULTS.", "regeval merge"};
  app.get_formatter()->column_width(40);
  app.footer("Refused (exit 1, nothing written): a folder without shard results, shards of other settings or shard counts, a\n"
             "shard given twice, a missing shard, a method folder --overwrite may not replace. Exit codes: 0 ok, 1 error, 2 bad\n"
             "usage, 130 / 143 interrupted.");
  std::vector<std::string> shards;
  std::string output;
  synthreg::eval::MergeResultsOptions opt;
  bool quiet = false;
  app.add_option("shards", shards, "The N shard results folders (any order)")->required();
  app.add_option("-o,--output", output, "Merged results folder (<output>/<method>/)")->required();
  app.add_flag("--overwrite", opt.overwrite,
               "Replace existing method folders in the output: only empty folders or ones regrun (or a merge) wrote, holding "
               "nothing but regrun's files (docs/regrun.md)");
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "regeval merge: " << e.what() << "\n" << app.help() << std::flush;
    return 2;
  }
  try {
    opt.output = output;
    const std::vector<std::filesystem::path> dirs(shards.begin(), shards.end());
    const std::vector<std::string> methods = synthreg::eval::merge_shard_results(dirs, opt);
    if (!quiet)
      for (const std::string& m : methods) std::printf("%s: %zu shards -> %s\n", m.c_str(), dirs.size(), (opt.output / m).c_str());
    return 0;
  } catch (const synthreg::Interrupted& e) {
    std::fprintf(stderr, "regeval: %s: nothing merged\n", e.what().c_str());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regeval: error: merge: %s\n", e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  synthreg::keep_freed_memory();
  synthreg::install_interrupt_handlers();
  if (argc > 1 && std::string(argv[1]) == "merge") return merge_main(argc - 1, argv + 1);
  CLI::App app{"regeval: score registration / depth-refinement results against a synthgen dataset's exact ground truth.\n"
               "Reads results/<method>/ (estimates.csv, 3DMatch .log, Fontana *_result.txt, iterations.csv, trajectory.txt|.log,\n"
               "trajectory_kitti.txt, fused.ply, depth/NNNNNN.png|exr, method.json) and writes results/report/ (per_problem.csv,\n"
               "summary.csv, summary.json, summary.md, report.html; trajectory.csv, recon.csv, depth.csv when present). Prints the Markdown summary.\n"
               "Results of regrun --shard runs: join them first with `regeval merge SHARD_RESULTS... -o RESULTS` (docs/cluster.md).\n"
               "Metric definitions: docs/evaluation.md."};
  app.set_version_flag("--version", std::string("regeval ") + SYNTHREG_VERSION);
  app.get_formatter()->column_width(40);
  app.footer("Exit codes: 0 ok, 1 error (e.g. a report file that cannot be written: disk full), 2 bad usage,\n"
             "130 / 143 interrupted by SIGINT / SIGTERM. The report folder is written into a hidden sibling and renamed at the\n"
             "end: an interrupted or failed run leaves the previous report (if any) and no temporary folder. An existing report\n"
             "folder (also the default <results>/report of an earlier run) is replaced only with --overwrite, and only if it is\n"
             "empty or a report regeval wrote, holding nothing but regeval's files; else exit 1 naming the file, nothing changed.");

  synthreg::eval::EvalOptions opt;
  synthreg::eval::SummaryOptions sopt;
  std::vector<std::string> results;
  std::string output, alignment = "umeyama", failed_as = "nan";
  bool quiet = false, no_report = false, overwrite = false;
  app.add_option("results", results,
                 "Results folder holding one sub-folder per method; several (e.g. one per dataset) are scored as one, a column per dataset")
      ->required();
  app.add_option("--dataset", opt.dataset, "Dataset folder (default: each method's method.json names it)");
  app.add_option("--method", opt.methods, "Score only these method folders (repeatable; a missing one is reported)");
  app.add_option("-o,--output", output, "Report folder (default: <results>/report), written atomically; refused if it exists, unless --overwrite");
  app.add_option("--success-rte", opt.success_rte_m, "Success: rte_m below this, metres (strict)")->capture_default_str();
  app.add_option("--success-rre", opt.success_rre_deg, "Success: rre_deg below this, degrees (strict)")->capture_default_str();
  app.add_option("--recall-rmse", opt.recall_rmse_m, "Registration recall: exact RMSE below this, metres")->capture_default_str();
  app.add_option("--ortho-tolerance", opt.ortho_tolerance, "Rotation defect |R^T R - I|_F accepted without repair")->capture_default_str();
  app.add_option("--repair-limit", opt.repair_limit, "Larger defects up to this are re-orthonormalised (SVD) and flagged; above: invalid_output")
      ->capture_default_str();
  app.add_option("--max-points", opt.max_points, "Subsample the exact source points to at most this many (raster- or scan-order stride; 0 = all)")
      ->capture_default_str();
  app.add_option("--failed-as", failed_as, "Errors of failed/missing rows: nan (left out of error statistics) | initial (Fontana)")
      ->check(CLI::IsMember({"nan", "initial"}))
      ->capture_default_str();
  app.add_option("--alignment", alignment, "Trajectory alignment before ATE: umeyama (SE(3)) | anchor (view 0)")
      ->check(CLI::IsMember({"umeyama", "anchor"}))
      ->capture_default_str();
  app.add_flag("--3dmatch-compat", opt.threedmatch_compat,
               "Also the 3DMatch .info approximation of the RMSE (rmse_3dmatch_approx) and its recall, to reproduce published numbers");
  app.add_option("--fscore-tau", opt.recon.tau_m, "fused.ply: precision / recall / F-score distance threshold, metres (strict <)")
      ->capture_default_str();
  app.add_option("--recon-voxel", opt.recon.voxel_m, "fused.ply: voxel size both clouds are downsampled to first, metres (< 0: tau/2; 0: none)")
      ->capture_default_str();
  app.add_option("--depth-min", opt.depth_range.min_m, "Depth metrics: exact depth range used, metres")->capture_default_str();
  app.add_option("--depth-max", opt.depth_range.max_m, "... upper end")->capture_default_str();
  app.add_flag("--depth-overlap", opt.depth_overlap,
               "Depth metrics only on the pixels another view sees (exact depth agrees within max(1 cm, 1 %), as pairs.csv's overlap)");
  app.add_option("--overlap-bin", sopt.overlap_bin, "Width of the overlap groups")->capture_default_str();
  app.add_option("--rotation-bin", sopt.rotation_bin, "Width of the initial-rotation groups, degrees")->capture_default_str();
  app.add_option("-j,--threads", opt.threads, "Threads (0 = all cores); never changes the output")->capture_default_str();
  std::string problems;
  app.add_option("--problems", problems,
                 "Score only these problem ids (\"0-3,7\"); default: the problems each method.json says were run (its --problems "
                 "and --shard), rates over those");
  app.add_flag("--overwrite", overwrite,
               "Replace an existing report folder (atomically, once the new one is complete): only an empty folder or a report regeval "
               "wrote, holding nothing but regeval's files (docs/evaluation.md)");
  app.add_flag("--no-report", no_report, "Do not write the report folder (stdout summary only)");
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");

  synthreg::decimal_numbers(app, synthreg::NumberKind::kUnsigned, {"--max-points", "--threads"});
  synthreg::decimal_numbers(app, synthreg::NumberKind::kReal,
                            {"--success-rte", "--success-rre", "--recall-rmse", "--ortho-tolerance", "--repair-limit", "--fscore-tau",
                             "--recon-voxel", "--depth-min", "--depth-max", "--overlap-bin", "--rotation-bin"});
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "regeval: " << e.what() << "\n" << app.help() << std::flush;
    return 2;
  }
  if (!(opt.success_rte_m > 0) || !(opt.success_rre_deg > 0) || !(opt.recall_rmse_m > 0) || !(sopt.overlap_bin > 0) || !(sopt.rotation_bin > 0) || !(opt.recon.tau_m > 0) ||
      !(opt.repair_limit >= opt.ortho_tolerance) || !(opt.depth_range.max_m > opt.depth_range.min_m)) {
    std::cerr << "regeval: thresholds and bin widths must be positive, --repair-limit >= --ortho-tolerance, --depth-max > --depth-min\n";
    return 2;
  }
  if (results.size() > 1 && (output.empty() || !opt.dataset.empty())) {
    std::cerr << "regeval: several results folders need -o REPORT_DIR and no --dataset (each method.json names its dataset)\n";
    return 2;
  }
  // A dataset given where results belong would be read as methods named cloud, depth, gt, rgb.
  for (const std::string& folder : results)
    if (std::filesystem::is_regular_file(std::filesystem::path(folder) / "dataset.json")) {
      std::cerr << "regeval: " << folder << " is a dataset (it holds dataset.json), not a results folder: run regrun on it "
                << "(regrun " << folder << " -o results) and score the results (regeval results)\n";
      return 2;
    }
  try {
    if (!problems.empty()) opt.problems = synthreg::parse_problem_selection(problems);
  } catch (const synthreg::Error& e) {
    std::cerr << "regeval: " << e.what() << "\n";
    return 2;
  }
  opt.alignment = alignment == "anchor" ? synthreg::eval::Alignment::anchor : synthreg::eval::Alignment::umeyama_se3;
  opt.failed_as_initial = failed_as == "initial";

  try {
    // An existing report is refused before anything is scored (and checked again when it is replaced).
    const std::filesystem::path out = output.empty() ? std::filesystem::path(results.front()) / "report" : std::filesystem::path(output);
    if (!no_report) synthreg::check_output_folder(out, synthreg::OutputFolder::report, overwrite);
    std::vector<std::filesystem::path> folders(results.begin(), results.end());
    const synthreg::eval::Evaluation ev = synthreg::eval::evaluate_folders(opt, folders);
    synthreg::check_interrupted();
    const std::vector<synthreg::eval::GroupSummary> summaries = synthreg::eval::summarise(ev, sopt);
    synthreg::check_interrupted();
    if (!no_report) synthreg::eval::write_report(ev, summaries, out, overwrite);
    if (!quiet) {
      for (const auto& i : ev.issues) std::fprintf(stderr, "regeval: warning: %s: %s: %s\n", i.method.c_str(), i.file.c_str(), i.message.c_str());
      std::fputs(synthreg::eval::summary_markdown(ev, summaries).c_str(), stdout);
      if (!no_report) std::printf("\nreport: %s\n", out.string().c_str());
    }
    return 0;
  } catch (const synthreg::Interrupted& e) {
    std::fprintf(stderr, "regeval: %s: no report written\n", e.what().c_str());
    return e.exit_code();
  } catch (const synthreg::Error& e) {
    std::fprintf(stderr, "regeval: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "regeval: error: %s\n", e.what());
    return 1;
  }
}
