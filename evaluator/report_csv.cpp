#include <cmath>
#include <cstdio>

#include "synthreg/eval/report.hpp"

namespace synthreg::eval {

std::string csv_number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

namespace {
std::string clean(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r' || c == '"') c = ' ';
  return s;
}
}  // namespace

std::string per_problem_csv(const Evaluation& ev) {
  std::string out =
      "# regeval per-problem errors; transforms map source-camera into target-camera coordinates; angles in degrees, lengths in metres\n"
      "method,dataset,scene,sensor,id,source,target,status,format,runtime_s,rre_deg,rte_m,rmse_m,mae_m,fontana_err,success,recalled,"
      "init_rre_deg,init_rte_m,init_rmse_m,init_mae_m,init_fontana_err,init_rot_deg,init_trans_m,overlap_src,overlap_tgt,points,"
      "fontana_excluded,defect,repaired," +
      std::string(ev.options.threedmatch_compat ? "rmse_3dmatch_approx,recalled_3dmatch," : "") + "reason\n";
  for (const ProblemRow& r : ev.rows) {
    out += clean(r.method) + "," + clean(r.dataset) + "," + clean(r.scene) + "," + clean(r.sensor) + "," + std::to_string(r.id) + "," +
           std::to_string(r.source) + "," + std::to_string(r.target) + "," + status_name(r.status) + "," + r.format + "," + csv_number(r.runtime_s);
    for (double v : {r.est.rre_deg, r.est.rte_m, r.est.rmse_m, r.est.mae_m, r.est.fontana_err}) out += "," + csv_number(v);
    out += std::string(",") + (r.success ? "1" : "0") + "," + (r.recalled ? "1" : "0");
    for (double v : {r.init.rre_deg, r.init.rte_m, r.init.rmse_m, r.init.mae_m, r.init.fontana_err, r.init_rot_deg, r.init_trans_m,
                     r.overlap_src, r.overlap_tgt})
      out += "," + csv_number(v);
    out += "," + std::to_string(r.points) + "," + std::to_string(r.fontana_excluded) + "," + csv_number(r.defect) + "," +
           (r.repaired ? "1" : "0") + "," +
           (ev.options.threedmatch_compat ? csv_number(r.rmse_3dmatch) + "," + (r.recalled_3dmatch ? "1" : "0") + "," : std::string()) +
           clean(r.reason) + "\n";
  }
  return out;
}

std::string summary_csv(const std::vector<GroupSummary>& summaries) {
  std::string out = "method,dataset,group_by,group,n,n_ok,n_failed,n_timeout,n_oom,n_invalid,n_missing,n_repaired,success_rate,recall_rate";
  for (const std::string& subset : {std::string("all"), std::string("successes")})
    for (const std::string& m : summary_metrics())
      for (const char* s : {"n", "median", "q75", "q95", "mean", "std", "max"}) out += "," + m + "_" + subset + "_" + s;
  for (const std::string& m : summary_metrics())
    for (const std::string& c : summary_covariates()) out += ",rho_" + m + "_vs_" + c + ",p_" + m + "_vs_" + c;
  out += ",runtime_median_s,runtime_mean_s,runtime_max_s\n";
  for (const GroupSummary& g : summaries) {
    out += clean(g.method) + "," + clean(g.dataset) + "," + g.group_by + "," + clean(g.group);
    for (std::size_t v : {g.n, g.n_ok, g.n_failed, g.n_timeout, g.n_oom, g.n_invalid, g.n_missing, g.n_repaired}) out += "," + std::to_string(v);
    out += "," + csv_number(g.success_rate) + "," + csv_number(g.recall_rate);
    for (const auto* subset : {&g.all, &g.successes})
      for (const std::string& m : summary_metrics()) {
        const MetricStats& s = subset->at(m);
        out += "," + std::to_string(s.n);
        for (double v : {s.median, s.q75, s.q95, s.mean, s.std, s.max}) out += "," + csv_number(v);
      }
    for (const std::string& m : summary_metrics())
      for (const std::string& c : summary_covariates()) {
        const Spearman& r = g.rho.at(m + "~" + c);
        out += "," + csv_number(r.rho) + "," + csv_number(r.p_value);
      }
    out += "," + csv_number(g.runtime_median_s) + "," + csv_number(g.runtime_mean_s) + "," + csv_number(g.runtime_max_s) + "\n";
  }
  return out;
}

std::string trajectory_csv(const Evaluation& ev) {
  std::string out =
      "method,dataset,file,alignment,views,ate_rmse_m,ate_mean_m,ate_median_m,ate_std_m,ate_max_m,rot_mean_deg,rot_median_deg,rot_max_deg,"
      "rpe_trans_rmse_m,rpe_rot_mean_deg,pairs,pair_rre_median_deg,pair_rte_median_m,pair_rre_mean_deg,pair_rte_mean_m,pair_success_rate\n";
  for (const TrajectoryRow& t : ev.trajectories) {
    const TrajectoryErrors& e = t.errors;
    out += clean(t.method) + "," + clean(t.dataset) + "," + clean(t.file) + "," + e.alignment + "," + std::to_string(e.views);
    for (double v : {e.ate_rmse_m, e.ate_mean_m, e.ate_median_m, e.ate_std_m, e.ate_max_m, e.rot_mean_deg, e.rot_median_deg, e.rot_max_deg,
                     e.rpe_trans_rmse_m, e.rpe_rot_mean_deg})
      out += "," + csv_number(v);
    out += "," + std::to_string(e.pairs);
    for (double v : {e.pair_rre_median_deg, e.pair_rte_median_m, e.pair_rre_mean_deg, e.pair_rte_mean_m, e.pair_success_rate}) out += "," + csv_number(v);
    out += "\n";
  }
  return out;
}

std::string recon_csv(const Evaluation& ev) {
  std::string out =
      "method,dataset,file,alignment,tau_m,voxel_m,points_recon,points_gt,accuracy_mean_m,accuracy_median_m,completeness_mean_m,"
      "completeness_median_m,chamfer_l1_m,chamfer_l2_m2,precision,recall,fscore\n";
  for (const ReconRow& r : ev.recon) {
    const ReconErrors& e = r.errors;
    out += clean(r.method) + "," + clean(r.dataset) + "," + clean(r.file) + "," + r.alignment + "," + csv_number(e.tau_m) + "," + csv_number(e.voxel_m) +
           "," + std::to_string(e.points_recon) + "," + std::to_string(e.points_gt);
    for (double v : {e.accuracy_mean_m, e.accuracy_median_m, e.completeness_mean_m, e.completeness_median_m, e.chamfer_l1_m, e.chamfer_l2_m2,
                     e.precision, e.recall, e.fscore})
      out += "," + csv_number(v);
    out += "\n";
  }
  return out;
}

std::string depth_csv(const Evaluation& ev) {
  std::string out = "method,dataset,view,which,pixels,gt_pixels,coverage,abs_rel,sq_rel,sq_rel_kitti,rmse,rmse_log,silog,irmse,imae,mae,delta1,delta2,delta3,fraction_improved\n";
  for (const DepthRow& d : ev.depth)
    for (int k = 0; k < 2; ++k) {
      const DepthErrors& e = k == 0 ? d.refined : d.input;
      out += clean(d.method) + "," + clean(d.dataset) + "," + std::to_string(d.view) + "," + (k == 0 ? "refined" : "input") + "," +
             std::to_string(e.pixels) + "," + std::to_string(e.gt_pixels);
      for (double v : {e.coverage, e.abs_rel, e.sq_rel, e.sq_rel_kitti, e.rmse, e.rmse_log, e.silog, e.irmse, e.imae, e.mae, e.delta1, e.delta2, e.delta3})
        out += "," + csv_number(v);
      out += "," + (k == 0 ? csv_number(d.fraction_improved) : std::string("nan")) + "\n";
    }
  return out;
}

}  // namespace synthreg::eval
