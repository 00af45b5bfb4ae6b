#include "synthreg/eval/summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace synthreg::eval {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

MetricStats stats_of(std::vector<double> v) {
  MetricStats s;
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  s.n = v.size();
  s.median = quantile(v, 0.5), s.q75 = quantile(v, 0.75), s.q95 = quantile(v, 0.95);
  s.mean = mean(v), s.std = std_dev(v);
  s.max = v.empty() ? kNaN : *std::max_element(v.begin(), v.end());
  return s;
}

std::string bin_label(double value, double width, const char* unit) {
  if (!std::isfinite(value)) return "unknown";
  const double k = std::floor(value / width + 1e-12);
  char buf[64];
  std::snprintf(buf, sizeof buf, "[%g,%g)%s", k * width, (k + 1) * width, unit);
  return buf;
}
}  // namespace

const std::vector<std::string>& summary_metrics() {
  static const std::vector<std::string> m{"rre_deg", "rte_m", "rmse_m", "mae_m", "fontana_err"};
  return m;
}
const std::vector<std::string>& summary_covariates() {
  static const std::vector<std::string> c{"init_rot_deg", "init_trans_m", "init_fontana_err", "overlap_src"};
  return c;
}

double metric_of(const ProblemRow& r, const std::string& name) {
  if (name == "rre_deg") return r.est.rre_deg;
  if (name == "rte_m") return r.est.rte_m;
  if (name == "rmse_m") return r.est.rmse_m;
  if (name == "mae_m") return r.est.mae_m;
  if (name == "fontana_err") return r.est.fontana_err;
  if (name == "init_rot_deg") return r.init_rot_deg;
  if (name == "init_trans_m") return r.init_trans_m;
  if (name == "init_rre_deg") return r.init.rre_deg;
  if (name == "init_rte_m") return r.init.rte_m;
  if (name == "init_fontana_err") return r.init.fontana_err;
  if (name == "overlap_src") return r.overlap_src;
  if (name == "overlap_tgt") return r.overlap_tgt;
  if (name == "runtime_s") return r.runtime_s;
  return kNaN;
}

std::vector<double> rate_below(const std::vector<const ProblemRow*>& rows, const std::string& metric, const std::vector<double>& thresholds) {
  std::vector<double> v;
  for (const ProblemRow* r : rows) v.push_back(r->status == EstimateStatus::ok ? metric_of(*r, metric) : kNaN);
  std::vector<double> out;
  for (double t : thresholds) {
    std::size_t k = 0;
    for (double x : v) k += x < t;  // NaN (failed, missing) never counts
    out.push_back(rows.empty() ? kNaN : static_cast<double>(k) / static_cast<double>(rows.size()));
  }
  return out;
}

std::vector<GroupSummary> summarise(const Evaluation& ev, const SummaryOptions& options) {
  // Group keys in a fixed order: method, dataset, group_by, group.
  std::map<std::tuple<std::string, std::string, std::string, std::string>, std::vector<const ProblemRow*>> groups;
  for (const ProblemRow& r : ev.rows) {
    groups[{r.method, r.dataset, "all", "all"}].push_back(&r);
    groups[{r.method, r.dataset, "scene", r.scene}].push_back(&r);
    groups[{r.method, r.dataset, "sensor", r.sensor}].push_back(&r);
    groups[{r.method, r.dataset, "overlap_bin", bin_label(r.overlap_src, options.overlap_bin, "")}].push_back(&r);
    groups[{r.method, r.dataset, "misalignment_bin", bin_label(r.init_rot_deg, options.rotation_bin, "deg")}].push_back(&r);
  }
  static const std::vector<std::string> order{"all", "scene", "sensor", "overlap_bin", "misalignment_bin"};
  std::vector<GroupSummary> out;
  for (const auto& [key, rows] : groups) {
    GroupSummary g;
    std::tie(g.method, g.dataset, g.group_by, g.group) = key;
    g.n = rows.size();
    std::size_t success = 0, recalled = 0, recalled_3dmatch = 0;
    std::vector<double> runtime;
    for (const ProblemRow* r : rows) {
      g.n_ok += r->status == EstimateStatus::ok;
      g.n_failed += r->status == EstimateStatus::failed;
      g.n_timeout += r->status == EstimateStatus::timeout;
      g.n_oom += r->status == EstimateStatus::oom;
      g.n_invalid += r->status == EstimateStatus::invalid_output;
      g.n_missing += r->status == EstimateStatus::missing;
      g.n_repaired += r->repaired;
      success += r->success;
      recalled += r->recalled;
      recalled_3dmatch += r->recalled_3dmatch;
      if (std::isfinite(r->runtime_s)) runtime.push_back(r->runtime_s);
    }
    g.success_rate = static_cast<double>(success) / static_cast<double>(g.n);
    g.recall_rate = static_cast<double>(recalled) / static_cast<double>(g.n);
    if (ev.options.threedmatch_compat) g.recall_rate_3dmatch = static_cast<double>(recalled_3dmatch) / static_cast<double>(g.n);
    for (const std::string& m : summary_metrics()) {
      std::vector<double> all, succ;
      for (const ProblemRow* r : rows) {
        all.push_back(metric_of(*r, m));
        if (r->success) succ.push_back(metric_of(*r, m));
      }
      g.all[m] = stats_of(all);
      g.successes[m] = stats_of(succ);
      for (const std::string& c : summary_covariates()) {
        std::vector<double> a, b;
        for (const ProblemRow* r : rows)
          if (r->status == EstimateStatus::ok) a.push_back(metric_of(*r, m)), b.push_back(metric_of(*r, c));
        g.rho[m + "~" + c] = spearman(a, b);
      }
    }
    g.runtime_median_s = quantile(runtime, 0.5);
    g.runtime_mean_s = mean(runtime);
    g.runtime_max_s = runtime.empty() ? kNaN : *std::max_element(runtime.begin(), runtime.end());
    out.push_back(std::move(g));
  }
  std::stable_sort(out.begin(), out.end(), [&](const GroupSummary& a, const GroupSummary& b) {
    if (a.method != b.method) return a.method < b.method;
    if (a.dataset != b.dataset) return a.dataset < b.dataset;
    const auto ia = std::find(order.begin(), order.end(), a.group_by) - order.begin();
    const auto ib = std::find(order.begin(), order.end(), b.group_by) - order.begin();
    return ia < ib;
  });
  return out;
}

}  // namespace synthreg::eval
