#pragma once
// regeval's evaluation: reads results/<method>/ folders (docs/evaluation.md),
// the dataset each ran on, and scores every output against the exact ground truth.
// docs/evaluation.md defines every quantity here.
#include <set>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "synthreg/eval/depth_metrics.hpp"
#include "synthreg/eval/recon_metrics.hpp"
#include "synthreg/eval/trajectory_metrics.hpp"
#include "synthreg/results_io.hpp"

namespace synthreg::eval {

struct EvalOptions {
  std::filesystem::path results;           ///< the results folder holding <method>/ folders
  std::filesystem::path dataset;           ///< empty: each method's method.json names it
  std::vector<std::string> methods;        ///< empty: every sub-folder except report/ and hidden ones
  double success_rte_m = 0.6;              ///< success: rte_m < this (strict) ...
  double success_rre_deg = 10.0;           ///< ... and rre_deg < this (strict), thesis thresholds
  double recall_rmse_m = 0.2;              ///< registration recall: rmse_m < this (3DMatch, exact RMSE)
  double ortho_tolerance = 1e-6;           ///< rotation defect ‖RᵀR − I‖_F accepted as is
  double repair_limit = 1e-2;              ///< ... repaired (SVD) and flagged up to this, invalid above
  std::size_t max_points = 0;              ///< 0: every exact source point; else a raster (scans: firing) order stride subsample to at most this
  Alignment alignment = Alignment::umeyama_se3;
  DepthRange depth_range;
  bool depth_overlap = false;              ///< depth metrics only on pixels another view of the dataset sees (exact geometry)
  ReconOptions recon;                      ///< fused.ply scoring: τ and the voxel size
  bool threedmatch_compat = false;         ///< also the 3DMatch .info approximation of the RMSE and its recall (p <= recall², non-strict)
  bool failed_as_initial = false;          ///< errors of failed rows: the initial guess's (Fontana) instead of NaN
  int threads = 0;                         ///< 0: all cores
  std::set<std::uint64_t> problems;        ///< --problems: score these ids; empty: what method.json says was run
};

/// Errors of one transform against the truth.
struct PairErrors {
  double rre_deg = 0, rte_m = 0, rmse_m = 0, mae_m = 0, fontana_err = 0;
};

/// One row of per_problem.csv.
struct ProblemRow {
  std::string method, dataset, scene, sensor;
  std::uint64_t id = 0;
  std::size_t source = 0, target = 0;
  EstimateStatus status = EstimateStatus::missing;
  std::string reason;
  std::string format;               ///< estimates.csv | 3dmatch_log | fontana | (missing)
  double runtime_s = 0;
  PairErrors est, init;             ///< the estimate's errors; the initial guess T_init·T_gt's errors
  std::size_t points = 0, fontana_excluded = 0;
  bool success = false, recalled = false;
  double rmse_3dmatch = std::numeric_limits<double>::quiet_NaN();  ///< sqrt(p) of the .info approximation (--3dmatch-compat)
  bool recalled_3dmatch = false;
  double init_rot_deg = 0, init_trans_m = 0;   ///< T_init's angle and translation, from problems.csv
  double overlap_src = 0, overlap_tgt = 0;     ///< pairs.csv overlap source→target and target→source
  double defect = 0;                            ///< ‖RᵀR − I‖_F as written
  bool repaired = false;
};

/// Something wrong with the input that did not stop the evaluation; counted in the report.
struct Issue {
  std::string method, kind, file, message;  ///< kind: missing_method, no_dataset, dataset_mismatch, empty_method, reader, broken_row, unknown_id, duplicate_id, missing_rows, trajectory, depth, reconstruction, reconstruction
  std::size_t count = 1;
};

struct TrajectoryRow {
  std::string method, dataset, file;
  TrajectoryErrors errors;
};

/// A method's fused cloud (fused.ply) against the exact surface: the union of every view's
/// exact points in the world frame (image views: exact depth back-projected; scan views: beam
/// direction · range_gt).
struct ReconRow {
  std::string method, dataset, file;
  std::string alignment;   ///< the trajectory's alignment applied to the cloud, or "none" (dataset world frame)
  ReconErrors errors;
};

struct DepthRow {
  std::string method, dataset;
  std::size_t view = 0;
  DepthErrors refined, input;
  double fraction_improved = 0;
  /// |depth − gt| averaged over blocks of the image (NaN where no pixel is valid), for the
  /// report's error images: thumb_width × thumb_height, raster order.
  int thumb_width = 0, thumb_height = 0;
  std::vector<float> refined_error, input_error;
};

struct MethodRecord {
  std::string name, dataset;        ///< dataset: the dataset folder's name
  std::filesystem::path folder;
  bool scored = false;
  std::string reason;               ///< why it was not scored
  std::vector<std::string> inputs;  ///< files read
  std::vector<IterationRecord> iterations;
  std::size_t problems_run = 0;     ///< problems the folder is scored over (its run's selection and shard)
  std::size_t problems_total = 0;   ///< problems of the dataset
};

struct DatasetRecord {
  std::string name, scene, sensor, sha256;
  std::filesystem::path root;
  std::size_t views = 0, problems = 0;
};

struct Evaluation {
  EvalOptions options;
  std::vector<ProblemRow> rows;
  std::vector<Issue> issues;
  std::vector<TrajectoryRow> trajectories;
  std::vector<ReconRow> recon;
  std::vector<DepthRow> depth;
  std::vector<MethodRecord> methods;
  std::vector<DatasetRecord> datasets;
  double seconds = 0;
};

/// Runs the whole evaluation. Throws synthreg::Error only when there is nothing to score
/// (no results folder, no method folder, no method with a usable output), with the reason.
[[nodiscard]] Evaluation evaluate(const EvalOptions& options);

/// Several results folders scored as one: `evaluate` of each (options.results replaced), rows,
/// issues and records concatenated in folder order, so the summary has a column per dataset
/// (the Comparative Evaluation thesis's tables, docs/evaluation.md "Several results folders"). Throws synthreg::Error,
/// naming the folder, when one has nothing to score, when two folders hold the same method on
/// the same dataset (shards: `regeval merge` first), or when two different datasets have the
/// same folder name (the column label).
[[nodiscard]] Evaluation evaluate_folders(const EvalOptions& options, const std::vector<std::filesystem::path>& results);

}  // namespace synthreg::eval
