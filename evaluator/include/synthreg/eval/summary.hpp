#pragma once
// Statistics per method × dataset × group (docs/evaluation.md "Statistics"): counts, success
// rate, quantiles over all scored problems and over successes only, Spearman's ρ of each error
// against the initial misalignment and the overlap, runtime.
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "synthreg/eval/evaluate.hpp"
#include "synthreg/eval/statistics.hpp"

namespace synthreg::eval {

struct SummaryOptions {
  double overlap_bin = 0.1;   ///< overlap_src bins [k·w, (k+1)·w)
  double rotation_bin = 10;   ///< init_rot_deg bins, degrees
};

struct MetricStats {
  std::size_t n = 0;  ///< finite values
  double median = 0, q75 = 0, q95 = 0, mean = 0, std = 0, max = 0;
};

/// The error metrics summarised, in report order, and the covariates of Spearman's ρ.
[[nodiscard]] const std::vector<std::string>& summary_metrics();      // rre_deg rte_m rmse_m mae_m fontana_err
[[nodiscard]] const std::vector<std::string>& summary_covariates();   // init_rot_deg init_trans_m init_fontana_err overlap_src
[[nodiscard]] double metric_of(const ProblemRow& row, const std::string& name);

struct GroupSummary {
  std::string method, dataset, group_by, group;  ///< group_by: all | scene | sensor | overlap_bin | misalignment_bin
  std::size_t n = 0, n_ok = 0, n_failed = 0, n_timeout = 0, n_oom = 0, n_invalid = 0, n_missing = 0, n_repaired = 0;
  double recall_rate_3dmatch = std::numeric_limits<double>::quiet_NaN();  ///< --3dmatch-compat only: .info-approximation recall
  double success_rate = 0, recall_rate = 0;       ///< over all n problems (a failed or missing row is not a success)
  std::map<std::string, MetricStats> all, successes;
  std::map<std::string, Spearman> rho;            ///< key "<metric>~<covariate>", over the status-ok rows
  double runtime_median_s = 0, runtime_mean_s = 0, runtime_max_s = 0;
};

[[nodiscard]] std::vector<GroupSummary> summarise(const Evaluation& evaluation, const SummaryOptions& options = {});

/// Fraction of `rows` with metric < threshold (strict) for each threshold: the success-rate curves.
[[nodiscard]] std::vector<double> rate_below(const std::vector<const ProblemRow*>& rows, const std::string& metric,
                                             const std::vector<double>& thresholds);

}  // namespace synthreg::eval
