#pragma once
// Multi-view merging (IKCP Algorithm 3, usable with any pairwise method) and the dataset-level
// drivers regrun uses for --multiview and --refine-depth (Algorithm 4). docs/ikcp.md.
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/dataset.hpp"
#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

struct MultiviewOptions {
  double overlap_distance = 0.05;  ///< m; a point "overlaps" another view if a point of it is this close
  double merged_voxel = 0.0;       ///< m; voxel_select of the merged cloud (0 = the method's voxel size)
  bool final_sweep = true;         ///< re-register every view to all others once at the end
};

struct MultiviewResult {
  std::vector<Mat4d> T_world_camera;   ///< one per view; view `anchor` keeps its initial pose (gauge)
  std::vector<std::size_t> order;      ///< the order views were added
  std::vector<std::string> status;     ///< per view: ok | failed: reason
  nlohmann::json description;          ///< what was done, for method.json
};

/// Algorithm 3: views in `clouds` (camera frames, prepared for `method`), starting at
/// `T_world_camera_init`. Order by overlap under the initial poses (greedy: the unplaced view
/// overlapping the merged set most comes next), register each next view to the merged cloud of
/// the placed ones, add it; then optionally one sweep re-registering each view to all others.
/// A view whose registration fails keeps its current pose and is reported.
[[nodiscard]] MultiviewResult merge_views(const std::vector<std::shared_ptr<const Cloud>>& clouds,
                                          const std::vector<Mat4d>& T_world_camera_init, const Registration& method,
                                          const MultiviewOptions& options, std::size_t anchor = 0);

/// regrun's --multiview: initial poses are the ground truth misplaced as in each view's first
/// problem as source (T_world_target · T_init · T_gt; view 0 is the unperturbed anchor, a view
/// that is no problem's source starts at its ground-truth pose), then merge_views.
/// `prepared` maps every view to its prepared cloud (or an error).
struct PreparedView {
  std::shared_ptr<const Cloud> cloud;
  std::string error;
};
[[nodiscard]] MultiviewResult run_multiview(const Dataset& dataset, const std::vector<Problem>& problems,
                                            const Registration& method, const std::vector<PreparedView>& prepared);

/// The fused cloud of a multi-view result: every view's depth (`depth[v]` if given, e.g. refined,
/// else the measured depth) back-projected at full resolution, placed by
/// `T_world_camera[v]` (views without a pose, or failed ones, are still placed where they are)
/// and voxel-downsampled at `voxel` (m; <= 0 keeps every point). World frame of the trajectory.
[[nodiscard]] Cloud fused_cloud(const Dataset& dataset, const std::vector<Mat4d>& T_world_camera,
                                const std::vector<std::vector<float>>& depth, double voxel);

/// regrun's --refine-depth: every view's measured depth refined with Algorithm 4 (pairs:
/// Algorithm 2), poses fixed at `merged` if given, else at the dataset's ground truth. Returns
/// one depth image (metres, 0 = none) per view.
[[nodiscard]] std::vector<std::vector<float>> run_depth_refinement(const Dataset& dataset, const std::string& method,
                                                                   const MethodParams& params,
                                                                   const std::optional<MultiviewResult>& merged);
[[nodiscard]] nlohmann::json depth_refinement_description(const std::string& method, const MethodParams& params,
                                                          bool poses_from_multiview);

}  // namespace synthreg::reg
