#include <unistd.h>

#include "synthreg/error.hpp"
#include "synthreg/eval/report.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/output_folder.hpp"

namespace synthreg::eval {

namespace fs = std::filesystem;

namespace {
// Checked through close (a full disk is an error naming the file); each file is a safe point
// for an interruption, which unwinds into the cleanup below.
void write_file(const fs::path& path, const std::string& text) {
  check_interrupted();
  write_file_checked(path, text);
}
}  // namespace

void write_report(const Evaluation& ev, const std::vector<GroupSummary>& summaries, const fs::path& dir, bool overwrite) {
  const fs::path parent = dir.parent_path().empty() ? fs::path(".") : dir.parent_path();
  const std::string tag = "." + dir.filename().string() + ".tmp-" + std::to_string(::getpid());
  const fs::path tmp = parent / tag;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  try {
    fs::create_directories(tmp);
    write_file(tmp / "per_problem.csv", per_problem_csv(ev));
    write_file(tmp / "summary.csv", summary_csv(summaries));
    write_file(tmp / "summary.json", summary_json(ev, summaries));
    write_file(tmp / "summary.md", summary_markdown(ev, summaries));
    write_file(tmp / "report.html", report_html(ev, summaries));
    if (!ev.trajectories.empty()) write_file(tmp / "trajectory.csv", trajectory_csv(ev));
    if (!ev.recon.empty()) write_file(tmp / "recon.csv", recon_csv(ev));
    if (!ev.depth.empty()) write_file(tmp / "depth.csv", depth_csv(ev));
    check_interrupted();  // the last safe point: after the renames the report is complete
    check_output_folder(dir, OutputFolder::report, overwrite);
    const fs::path old = parent / ("." + dir.filename().string() + ".old-" + std::to_string(::getpid()));
    if (fs::exists(dir)) fs::rename(dir, old);
    fs::rename(tmp, dir);
    fs::remove_all(old, ec);
  } catch (const fs::filesystem_error& e) {
    fs::remove_all(tmp, ec);
    throw Error(dir.string() + ": cannot write the report: " + e.what());
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
}

}  // namespace synthreg::eval
