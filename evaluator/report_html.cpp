#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "synthreg/eval/report.hpp"
#include "synthreg/eval/svg_plot.hpp"

namespace synthreg::eval {

namespace {

std::string fmt(double v, const char* f = "%.3g") {
  if (!std::isfinite(v)) return "nan";
  char buf[48];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::vector<double> range(double lo, double hi, double step) {
  std::vector<double> v;
  for (int k = 0; lo + k * step <= hi + 1e-9 * step; ++k) v.push_back(lo + k * step);
  return v;
}

// Viridis-like ramp from 5 control points, t in [0, 1].
std::string ramp(double t) {
  static const double c[5][3] = {{68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
  t = std::clamp(t, 0.0, 1.0) * 4;
  const int k = std::min(3, static_cast<int>(t));
  const double f = t - k;
  char buf[16];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", static_cast<int>(c[k][0] + f * (c[k + 1][0] - c[k][0])),
                static_cast<int>(c[k][1] + f * (c[k + 1][1] - c[k][1])), static_cast<int>(c[k][2] + f * (c[k + 1][2] - c[k][2])));
  return buf;
}

// An error image as SVG rects (one per block), grey where nothing was measured.
std::string error_image(const std::string& id, const std::string& title, const std::vector<float>& err, int w, int h, double vmax) {
  const int cell = std::max(2, 240 / std::max(1, w));
  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"" + xml_escape(id) + "\" width=\"" + std::to_string(w * cell) + "\" height=\"" +
                  std::to_string(h * cell + 18) + "\" font-family=\"sans-serif\" font-size=\"11\" shape-rendering=\"crispEdges\">";
  s += "<text x=\"2\" y=\"12\">" + xml_escape(title) + "</text>";
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const float e = err[static_cast<std::size_t>(v * w + u)];
      s += "<rect x=\"" + std::to_string(u * cell) + "\" y=\"" + std::to_string(18 + v * cell) + "\" width=\"" + std::to_string(cell) +
           "\" height=\"" + std::to_string(cell) + "\" fill=\"" + (std::isfinite(e) ? ramp(vmax > 0 ? e / vmax : 0) : std::string("#bbbbbb")) + "\"/>";
    }
  return s + "</svg>\n";
}

}  // namespace

std::string report_html(const Evaluation& ev, const std::vector<GroupSummary>& summaries) {
  std::string html =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>regeval report</title>\n"
      "<style>body{font-family:sans-serif;margin:24px;max-width:1400px;color:#222}table{border-collapse:collapse;margin:8px 0}"
      "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f0f0f0}td:first-child{text-align:left}"
      "svg{margin:6px;vertical-align:top}.grid{display:flex;flex-wrap:wrap}pre{background:#f6f6f6;padding:8px;overflow-x:auto}</style></head><body>\n"
      "<h1>regeval report</h1>\n";
  const EvalOptions& o = ev.options;
  html += "<p>Success: rte_m &lt; " + fmt(o.success_rte_m, "%g") + " m and rre_deg &lt; " + fmt(o.success_rre_deg, "%g") +
          "° (strict). Transforms map source-camera into target-camera coordinates. " + std::to_string(ev.rows.size()) + " problem rows, " +
          std::to_string(ev.issues.size()) + " input problems.</p>\n";

  // Rows per method (all datasets pooled) for the curves.
  std::map<std::string, std::vector<const ProblemRow*>> by_method;
  for (const ProblemRow& r : ev.rows) by_method[r.method].push_back(&r);

  html += "<h2>Pairwise registration</h2>\n<div class=\"grid\">\n";
  {
    const std::vector<double> rre_t = range(0, 30, 0.1), rte_t = range(0, 1, 0.01);
    std::vector<PlotSeries> a, b, ecdf, vs_rot, vs_overlap;
    std::string rho_rot, rho_ov;
    for (const auto& [method, rows] : by_method) {
      a.push_back({method, rre_t, rate_below(rows, "rre_deg", rre_t)});
      b.push_back({method, rte_t, rate_below(rows, "rte_m", rte_t)});
      std::vector<double> f;
      for (const ProblemRow* r : rows)
        if (r->status == EstimateStatus::ok && std::isfinite(r->est.fontana_err)) f.push_back(r->est.fontana_err);
      std::sort(f.begin(), f.end());
      PlotSeries e{method, f, {}};
      for (std::size_t k = 0; k < f.size(); ++k) e.y.push_back(static_cast<double>(k + 1) / static_cast<double>(rows.size()));
      e.lines = false, e.steps = true;
      ecdf.push_back(e);
      PlotSeries s1{method, {}, {}}, s2{method, {}, {}};
      std::vector<double> err, rot, ov;
      for (const ProblemRow* r : rows)
        if (r->status == EstimateStatus::ok) {
          s1.x.push_back(r->init_rot_deg), s1.y.push_back(r->est.rre_deg);
          s2.x.push_back(r->overlap_src), s2.y.push_back(r->est.rre_deg);
        }
      s1.lines = s2.lines = false, s1.markers = s2.markers = true;
      const Spearman r1 = spearman(s1.y, s1.x), r2 = spearman(s2.y, s2.x);
      s1.label += " ρ=" + fmt(r1.rho, "%.2f");
      s2.label += " ρ=" + fmt(r2.rho, "%.2f");
      rho_rot += (rho_rot.empty() ? "" : ", ") + method + " ρ=" + fmt(r1.rho, "%.3f") + " (p=" + fmt(r1.p_value, "%.2g") + ")";
      rho_ov += (rho_ov.empty() ? "" : ", ") + method + " ρ=" + fmt(r2.rho, "%.3f") + " (p=" + fmt(r2.p_value, "%.2g") + ")";
      vs_rot.push_back(s1);
      vs_overlap.push_back(s2);
    }
    html += svg_plot({"plot-success-vs-rre", "Success rate vs RRE threshold", "RRE threshold (deg)", "fraction of problems"}, a);
    html += svg_plot({"plot-success-vs-rte", "Success rate vs RTE threshold", "RTE threshold (m)", "fraction of problems"}, b);
    html += svg_plot({"plot-ecdf-fontana", "ECDF of the Fontana error", "Fontana error", "fraction of problems", true}, ecdf);
    html += svg_plot({"plot-rre-vs-misalignment", "RRE vs initial rotation", "initial rotation (deg)", "RRE (deg)", false, true}, vs_rot);
    html += svg_plot({"plot-rre-vs-overlap", "RRE vs overlap", "overlap source→target", "RRE (deg)", false, true}, vs_overlap);
    html += "</div>\n<p>Spearman ρ of RRE vs initial rotation: " + xml_escape(rho_rot) + ".<br>Spearman ρ of RRE vs overlap: " + xml_escape(rho_ov) + ".</p>\n";
  }

  html += "<h2>Convergence</h2>\n<div class=\"grid\">\n";
  {
    std::vector<PlotSeries> series;
    for (const MethodRecord& m : ev.methods) {
      if (m.iterations.empty()) continue;
      std::map<int, std::vector<double>> per_iteration;
      for (const IterationRecord& r : m.iterations) per_iteration[r.iteration].push_back(r.rmse);
      PlotSeries s{m.name + " (median over problems)", {}, {}};
      for (const auto& [it, v] : per_iteration) s.x.push_back(it), s.y.push_back(quantile(v, 0.5));
      s.markers = true;
      series.push_back(s);
    }
    html += svg_plot({"plot-rmse-vs-iteration", "RMSE vs iteration (iterations.csv)", "iteration", "inlier RMSE (m)", false, true}, series);
    html += "</div>\n";
  }

  html += "<h2>Summary</h2>\n<table><tr><th>method</th><th>dataset</th><th>n</th><th>ok</th><th>success %</th><th>recall %</th>"
          "<th>RRE median (deg)</th><th>RTE median (m)</th><th>RMSE median (m)</th><th>Fontana median</th><th>Fontana Q95</th><th>runtime median (s)</th></tr>\n";
  for (const GroupSummary& g : summaries) {
    if (g.group_by != "all") continue;
    html += "<tr><td>" + xml_escape(g.method) + "</td><td>" + xml_escape(g.dataset) + "</td><td>" + std::to_string(g.n) + "</td><td>" +
            std::to_string(g.n_ok) + "</td><td>" + fmt(100 * g.success_rate, "%.1f") + "</td><td>" + fmt(100 * g.recall_rate, "%.1f") + "</td><td>" +
            fmt(g.all.at("rre_deg").median) + "</td><td>" + fmt(g.all.at("rte_m").median) + "</td><td>" + fmt(g.all.at("rmse_m").median) + "</td><td>" +
            fmt(g.all.at("fontana_err").median) + "</td><td>" + fmt(g.all.at("fontana_err").q95) + "</td><td>" + fmt(g.runtime_median_s) + "</td></tr>\n";
  }
  html += "</table>\n";

  if (!ev.trajectories.empty()) {
    html += "<h2>Multi-view trajectories</h2>\n<div class=\"grid\">\n";
    std::vector<PlotSeries> series;
    for (const TrajectoryRow& t : ev.trajectories) {
      PlotSeries s{t.method + " (" + t.errors.alignment + ")", {}, t.errors.view_position_error_m};
      for (std::size_t k = 0; k < s.y.size(); ++k) s.x.push_back(static_cast<double>(k));
      s.markers = true;
      series.push_back(s);
    }
    html += svg_plot({"plot-ate-per-view", "Position error per view after alignment", "view", "position error (m)"}, series);
    html += "</div>\n";
  }

  if (!ev.recon.empty()) {
    html += "<h2>Fused cloud vs the exact surface</h2>\n<table><tr><th>method</th><th>dataset</th><th>alignment</th><th>τ (m)</th><th>points</th>"
            "<th>accuracy mean (m)</th><th>completeness mean (m)</th><th>Chamfer-L1 (m)</th><th>precision %</th><th>recall %</th><th>F-score %</th></tr>\n";
    std::vector<PlotSeries> precision, recall;
    for (const ReconRow& r : ev.recon) {
      const ReconErrors& e = r.errors;
      html += "<tr><td>" + xml_escape(r.method) + "</td><td>" + xml_escape(r.dataset) + "</td><td>" + r.alignment + "</td><td>" + fmt(e.tau_m) + "</td><td>" +
              std::to_string(e.points_recon) + "</td><td>" + fmt(e.accuracy_mean_m) + "</td><td>" + fmt(e.completeness_mean_m) + "</td><td>" +
              fmt(e.chamfer_l1_m) + "</td><td>" + fmt(100 * e.precision, "%.1f") + "</td><td>" + fmt(100 * e.recall, "%.1f") + "</td><td>" +
              fmt(100 * e.fscore, "%.1f") + "</td></tr>\n";
      precision.push_back({r.method, e.curve_tau_m, e.curve_precision});
      recall.push_back({r.method, e.curve_tau_m, e.curve_recall});
    }
    html += "</table>\n<div class=\"grid\">\n";
    html += svg_plot({"plot-recon-precision", "Precision vs distance threshold (fused → exact)", "threshold (m)", "fraction of fused points"}, precision);
    html += svg_plot({"plot-recon-recall", "Recall vs distance threshold (exact → fused)", "threshold (m)", "fraction of exact points"}, recall);
    html += "</div>\n";
  }

  if (!ev.depth.empty()) {
    html += "<h2>Depth refinement: |depth − exact| per block (colour 0 → max of the pair; grey = no measurement)</h2>\n<div class=\"grid\">\n";
    std::map<std::string, int> shown;
    for (const DepthRow& d : ev.depth) {
      if (shown[d.method]++ >= 4) continue;
      double vmax = 0;
      for (const auto* v : {&d.refined_error, &d.input_error})
        for (float e : *v)
          if (std::isfinite(e)) vmax = std::max(vmax, static_cast<double>(e));
      const std::string tag = d.method + "-" + std::to_string(d.view);
      html += error_image("depth-error-" + tag, d.method + " view " + std::to_string(d.view) + " refined (max " + fmt(vmax) + " m)", d.refined_error,
                          d.thumb_width, d.thumb_height, vmax);
      html += error_image("depth-input-error-" + tag, "input depth", d.input_error, d.thumb_width, d.thumb_height, vmax);
    }
    html += "</div>\n";
  }

  html += "<h2>Methods and input problems</h2>\n<table><tr><th>method</th><th>dataset</th><th>scored</th><th>reason</th></tr>\n";
  for (const MethodRecord& m : ev.methods)
    html += "<tr><td>" + xml_escape(m.name) + "</td><td>" + xml_escape(m.dataset) + "</td><td>" + (m.scored ? "yes" : "no") + "</td><td>" + xml_escape(m.reason) + "</td></tr>\n";
  html += "</table>\n<ul>\n";
  std::size_t n = 0;
  for (const Issue& i : ev.issues) {
    if (++n > 200) break;
    html += "<li>" + xml_escape(i.method + " (" + i.kind + "): " + i.file + ": " + i.message) + "</li>\n";
  }
  html += "</ul>\n</body></html>\n";
  return html;
}

}  // namespace synthreg::eval
