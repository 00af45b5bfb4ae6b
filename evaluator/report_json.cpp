#include <nlohmann/json.hpp>

#include "synthreg/eval/report.hpp"

namespace synthreg::eval {

namespace {
// NaN and ±inf are not JSON: null.
nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json stats_json(const MetricStats& s) {
  return {{"n", s.n}, {"median", num(s.median)}, {"q75", num(s.q75)}, {"q95", num(s.q95)}, {"mean", num(s.mean)}, {"std", num(s.std)}, {"max", num(s.max)}};
}

nlohmann::json depth_json(const DepthErrors& e) {
  return {{"pixels", e.pixels},       {"gt_pixels", e.gt_pixels}, {"coverage", num(e.coverage)}, {"abs_rel", num(e.abs_rel)},
          {"sq_rel", num(e.sq_rel)},  {"sq_rel_kitti", num(e.sq_rel_kitti)}, {"rmse", num(e.rmse)}, {"rmse_log", num(e.rmse_log)},
          {"silog", num(e.silog)},    {"irmse", num(e.irmse)},    {"imae", num(e.imae)},         {"mae", num(e.mae)},
          {"delta1", num(e.delta1)},  {"delta2", num(e.delta2)},  {"delta3", num(e.delta3)}};
}
}  // namespace

std::string summary_json(const Evaluation& ev, const std::vector<GroupSummary>& summaries) {
  nlohmann::json j;
  j["format"] = "regeval-summary";
  j["format_version"] = 1;
  const EvalOptions& o = ev.options;
  j["options"] = {{"success_rte_m", o.success_rte_m}, {"success_rre_deg", o.success_rre_deg}, {"success_rule", "rte_m < success_rte_m and rre_deg < success_rre_deg (strict)"},
                  {"recall_rmse_m", o.recall_rmse_m}, {"ortho_tolerance", o.ortho_tolerance}, {"repair_limit", o.repair_limit},
                  {"max_points", o.max_points}, {"failed_as", o.failed_as_initial ? "initial" : "nan"},
                  {"alignment", o.alignment == Alignment::anchor ? "anchor" : "umeyama_se3"},
                  {"depth_min_m", o.depth_range.min_m}, {"depth_max_m", o.depth_range.max_m},
                  {"depth_pixels", o.depth_overlap ? "seen_by_another_view" : "all"}};
  j["datasets"] = nlohmann::json::array();
  for (const DatasetRecord& d : ev.datasets)
    j["datasets"].push_back({{"name", d.name}, {"root", d.root.string()}, {"scene", d.scene}, {"sensor", d.sensor}, {"sha256", d.sha256},
                             {"views", d.views}, {"problems", d.problems}});
  j["methods"] = nlohmann::json::array();
  for (const MethodRecord& m : ev.methods)
    j["methods"].push_back({{"name", m.name}, {"dataset", m.dataset}, {"scored", m.scored}, {"reason", m.reason}, {"inputs", m.inputs},
                            {"iteration_records", m.iterations.size()}});
  j["issues"] = nlohmann::json::array();
  for (const Issue& i : ev.issues)
    j["issues"].push_back({{"method", i.method}, {"kind", i.kind}, {"file", i.file}, {"message", i.message}, {"count", i.count}});
  j["groups"] = nlohmann::json::array();
  for (const GroupSummary& g : summaries) {
    nlohmann::json e = {{"method", g.method},       {"dataset", g.dataset},   {"group_by", g.group_by},   {"group", g.group},
                        {"n", g.n},                 {"n_ok", g.n_ok},         {"n_failed", g.n_failed},   {"n_timeout", g.n_timeout},
                        {"n_oom", g.n_oom},         {"n_invalid", g.n_invalid}, {"n_missing", g.n_missing}, {"n_repaired", g.n_repaired},
                        {"success_rate", num(g.success_rate)}, {"recall_rate", num(g.recall_rate)}, {"recall_rate_3dmatch_compat", num(g.recall_rate_3dmatch)},
                        {"runtime_s", {{"median", num(g.runtime_median_s)}, {"mean", num(g.runtime_mean_s)}, {"max", num(g.runtime_max_s)}}}};
    for (const std::string& m : summary_metrics()) {
      e["metrics"][m]["all"] = stats_json(g.all.at(m));
      e["metrics"][m]["successes"] = stats_json(g.successes.at(m));
      for (const std::string& c : summary_covariates()) {
        const Spearman& r = g.rho.at(m + "~" + c);
        e["metrics"][m]["spearman"][c] = {{"rho", num(r.rho)}, {"p_value", num(r.p_value)}, {"n", r.n}};
      }
    }
    j["groups"].push_back(e);
  }
  j["trajectories"] = nlohmann::json::array();
  for (const TrajectoryRow& t : ev.trajectories) {
    const TrajectoryErrors& e = t.errors;
    j["trajectories"].push_back({{"method", t.method}, {"dataset", t.dataset}, {"file", t.file}, {"alignment", e.alignment}, {"views", e.views},
                                 {"ate_rmse_m", num(e.ate_rmse_m)}, {"ate_mean_m", num(e.ate_mean_m)}, {"ate_median_m", num(e.ate_median_m)},
                                 {"ate_std_m", num(e.ate_std_m)}, {"ate_max_m", num(e.ate_max_m)}, {"rot_mean_deg", num(e.rot_mean_deg)},
                                 {"rot_median_deg", num(e.rot_median_deg)}, {"rot_max_deg", num(e.rot_max_deg)},
                                 {"rpe_trans_rmse_m", num(e.rpe_trans_rmse_m)}, {"rpe_rot_mean_deg", num(e.rpe_rot_mean_deg)},
                                 {"pairs", e.pairs}, {"pair_rre_median_deg", num(e.pair_rre_median_deg)}, {"pair_rte_median_m", num(e.pair_rte_median_m)},
                                 {"pair_success_rate", num(e.pair_success_rate)}, {"view_position_error_m", e.view_position_error_m},
                                 {"view_rotation_error_deg", e.view_rotation_error_deg}});
  }
  j["reconstruction"] = nlohmann::json::array();
  for (const ReconRow& r : ev.recon) {
    const ReconErrors& e = r.errors;
    j["reconstruction"].push_back({{"method", r.method}, {"dataset", r.dataset}, {"file", r.file}, {"alignment", r.alignment},
                                   {"tau_m", num(e.tau_m)}, {"voxel_m", num(e.voxel_m)}, {"points_recon", e.points_recon},
                                   {"points_gt", e.points_gt}, {"accuracy_mean_m", num(e.accuracy_mean_m)},
                                   {"accuracy_median_m", num(e.accuracy_median_m)}, {"completeness_mean_m", num(e.completeness_mean_m)},
                                   {"completeness_median_m", num(e.completeness_median_m)}, {"chamfer_l1_m", num(e.chamfer_l1_m)},
                                   {"chamfer_l2_m2", num(e.chamfer_l2_m2)}, {"precision", num(e.precision)}, {"recall", num(e.recall)},
                                   {"fscore", num(e.fscore)}});
  }
  j["depth"] = nlohmann::json::array();
  for (const DepthRow& d : ev.depth)
    j["depth"].push_back({{"method", d.method}, {"dataset", d.dataset}, {"view", d.view}, {"refined", depth_json(d.refined)},
                          {"input", depth_json(d.input)}, {"fraction_improved", num(d.fraction_improved)}});
  j["seconds"] = ev.seconds;
  return j.dump(2) + "\n";
}

}  // namespace synthreg::eval
