#pragma once
// The report files of docs/evaluation.md "Report": per_problem.csv, summary.csv, summary.json,
// summary.md, trajectory.csv, recon.csv, depth.csv and the self-contained report.html.
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/eval/evaluate.hpp"
#include "synthreg/eval/summary.hpp"

namespace synthreg::eval {

/// Numbers in CSV and JSON: 17 significant digits (they read back exactly); NaN as "nan" in CSV.
[[nodiscard]] std::string csv_number(double v);

[[nodiscard]] std::string per_problem_csv(const Evaluation& ev);
[[nodiscard]] std::string summary_csv(const std::vector<GroupSummary>& summaries);
[[nodiscard]] std::string trajectory_csv(const Evaluation& ev);
[[nodiscard]] std::string recon_csv(const Evaluation& ev);
[[nodiscard]] std::string depth_csv(const Evaluation& ev);
[[nodiscard]] std::string summary_json(const Evaluation& ev, const std::vector<GroupSummary>& summaries);
/// GitHub Markdown: methods as rows, datasets as columns (the thesis' tables 3-7), then issues.
[[nodiscard]] std::string summary_markdown(const Evaluation& ev, const std::vector<GroupSummary>& summaries);
/// One HTML file with inline SVG plots and PNG data URIs, no external resources.
[[nodiscard]] std::string report_html(const Evaluation& ev, const std::vector<GroupSummary>& summaries);

/// Writes every report file into `dir` atomically: into a temporary sibling folder first,
/// renamed over `dir` at the end. An existing `dir` is replaced only with `overwrite`, only once
/// the new report is complete, and only if it is empty or a report regeval wrote
/// (check_output_folder, OutputFolder::report); otherwise synthreg::Error and nothing changes.
void write_report(const Evaluation& ev, const std::vector<GroupSummary>& summaries, const std::filesystem::path& dir,
                  bool overwrite = false);

}  // namespace synthreg::eval
