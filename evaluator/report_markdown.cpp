#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "synthreg/eval/report.hpp"

namespace synthreg::eval {

namespace {

std::string fmt(double v, const char* f = "%.3g") {
  if (!std::isfinite(v)) return "–";
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string cell_text(std::string s) {
  for (char& c : s)
    if (c == '|' || c == '\n') c = ' ';
  return s;
}

// One table: a row per method, a column per dataset, the cell from `value` of the "all" group.
template <class F>
std::string table(const std::string& title, const std::vector<GroupSummary>& summaries, const std::vector<std::string>& methods,
                  const std::vector<std::string>& datasets, F value) {
  std::string out = "### " + title + "\n\n| method |";
  for (const std::string& d : datasets) out += " " + cell_text(d) + " |";
  out += "\n|---|";
  for (std::size_t k = 0; k < datasets.size(); ++k) out += "---:|";
  out += "\n";
  for (const std::string& m : methods) {
    out += "| " + cell_text(m) + " |";
    for (const std::string& d : datasets) {
      std::string cell = "–";
      for (const GroupSummary& g : summaries)
        if (g.method == m && g.dataset == d && g.group_by == "all") cell = value(g);
      out += " " + cell + " |";
    }
    out += "\n";
  }
  return out + "\n";
}

/// Where success (pose thresholds) and recall (RMSE threshold) disagree, per method and dataset:
/// a pose a few degrees off can pass one and fail the other, and a reader should know how often.
std::string disagreements(const Evaluation& ev) {
  std::map<std::pair<std::string, std::string>, std::pair<std::size_t, std::size_t>> counts;  // (success only, recall only)
  for (const ProblemRow& r : ev.rows) {
    auto& [success_only, recall_only] = counts[{r.method, r.dataset}];
    success_only += r.success && !r.recalled;
    recall_only += r.recalled && !r.success;
  }
  std::string out;
  for (const auto& [key, n] : counts)
    if (n.first + n.second > 0)
      out += "- " + cell_text(key.first) + " on " + cell_text(key.second) + ": successes not recalled " + std::to_string(n.first) +
             ", recalled not successes " + std::to_string(n.second) + " (per_problem.csv's `success` and `recalled`)\n";
  return out.empty() ? out : out + "\n";
}

}  // namespace

std::string summary_markdown(const Evaluation& ev, const std::vector<GroupSummary>& summaries) {
  std::vector<std::string> methods, datasets;
  std::set<std::string> seen_m, seen_d;
  for (const GroupSummary& g : summaries) {
    if (seen_m.insert(g.method).second) methods.push_back(g.method);
    if (seen_d.insert(g.dataset).second) datasets.push_back(g.dataset);
  }
  const EvalOptions& o = ev.options;
  std::string out = "# regeval summary\n\n";
  out += "Success: rte_m < " + fmt(o.success_rte_m, "%g") + " m and rre_deg < " + fmt(o.success_rre_deg, "%g") +
         "° (strict). Recall: exact RMSE over the ground-truth correspondences < " + fmt(o.recall_rmse_m, "%g") +
         " m. Statistics \"all\" are over the scored rows (failed/missing rows are " + (o.failed_as_initial ? "scored as the initial guess" : "NaN and left out") +
         "); success rates are over every problem.\n\n";
  // A folder of a partial run (regrun --problems, a shard, regeval --problems) is scored over the
  // problems it ran; say so, since its rates are then over those alone.
  bool partial = false;
  for (const MethodRecord& m : ev.methods)
    if (m.scored && m.problems_run < m.problems_total) {
      out += "- " + cell_text(m.name) + " on " + cell_text(m.dataset) + ": " + std::to_string(m.problems_run) + " of " +
             std::to_string(m.problems_total) + " problems run; its rates are over those " + std::to_string(m.problems_run) +
             " (a missing result among them counts as a failure)\n";
      partial = true;
    }
  if (partial) out += "\n";
  const std::string success_title = "Success rate (%), rte < " + fmt(o.success_rte_m, "%g") + " m and rre < " + fmt(o.success_rre_deg, "%g") + "°";
  const std::string recall_title = "Registration recall (%), RMSE < " + fmt(o.recall_rmse_m, "%g") + " m";
  if (!summaries.empty()) {
    out += "## Pairwise registration\n\n";
    out += table(success_title, summaries, methods, datasets, [](const GroupSummary& g) { return fmt(100 * g.success_rate, "%.1f"); });
    out += table(recall_title, summaries, methods, datasets, [](const GroupSummary& g) { return fmt(100 * g.recall_rate, "%.1f"); });
    out += disagreements(ev);
    if (ev.options.threedmatch_compat)
      out += table("Registration recall, 3DMatch .info approximation (%) (--3dmatch-compat; underestimates rotation errors, docs/evaluation.md)", summaries,
                   methods, datasets, [](const GroupSummary& g) { return fmt(100 * g.recall_rate_3dmatch, "%.1f"); });
    out += table("RRE (deg): median / Q75 / Q95, all", summaries, methods, datasets, [](const GroupSummary& g) {
      const MetricStats& s = g.all.at("rre_deg");
      return fmt(s.median) + " / " + fmt(s.q75) + " / " + fmt(s.q95);
    });
    out += table("RTE (m): median / Q75 / Q95, all", summaries, methods, datasets, [](const GroupSummary& g) {
      const MetricStats& s = g.all.at("rte_m");
      return fmt(s.median) + " / " + fmt(s.q75) + " / " + fmt(s.q95);
    });
    out += table("RMSE (m): median / Q75 / Q95, all", summaries, methods, datasets, [](const GroupSummary& g) {
      const MetricStats& s = g.all.at("rmse_m");
      return fmt(s.median) + " / " + fmt(s.q75) + " / " + fmt(s.q95);
    });
    out += table("Fontana error: median / Q75 / Q95, all", summaries, methods, datasets, [](const GroupSummary& g) {
      const MetricStats& s = g.all.at("fontana_err");
      return fmt(s.median) + " / " + fmt(s.q75) + " / " + fmt(s.q95);
    });
    out += table("RRE (deg) mean ± std, successes only", summaries, methods, datasets, [](const GroupSummary& g) {
      const MetricStats& s = g.successes.at("rre_deg");
      return fmt(s.mean) + " ± " + fmt(s.std);
    });
    out += table("Spearman ρ (p) of RRE vs initial rotation", summaries, methods, datasets, [](const GroupSummary& g) {
      const Spearman& r = g.rho.at("rre_deg~init_rot_deg");
      return fmt(r.rho, "%.3f") + " (" + fmt(r.p_value, "%.2g") + ")";
    });
    out += table("Spearman ρ (p) of RRE vs overlap", summaries, methods, datasets, [](const GroupSummary& g) {
      const Spearman& r = g.rho.at("rre_deg~overlap_src");
      return fmt(r.rho, "%.3f") + " (" + fmt(r.p_value, "%.2g") + ")";
    });
    out += table("Problems: n / ok / failed+timeout+oom / invalid / missing", summaries, methods, datasets, [](const GroupSummary& g) {
      return std::to_string(g.n) + " / " + std::to_string(g.n_ok) + " / " + std::to_string(g.n_failed + g.n_timeout + g.n_oom) + " / " +
             std::to_string(g.n_invalid) + " / " + std::to_string(g.n_missing);
    });
    out += table("Runtime (s): median / mean", summaries, methods, datasets,
                 [](const GroupSummary& g) { return fmt(g.runtime_median_s) + " / " + fmt(g.runtime_mean_s); });
  }
  if (!ev.trajectories.empty()) {
    out += "## Multi-view trajectories\n\n| method | dataset | alignment | views | ATE RMSE (m) | rot. mean (deg) | RPE t RMSE (m) | RPE r mean (deg) | pair RRE median (deg) | pair RTE median (m) | pair success (%) |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const TrajectoryRow& t : ev.trajectories) {
      const TrajectoryErrors& e = t.errors;
      out += "| " + cell_text(t.method) + " | " + cell_text(t.dataset) + " | " + e.alignment + " | " + std::to_string(e.views) + " | " + fmt(e.ate_rmse_m) +
             " | " + fmt(e.rot_mean_deg) + " | " + fmt(e.rpe_trans_rmse_m) + " | " + fmt(e.rpe_rot_mean_deg) + " | " + fmt(e.pair_rre_median_deg) +
             " | " + fmt(e.pair_rte_median_m) + " | " + fmt(100 * e.pair_success_rate, "%.1f") + " |\n";
    }
    out += "\n";
  }
  if (!ev.recon.empty()) {
    out += "## Fused cloud vs the exact surface\n\n| method | dataset | alignment | τ (m) | points | accuracy mean / median (m) | completeness mean / median (m) | Chamfer-L1 (m) | precision (%) | recall (%) | F-score (%) |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    for (const ReconRow& r : ev.recon) {
      const ReconErrors& e = r.errors;
      out += "| " + cell_text(r.method) + " | " + cell_text(r.dataset) + " | " + r.alignment + " | " + fmt(e.tau_m) + " | " + std::to_string(e.points_recon) +
             " | " + fmt(e.accuracy_mean_m) + " / " + fmt(e.accuracy_median_m) + " | " + fmt(e.completeness_mean_m) + " / " + fmt(e.completeness_median_m) +
             " | " + fmt(e.chamfer_l1_m) + " | " + fmt(100 * e.precision, "%.1f") + " | " + fmt(100 * e.recall, "%.1f") + " | " +
             fmt(100 * e.fscore, "%.1f") + " |\n";
    }
    out += "\n";
  }
  if (!ev.depth.empty()) {
    out += std::string("## Depth refinement (mean over frames; refined / input") +
           (ev.options.depth_overlap ? "; pixels another view sees" : "") + ")\n\n" +
           "| method | dataset | frames | AbsRel | SqRel (÷gt) | SqRel KITTI (÷gt²) | RMSE (m) | RMSE-log | SILog | iRMSE (1/m) | MAE (m) | δ<1.25 | coverage | px improved |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    std::map<std::pair<std::string, std::string>, std::vector<const DepthRow*>> by;
    for (const DepthRow& d : ev.depth) by[{d.method, d.dataset}].push_back(&d);
    for (const auto& [key, rows] : by) {
      auto avg = [&](auto get, bool refined) {
        double s = 0;
        std::size_t n = 0;
        for (const DepthRow* d : rows) {
          const double v = get(refined ? d->refined : d->input);
          if (std::isfinite(v)) s += v, ++n;
        }
        return n ? s / static_cast<double>(n) : std::nan("");
      };
      auto pair = [&](auto get) { return fmt(avg(get, true)) + " / " + fmt(avg(get, false)); };
      double improved = 0;
      for (const DepthRow* d : rows) improved += d->fraction_improved;
      out += "| " + cell_text(key.first) + " | " + cell_text(key.second) + " | " + std::to_string(rows.size()) + " | " +
             pair([](const DepthErrors& e) { return e.abs_rel; }) + " | " + pair([](const DepthErrors& e) { return e.sq_rel; }) + " | " +
             pair([](const DepthErrors& e) { return e.sq_rel_kitti; }) + " | " + pair([](const DepthErrors& e) { return e.rmse; }) + " | " +
             pair([](const DepthErrors& e) { return e.rmse_log; }) + " | " + pair([](const DepthErrors& e) { return e.silog; }) + " | " +
             pair([](const DepthErrors& e) { return e.irmse; }) + " | " + pair([](const DepthErrors& e) { return e.mae; }) + " | " +
             pair([](const DepthErrors& e) { return e.delta1; }) + " | " + pair([](const DepthErrors& e) { return e.coverage; }) + " | " +
             fmt(100 * improved / static_cast<double>(rows.size()), "%.1f") + "% |\n";
    }
    out += "\n";
  }
  out += "## Methods\n\n| method | dataset | scored | inputs | reason |\n|---|---|---|---|---|\n";
  for (const MethodRecord& m : ev.methods) {
    std::string inputs;
    for (const std::string& i : m.inputs) inputs += (inputs.empty() ? "" : ", ") + i;
    out += "| " + cell_text(m.name) + " | " + cell_text(m.dataset) + " | " + (m.scored ? "yes" : "no") + " | " + cell_text(inputs) + " | " + cell_text(m.reason) + " |\n";
  }
  out += "\n## Input problems (" + std::to_string(ev.issues.size()) + ")\n\n";
  if (ev.issues.empty()) {
    out += "None.\n";
  } else {
    std::map<std::pair<std::string, std::string>, std::size_t> counts;
    for (const Issue& i : ev.issues) counts[{i.method, i.kind}] += i.count;
    out += "| method | kind | count |\n|---|---|---:|\n";
    for (const auto& [k, n] : counts) out += "| " + cell_text(k.first) + " | " + k.second + " | " + std::to_string(n) + " |\n";
    out += "\n";
    std::size_t shown = 0;
    for (const Issue& i : ev.issues) {
      if (++shown > 50) {
        out += "- … " + std::to_string(ev.issues.size() - 50) + " more in summary.json\n";
        break;
      }
      out += "- " + cell_text(i.method) + " (" + i.kind + "): " + cell_text(i.file) + ": " + cell_text(i.message) + "\n";
    }
  }
  return out;
}

}  // namespace synthreg::eval
