#include "synthreg/eval/evaluate.hpp"

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <iterator>
#include <map>
#include <cmath>
#include <memory>
#include <optional>
#include <set>
#include <utility>

#include "synthreg/dataset.hpp"
#include "synthreg/dataset_identity.hpp"
#include "synthreg/error.hpp"
#include "synthreg/problem_selection.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/eval/cloud_metrics.hpp"
#include "synthreg/eval/pose_metrics.hpp"
#include "synthreg/eval/readers.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/sha256.hpp"

namespace synthreg::eval {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A dataset as the evaluation needs it, loaded once however many methods ran on it.
struct DatasetContext {
  Dataset dataset;
  DatasetRecord record;
  std::vector<Problem> problems;
  std::map<std::uint64_t, std::size_t> problem_index;
  std::map<std::pair<std::size_t, std::size_t>, double> overlaps;
  std::vector<std::unique_ptr<SourcePoints>> points;  ///< per view, built on first use
  bool points_ready = false;
  std::optional<std::vector<Vec3d>> surface;  ///< the exact surface in the world frame, built on first use
  std::optional<std::vector<std::vector<float>>> exact_depths;  ///< every view's exact depth (--depth-overlap), on first use
  std::map<std::size_t, std::vector<std::uint8_t>> seen;        ///< per view: pixels another view sees, on first use
  std::optional<DatasetIdentity> identity;                      ///< its files' hashes, on first use
};

/// Why results recorded with `info` are not results for the dataset at `root`, or empty. With
/// the identity regrun records, any copy or move whose files hash the same is that dataset;
/// without one (older or outside results), a recorded sha256 of dataset.json, else the path.
std::string dataset_mismatch(DatasetContext& ctx, const MethodInfo& info, const fs::path& root, const EvalOptions& options) {
  if (info.identity) {
    if (!ctx.identity) ctx.identity = dataset_identity(ctx.dataset);
    const std::string file = info.identity->first_difference(*ctx.identity);
    if (file.empty()) return {};
    return "results for a different dataset: " + file + " is not the same in " + root.string() +
           " as in the dataset the results were run on (" + info.dataset.string() + "; method.json's dataset.identity)";
  }
  if (!info.dataset_sha256.empty() && info.dataset_sha256 != ctx.record.sha256)
    return "results for a different dataset: method.json's dataset sha256 " + info.dataset_sha256 + " is not the sha256 of " +
           (root / "dataset.json").string() + " (" + ctx.record.sha256 + ")";
  if (info.dataset_sha256.empty() && !info.dataset.empty() && !options.dataset.empty() &&
      fs::weakly_canonical(info.dataset) != fs::weakly_canonical(options.dataset))
    return "results for a different dataset: method.json names " + info.dataset.string() + ", --dataset is " + options.dataset.string() +
           " (record dataset.sha256 in method.json to match copies)";
  return {};
}

/// The problems a results folder is scored over, as indices into ctx.problems: regeval's
/// --problems, else the selection and shard method.json records, else all of them. Ids of the
/// selection the dataset lacks are returned in `absent`.
std::vector<std::size_t> problem_scope(const DatasetContext& ctx, const MethodInfo& info, const EvalOptions& options,
                                       std::vector<std::uint64_t>& absent) {
  const bool own = !options.problems.empty();
  const std::vector<Problem> chosen =
      select_problems(ctx.problems, own ? options.problems : info.selection, own ? std::nullopt : info.shard, &absent);
  std::vector<std::size_t> scope;
  scope.reserve(chosen.size());
  for (const Problem& p : chosen) scope.push_back(ctx.problem_index.at(p.id));
  return scope;
}

// The pixels of `view` another view of the dataset also sees (--depth-overlap), once per view
// for all methods.
const std::vector<std::uint8_t>& depth_overlap(DatasetContext& ctx, std::size_t view) {
  if (const auto it = ctx.seen.find(view); it != ctx.seen.end()) return it->second;
  if (!ctx.exact_depths) {
    std::vector<std::vector<float>> depths(ctx.dataset.views.size());
    for (std::size_t v = 0; v < depths.size(); ++v) depths[v] = read_exact_depth(ctx.dataset, v);
    ctx.exact_depths = std::move(depths);
  }
  std::vector<Mat4d> poses;
  for (const auto& v : ctx.dataset.views) poses.push_back(v.T_world_camera);
  return ctx.seen[view] = seen_by_other_views(ctx.dataset.intrinsics, *ctx.exact_depths, poses, view);
}

PairErrors errors_of(const CloudErrors& c, const Mat4d& T_gt, const Mat4d& T) {
  PairErrors e;
  e.rre_deg = rre_deg(T_gt.topLeftCorner<3, 3>(), T.topLeftCorner<3, 3>());
  e.rte_m = rte_m(T_gt, T);
  e.rmse_m = c.rmse_m, e.mae_m = c.mae_m, e.fontana_err = c.fontana_err;
  return e;
}

// Block-averaged |depth − gt| for the report's error images, at most 80 blocks wide.
std::vector<float> error_thumbnail(const std::vector<float>& depth, const std::vector<float>& gt, int width, int height, int block,
                                   const DepthRange& range) {
  const int tw = (width + block - 1) / block, th = (height + block - 1) / block;
  std::vector<double> sum(static_cast<std::size_t>(tw * th), 0.0);
  std::vector<int> count(sum.size(), 0);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
      const double g = gt[i], d = depth[i];
      if (!(g > 0) || g < range.min_m || g > range.max_m || !(d > 0) || !std::isfinite(d)) continue;
      const std::size_t t = static_cast<std::size_t>((v / block) * tw + u / block);
      sum[t] += std::fabs(d - g);
      ++count[t];
    }
  std::vector<float> out(sum.size());
  for (std::size_t t = 0; t < sum.size(); ++t) out[t] = count[t] ? static_cast<float>(sum[t] / count[t]) : std::numeric_limits<float>::quiet_NaN();
  return out;
}

PairErrors nan_errors() { return {kNaN, kNaN, kNaN, kNaN, kNaN}; }

// The exact points of one view in its own frame (camera or sensor), the one point set every
// metric over exact geometry uses (docs/evaluation.md "Points"): an image view back-projects its
// exact depth, a scan view takes each return's beam direction · range_gt (read_exact_scan_points,
// returns without an exact range skipped). `max_points` > 0 keeps every k-th valid point in raster
// (images) or beam firing (scans) order, k = ⌈valid / max_points⌉: deterministic.
std::vector<Vec3d> exact_view_points(const Dataset& dataset, std::size_t view, std::size_t max_points) {
  const auto stride_for = [&](std::size_t valid) {
    return max_points > 0 ? std::max<std::size_t>(1, (valid + max_points - 1) / max_points) : std::size_t{1};
  };
  if (dataset.is_scan()) {
    std::vector<Vec3d> points = read_exact_scan_points(dataset, view);
    const std::size_t stride = stride_for(points.size());
    std::size_t kept = 0;
    for (std::size_t i = 0; i < points.size(); i += stride) points[kept++] = points[i];
    points.resize(kept);
    return points;
  }
  const std::vector<float> depth = read_exact_depth(dataset, view);
  std::size_t valid = 0;
  if (max_points > 0)
    for (float z : depth) valid += z > 0;
  return back_project(depth, dataset.intrinsics, stride_for(valid));
}

// The exact points of every view some problem uses as its source, once per view.
void prepare_points(DatasetContext& ctx, const EvalOptions& options) {
  if (ctx.points_ready) return;
  ctx.points.resize(ctx.dataset.views.size());
  std::vector<std::size_t> sources;
  for (const Problem& p : ctx.problems) sources.push_back(p.source);
  std::sort(sources.begin(), sources.end());
  sources.erase(std::unique(sources.begin(), sources.end()), sources.end());
  std::vector<std::string> errors(sources.size());
  tbb::parallel_for(std::size_t{0}, sources.size(), [&](std::size_t k) {
    try {
      ctx.points[sources[k]] = std::make_unique<SourcePoints>(make_source_points(exact_view_points(ctx.dataset, sources[k], options.max_points)));
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) throw Error(e);
  ctx.points_ready = true;
}

// Every view's exact points in the world frame, once per dataset.
const std::vector<Vec3d>& exact_surface(DatasetContext& ctx) {
  if (ctx.surface) return *ctx.surface;
  const std::size_t n = ctx.dataset.views.size();
  std::vector<std::vector<Vec3d>> per_view(n);
  std::vector<std::string> errors(n);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t v) {
    try {
      const Mat4d& T = ctx.dataset.views[v].T_world_camera;
      per_view[v] = exact_view_points(ctx.dataset, v, 0);
      for (Vec3d& p : per_view[v]) p = T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
    } catch (const std::exception& e) {
      errors[v] = e.what();
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) throw Error(e);
  std::vector<Vec3d> all;
  for (const auto& v : per_view) all.insert(all.end(), v.begin(), v.end());
  ctx.surface = std::move(all);
  return *ctx.surface;
}

std::string dataset_name(const fs::path& root) {
  fs::path p = root;
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

// One method's pairwise estimates by problem id, from whichever formats the folder holds.
struct Candidate {
  Estimate estimate;
  std::string format, file;
  bool is_correction = false;  ///< Fontana: estimate holds T_corr, applied after T_init·T_gt
};

}  // namespace

Evaluation evaluate(const EvalOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<tbb::global_control> threads;
  if (options.threads > 0) threads.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(options.threads));

  Evaluation ev;
  ev.options = options;
  if (!fs::is_directory(options.results)) throw Error(options.results.string() + ": not a folder (expected results/<method>/ folders)");

  std::vector<std::string> names = options.methods;
  if (names.empty()) {
    for (const auto& entry : fs::directory_iterator(options.results)) {
      const std::string n = entry.path().filename().string();
      if (entry.is_directory() && n != "report" && !n.empty() && n[0] != '.') names.push_back(n);
    }
    std::sort(names.begin(), names.end());
  }
  if (names.empty()) throw Error(options.results.string() + ": no method folders (expected results/<method>/ with estimates.csv, a .log, trajectory.txt or depth/)");

  std::map<std::string, std::unique_ptr<DatasetContext>> contexts;  // by canonical dataset path
  auto open_context = [&](const fs::path& root) -> DatasetContext& {
    const std::string key = fs::weakly_canonical(root).string();
    auto it = contexts.find(key);
    if (it != contexts.end()) return *it->second;
    auto ctx = std::make_unique<DatasetContext>();
    ctx->dataset = open_dataset(root);
    ctx->problems = read_dataset_problems(ctx->dataset);
    for (std::size_t k = 0; k < ctx->problems.size(); ++k) ctx->problem_index[ctx->problems[k].id] = k;
    ctx->overlaps = read_pair_overlaps(root / "pairs.csv");
    DatasetRecord& r = ctx->record;
    r.root = root;
    r.name = dataset_name(root);
    r.sensor = ctx->dataset.sensor;
    if (ctx->dataset.manifest.contains("scene") && ctx->dataset.manifest["scene"].contains("path") &&
        ctx->dataset.manifest["scene"]["path"].is_string())
      r.scene = fs::path(ctx->dataset.manifest["scene"]["path"].get<std::string>()).stem().string();
    r.sha256 = sha256_file(root / "dataset.json");
    r.views = ctx->dataset.views.size();
    r.problems = ctx->problems.size();
    ev.datasets.push_back(r);
    return *contexts.emplace(key, std::move(ctx)).first->second;
  };

  for (const std::string& name : names) {
    check_interrupted();  // SIGINT / SIGTERM: per method and per problem (regeval exits 130 / 143)
    MethodRecord m;
    m.name = name;
    m.folder = options.results / name;
    auto issue = [&](const std::string& kind, const fs::path& file, const std::string& message, std::size_t count = 1) {
      ev.issues.push_back({name, kind, file.string(), message, count});
    };
    auto skip = [&](const std::string& kind, const fs::path& file, const std::string& why) {
      m.reason = why;
      issue(kind, file, why);
      ev.methods.push_back(m);
    };
    if (!fs::is_directory(m.folder)) {
      skip("missing_method", m.folder, "method folder does not exist");
      continue;
    }

    // The dataset: --dataset, else method.json's; a recorded sha256 or path that disagrees is a different dataset.
    MethodInfo info;
    const fs::path method_json = m.folder / "method.json";
    if (fs::exists(method_json)) {
      try {
        info = read_method_json(method_json);
        m.inputs.push_back("method.json");
      } catch (const Error& e) {
        if (options.dataset.empty()) {
          skip("no_dataset", method_json, e.what());
          continue;
        }
        issue("reader", method_json, e.what());
      }
    }
    fs::path root = options.dataset.empty() ? info.dataset : options.dataset;
    if (root.empty()) {
      skip("no_dataset", method_json, "no dataset: method.json does not name one and --dataset was not given");
      continue;
    }
    DatasetContext* ctx = nullptr;
    try {
      ctx = &open_context(root);
    } catch (const Error& e) {
      skip("no_dataset", root / "dataset.json", e.what());
      continue;
    }
    m.dataset = ctx->record.name;
    if (const std::string why = dataset_mismatch(*ctx, info, root, options); !why.empty()) {
      skip("dataset_mismatch", method_json, why);
      continue;
    }
    std::vector<std::uint64_t> not_problems;
    const std::vector<std::size_t> scope = problem_scope(*ctx, info, options, not_problems);
    m.problems_run = scope.size();
    m.problems_total = ctx->problems.size();
    for (const std::uint64_t id : not_problems)
      issue("unknown_id", options.problems.empty() ? method_json : options.results,
            "problem " + std::to_string(id) + " of the selection is not a problem of dataset " + ctx->record.name);

    // Pairwise estimates, from every format the folder holds; the first row for an id wins.
    std::map<std::uint64_t, Candidate> by_id;
    bool pairwise = false;
    auto offer = [&](const Candidate& c, std::size_t line) {
      if (!ctx->problem_index.count(c.estimate.id)) {
        issue("unknown_id", c.file, "line " + std::to_string(line) + ": id " + std::to_string(c.estimate.id) + " is not a problem of dataset " + ctx->record.name);
        return;
      }
      if (by_id.count(c.estimate.id)) {
        issue("duplicate_id", c.file, "line " + std::to_string(line) + ": a second row for id " + std::to_string(c.estimate.id) + " (the first is kept)");
        return;
      }
      if (c.estimate.status == EstimateStatus::invalid_output) issue("broken_row", c.file, c.estimate.reason);
      by_id.emplace(c.estimate.id, c);
    };
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(m.folder))
      if (entry.is_regular_file()) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      const std::string fname = f.filename().string();
      try {
        if (fname == "estimates.csv") {
          pairwise = true;
          m.inputs.push_back(fname);
          const EstimatesFile file = read_estimates_csv(f);
          for (const ReadIssue& i : file.issues) issue("reader", f, i.message);
          for (std::size_t k = 0; k < file.rows.size(); ++k) offer({file.rows[k], "estimates.csv", f.string(), false}, file.lines[k]);
        } else if (f.extension() == ".log" && fname != "trajectory.log") {
          pairwise = true;
          m.inputs.push_back(fname);
          const LogPairFile file = read_pairwise_log(f);
          for (const ReadIssue& i : file.issues) issue("reader", f, i.message);
          for (const LogPairEntry& e : file.entries) {
            bool used = false;
            for (const Problem& p : ctx->problems)  // every problem of the pair (source = j, target = i)
              if (p.source == e.j && p.target == e.i) {
                Candidate c{Estimate(), "3dmatch_log", f.string(), false};
                c.estimate.id = p.id;
                c.estimate.runtime_s = kNaN;
                c.estimate.T_target_source = e.T;
                if (!e.valid) c.estimate.status = EstimateStatus::invalid_output, c.estimate.reason = e.reason;
                offer(c, e.line);
                used = true;
              }
            if (!used)
              issue("unknown_id", f, "line " + std::to_string(e.line) + ": no problem registers view " + std::to_string(e.j) + " onto view " + std::to_string(e.i));
          }
        } else if (fname.size() > 11 && fname.substr(fname.size() - 11) == "_result.txt") {
          pairwise = true;
          m.inputs.push_back(fname);
          const FontanaFile file = read_fontana_results(f);
          for (const ReadIssue& i : file.issues) issue("reader", f, i.message);
          for (const FontanaRow& r : file.rows) {
            Candidate c{Estimate(), "fontana", f.string(), true};
            c.estimate.id = r.id;
            c.estimate.status = r.status;
            c.estimate.reason = r.reason;
            c.estimate.runtime_s = kNaN;
            c.estimate.T_target_source = r.T_correction;
            offer(c, r.line);
          }
        } else if (fname == "iterations.csv") {
          m.inputs.push_back(fname);
          IterationsFile file = read_iterations_csv(f);
          for (const ReadIssue& i : file.issues) issue("reader", f, i.message);
          m.iterations = std::move(file.rows);
        }
      } catch (const Error& e) {
        issue("reader", f, e.what());
      }
    }

    bool scored_something = false;
    if (pairwise) {
      try {
        prepare_points(*ctx, options);
      } catch (const Error& e) {
        skip("no_dataset", root, std::string("cannot read the exact source points: ") + e.what());
        continue;
      }
      const std::size_t first = ev.rows.size();
      ev.rows.resize(first + scope.size());
      tbb::parallel_for(std::size_t{0}, scope.size(), [&](std::size_t k) {
        check_interrupted();
        const Problem& p = ctx->problems[scope[k]];
        ProblemRow& row = ev.rows[first + k];
        row.method = name, row.dataset = ctx->record.name, row.scene = ctx->record.scene, row.sensor = ctx->record.sensor;
        row.id = p.id, row.source = p.source, row.target = p.target;
        row.init_rot_deg = p.rot_deg, row.init_trans_m = p.trans_m;
        const auto ov = ctx->overlaps.find({p.source, p.target});
        const auto ov_back = ctx->overlaps.find({p.target, p.source});
        row.overlap_src = ov != ctx->overlaps.end() ? ov->second : p.overlap;
        row.overlap_tgt = ov_back != ctx->overlaps.end() ? ov_back->second : kNaN;
        const SourcePoints& points = *ctx->points[p.source];
        row.points = points.size();
        row.fontana_excluded = points.fontana_excluded;
        const Mat4d T_gt = ctx->dataset.T_target_source(p.source, p.target);
        const Mat4d T_start = p.T_init * T_gt;
        // Decide the estimate first, so that it and the initial guess share one pass over the points.
        std::optional<Mat4d> T_est;
        const auto it = by_id.find(p.id);
        if (it == by_id.end()) {
          row.status = EstimateStatus::missing;
          row.reason = "no result row for this problem";
          row.runtime_s = kNaN;
        } else {
          const Candidate& c = it->second;
          row.format = c.format;
          row.status = c.estimate.status;
          row.reason = c.estimate.reason;
          row.runtime_s = c.estimate.runtime_s;
          if (row.status == EstimateStatus::ok) {
            const RigidCheck check = check_rigid(c.estimate.T_target_source, options.ortho_tolerance, options.repair_limit);
            row.defect = check.defect;
            if (!check.valid) {
              row.status = EstimateStatus::invalid_output;
              row.reason = "estimate: " + check.reason;
            } else {
              row.repaired = check.repaired;
              T_est = c.is_correction ? Mat4d(check.T * T_start) : check.T;  // Fontana: a correction after T_init·T_gt
            }
          }
        }
        const std::vector<CloudErrors> cloud = cloud_errors(points, T_gt, T_est ? std::vector<Mat4d>{T_start, *T_est} : std::vector<Mat4d>{T_start});
        row.init = errors_of(cloud[0], T_gt, T_start);
        if (T_est) {
          row.est = errors_of(cloud[1], T_gt, *T_est);
          row.success = row.est.rte_m < options.success_rte_m && row.est.rre_deg < options.success_rre_deg;
          row.recalled = row.est.rmse_m < options.recall_rmse_m;
          if (options.threedmatch_compat) {
            const double p3 = threedmatch_p(points, rigid_inverse(T_gt) * *T_est);
            row.rmse_3dmatch = std::sqrt(p3);
            row.recalled_3dmatch = p3 <= options.recall_rmse_m * options.recall_rmse_m;  // mrEvaluateRegistration: p <= err2
          }
        } else {
          row.est = options.failed_as_initial ? row.init : nan_errors();
        }
      });
      std::size_t missing = 0, repaired = 0;
      for (std::size_t k = first; k < ev.rows.size(); ++k) {
        missing += ev.rows[k].status == EstimateStatus::missing;
        repaired += ev.rows[k].repaired;
        if (ev.rows[k].status == EstimateStatus::invalid_output && ev.rows[k].reason.starts_with("estimate: "))
          issue("broken_row", m.folder, "problem " + std::to_string(ev.rows[k].id) + ": " + ev.rows[k].reason);
      }
      if (missing) issue("missing_rows", m.folder, std::to_string(missing) + " of " + std::to_string(scope.size()) + " problems have no result row", missing);
      if (repaired) issue("repaired", m.folder, std::to_string(repaired) + " estimates were re-orthonormalised (small rotation defect)", repaired);
      scored_something = scored_something || missing < scope.size();
    }

    // Multi-view trajectory.
    std::optional<TrajectoryErrors> first_trajectory;  // its alignment also places fused.ply
    for (const char* tname : {"trajectory.txt", "trajectory.log", "trajectory_kitti.txt"}) {
      const fs::path f = m.folder / tname;
      if (!fs::exists(f)) continue;
      m.inputs.push_back(tname);
      try {
        const std::vector<std::optional<Mat4d>> poses = read_trajectory(f, ctx->dataset.views.size());
        std::vector<Mat4d> gt, est;
        std::size_t absent = 0;
        for (std::size_t v = 0; v < poses.size(); ++v) {
          if (!poses[v]) {
            ++absent;
            continue;
          }
          const RigidCheck check = check_rigid(*poses[v], options.ortho_tolerance, options.repair_limit);
          if (!check.valid) throw Error(f.string() + ": view " + std::to_string(v) + ": " + check.reason);
          gt.push_back(ctx->dataset.views[v].T_world_camera);
          est.push_back(check.T);
        }
        if (absent) issue("trajectory", f, std::to_string(absent) + " views have no pose; scored over the others", absent);
        TrajectoryRow t{name, ctx->record.name, tname, trajectory_errors(gt, est, options.alignment, options.success_rte_m, options.success_rre_deg)};
        ev.trajectories.push_back(t);
        if (!first_trajectory) first_trajectory = t.errors;
        scored_something = true;
      } catch (const Error& e) {
        issue("trajectory", f, e.what());
      }
    }

    // Fused multi-view cloud, in the frame of the trajectory (aligned as the trajectory was) or,
    // without one, in the dataset's world frame.
    if (const fs::path f = m.folder / "fused.ply"; fs::exists(f)) {
      m.inputs.push_back("fused.ply");
      try {
        const PointCloud cloud = read_ply(f);
        const Mat4d A = first_trajectory ? first_trajectory->T_align : Mat4d::Identity();
        std::vector<Vec3d> points;
        points.reserve(cloud.size());
        for (const Vec3f& p : cloud.points) {
          if (!p.allFinite()) throw Error(f.string() + ": point " + std::to_string(points.size()) + " is not finite");
          points.push_back(A.topLeftCorner<3, 3>() * p.cast<double>() + A.topRightCorner<3, 1>());
        }
        ReconRow r{name, ctx->record.name, "fused.ply", first_trajectory ? first_trajectory->alignment : "none", {}};
        r.errors = recon_errors(points, exact_surface(*ctx), options.recon);
        ev.recon.push_back(r);
        scored_something = true;
      } catch (const std::exception& e) {
        issue("reconstruction", f, e.what());
      }
    }

    // Refined depth images.
    const fs::path depth_dir = m.folder / "depth";
    if (fs::is_directory(depth_dir)) {
      std::vector<fs::path> images;
      for (const auto& entry : fs::directory_iterator(depth_dir))
        if (entry.is_regular_file() && (entry.path().extension() == ".png" || entry.path().extension() == ".exr")) images.push_back(entry.path());
      std::sort(images.begin(), images.end());
      m.inputs.push_back("depth/ (" + std::to_string(images.size()) + " images)");
      for (const fs::path& f : images) {
        try {
          const std::string stem = f.stem().string();
          if (stem.empty() || stem.find_first_not_of("0123456789") != std::string::npos) throw Error(f.string() + ": file name is not a view index (NNNNNN)");
          const std::size_t view = std::stoul(stem);
          if (view >= ctx->dataset.views.size()) throw Error(f.string() + ": view " + stem + " does not exist");
          const double scale = info.depth_scale > 0 ? info.depth_scale : ctx->dataset.depth_scale;
          const std::vector<float> refined = read_depth_image(f, ctx->dataset.intrinsics.width, ctx->dataset.intrinsics.height, scale);
          std::vector<float> gt = read_exact_depth(ctx->dataset, view);
          if (options.depth_overlap) {  // score only what another view sees: the rest has nothing to refine against
            const std::vector<std::uint8_t>& seen = depth_overlap(*ctx, view);
            for (std::size_t i = 0; i < gt.size(); ++i)
              if (!seen[i]) gt[i] = 0.f;
          }
          const std::vector<float> input = read_measured_depth(ctx->dataset, view);
          DepthRow d;
          d.method = name, d.dataset = ctx->record.name, d.view = view;
          d.refined = depth_errors(refined, gt, options.depth_range);
          d.input = depth_errors(input, gt, options.depth_range);
          d.fraction_improved = fraction_improved(refined, input, gt, options.depth_range);
          const int w = ctx->dataset.intrinsics.width, h = ctx->dataset.intrinsics.height, block = std::max(1, (w + 79) / 80);
          d.thumb_width = (w + block - 1) / block, d.thumb_height = (h + block - 1) / block;
          d.refined_error = error_thumbnail(refined, gt, w, h, block, options.depth_range);
          d.input_error = error_thumbnail(input, gt, w, h, block, options.depth_range);
          ev.depth.push_back(d);
          scored_something = true;
        } catch (const std::exception& e) {
          issue("depth", f, e.what());
        }
      }
    }

    if (!scored_something) {
      const std::string why = pairwise ? "no usable result row" : "nothing to score (no estimates.csv, pairwise .log, *_result.txt, trajectory, fused.ply or depth/)";
      skip("empty_method", m.folder, why);
      continue;
    }
    m.scored = true;
    ev.methods.push_back(m);
  }

  bool any = std::any_of(ev.methods.begin(), ev.methods.end(), [](const MethodRecord& m) { return m.scored; });
  if (!any) {
    std::string why;
    for (const Issue& i : ev.issues)
      if (i.kind != "missing_rows") why += "\n  " + i.method + ": " + i.file + ": " + i.message;
    throw Error(options.results.string() + ": nothing to score" + why);
  }
  ev.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ev;
}

Evaluation evaluate_folders(const EvalOptions& options, const std::vector<fs::path>& results) {
  if (results.empty()) throw Error("no results folder given");
  if (results.size() == 1) {
    EvalOptions one = options;
    one.results = results.front();
    return evaluate(one);
  }
  Evaluation all;
  all.options = options;
  all.options.results = results.front();
  std::map<std::pair<std::string, std::string>, fs::path> scored;  // (method, dataset) -> folder
  auto append = [](auto& to, auto& from) { to.insert(to.end(), std::make_move_iterator(from.begin()), std::make_move_iterator(from.end())); };
  for (const fs::path& folder : results) {
    EvalOptions one = options;
    one.results = folder;
    Evaluation ev;
    try {
      ev = evaluate(one);
    } catch (const Interrupted&) {
      throw;
    } catch (const Error& e) {
      throw Error(folder.string() + ": " + e.what());
    }
    for (DatasetRecord& d : ev.datasets) {
      const auto same_name = std::find_if(all.datasets.begin(), all.datasets.end(), [&](const DatasetRecord& o) { return o.name == d.name; });
      if (same_name == all.datasets.end()) {
        all.datasets.push_back(std::move(d));
      } else if (same_name->sha256 != d.sha256) {
        throw Error(folder.string() + ": its dataset " + d.root.string() + " and " + same_name->root.string() +
                    " are different datasets with the same folder name '" + d.name + "' (the report's column label): rename one");
      }
    }
    for (const MethodRecord& m : ev.methods) {
      if (!m.scored) continue;
      const auto [it, fresh] = scored.emplace(std::make_pair(m.name, m.dataset), m.folder);
      if (!fresh)
        throw Error(m.folder.string() + ": method '" + m.name + "' on dataset '" + m.dataset + "' is also in " + it->second.string() +
                    " (shards of one run: join them with `regeval merge` first)");
    }
    append(all.rows, ev.rows);
    append(all.issues, ev.issues);
    append(all.trajectories, ev.trajectories);
    append(all.recon, ev.recon);
    append(all.depth, ev.depth);
    append(all.methods, ev.methods);
    all.seconds += ev.seconds;
  }
  return all;
}

}  // namespace synthreg::eval
