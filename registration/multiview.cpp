// Multi-view merging (Algorithm 3) and the dataset-level depth refinement (Algorithm 4).
#include "synthreg/registration/multiview.hpp"

#include <algorithm>
#include <cmath>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/depth_refine.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/registration/preprocess.hpp"

namespace synthreg::reg {

namespace {

/// Appends `from` to `to`; an attribute survives only if both carry it.
void append(Cloud& to, const Cloud& from) {
  const bool first = to.empty();
  const auto cat = [&](auto& a, const auto& b) {
    if (first) a = b;
    else if (!a.empty() && !b.empty()) a.insert(a.end(), b.begin(), b.end());
    else a.clear();
  };
  cat(to.normals, from.normals);
  cat(to.colors, from.colors);
  cat(to.covariances, from.covariances);
  to.points.insert(to.points.end(), from.points.begin(), from.points.end());
  to.pixels.clear();
  to.intensities.clear();
}

/// Fraction of `a`'s points (world) within `d` of a point of `b` (tree over b's world points).
double overlap(const std::vector<Vec3d>& a, const KdTree& b, double d) {
  if (a.empty()) return 0.0;
  std::size_t hits = 0;
  for (std::size_t i = 0; i < a.size(); i += 4) {  // every 4th point is plenty for ordering
    std::size_t j = 0;
    double d2 = 0;
    if (b.nearest(a[i], j, d2) && d2 <= d * d) ++hits;
  }
  return static_cast<double>(hits) / static_cast<double>((a.size() + 3) / 4);
}

}  // namespace

MultiviewResult merge_views(const std::vector<std::shared_ptr<const Cloud>>& clouds, const std::vector<Mat4d>& T_init,
                            const Registration& method, const MultiviewOptions& options, std::size_t anchor) {
  const std::size_t n = clouds.size();
  if (T_init.size() != n) throw Error("merge_views: " + std::to_string(n) + " clouds but " + std::to_string(T_init.size()) + " poses");
  MultiviewResult out;
  out.T_world_camera = T_init;
  out.status.assign(n, "ok");
  if (n == 0) return out;
  if (anchor >= n) throw Error("merge_views: anchor view out of range");
  const double voxel = options.merged_voxel > 0 ? options.merged_voxel : method.needs().voxel_size;
  std::vector<std::vector<Vec3d>> world(n);
  for (std::size_t v = 0; v < n; ++v)
    if (clouds[v]) world[v] = transformed(*clouds[v], T_init[v]).points;

  std::vector<bool> placed(n, false);
  placed[anchor] = true;
  out.order.push_back(anchor);
  for (std::size_t v = 0; v < n; ++v)
    if (!clouds[v] || clouds[v]->empty()) out.status[v] = "failed: no cloud";
  Cloud merged = transformed(*clouds[anchor], T_init[anchor]);
  const auto merged_target = [&] { return voxel > 0 ? voxel_select(merged, voxel) : merged; };
  while (out.order.size() < n) {
    // Next: the unplaced view that overlaps the merged views most under the initial poses.
    std::vector<Vec3d> merged_init;
    for (const std::size_t p : out.order) merged_init.insert(merged_init.end(), world[p].begin(), world[p].end());
    const KdTree tree(merged_init);
    std::size_t best = n;
    double best_overlap = -1.0;
    for (std::size_t v = 0; v < n; ++v) {
      if (placed[v]) continue;
      const double o = overlap(world[v], tree, options.overlap_distance);
      if (o > best_overlap) {
        best_overlap = o;
        best = v;
      }
    }
    placed[best] = true;
    out.order.push_back(best);
    if (!clouds[best] || clouds[best]->empty()) continue;
    const Cloud target = merged_target();
    const RegistrationResult r = method.align(*clouds[best], target, out.T_world_camera[best]);
    if (r.status == Status::ok && r.T_target_source.allFinite()) out.T_world_camera[best] = r.T_target_source;
    else out.status[best] = "failed: " + r.reason;
    append(merged, transformed(*clouds[best], out.T_world_camera[best]));
  }
  if (options.final_sweep && n > 2) {
    for (const std::size_t v : out.order) {
      if (v == anchor || !clouds[v] || clouds[v]->empty()) continue;
      Cloud others;
      for (const std::size_t o : out.order)
        if (o != v && clouds[o] && !clouds[o]->empty()) append(others, transformed(*clouds[o], out.T_world_camera[o]));
      if (voxel > 0) others = voxel_select(others, voxel);
      const RegistrationResult r = method.align(*clouds[v], others, out.T_world_camera[v]);
      if (r.status == Status::ok && r.T_target_source.allFinite()) out.T_world_camera[v] = r.T_target_source;
    }
  }
  out.description = {{"algorithm", "merging (IKCP Algorithm 3): greedy overlap order, each view registered to the merged cloud"},
                     {"anchor", anchor},
                     {"overlap_distance", options.overlap_distance},
                     {"merged_voxel", voxel},
                     {"final_sweep", options.final_sweep},
                     {"order", out.order},
                     {"status", out.status}};
  return out;
}

MultiviewResult run_multiview(const Dataset& ds, const std::vector<Problem>& problems, const Registration& method,
                              const std::vector<PreparedView>& prepared) {
  const std::size_t n = ds.views.size();
  std::vector<Mat4d> init(n);
  std::vector<std::string> init_source(n, "ground truth (no problem has this view as source)");
  std::vector<bool> set(n, false);
  for (std::size_t v = 0; v < n; ++v) init[v] = ds.views[v].T_world_camera;
  init_source[0] = "ground truth (anchor)";
  set[0] = true;
  for (const Problem& p : problems) {
    if (p.source >= n || p.target >= n || set[p.source]) continue;
    init[p.source] = ds.views[p.target].T_world_camera * p.T_init * ds.T_target_source(p.source, p.target);
    init_source[p.source] = "problem " + std::to_string(p.id);
    set[p.source] = true;
  }
  std::vector<std::shared_ptr<const Cloud>> clouds(n);
  for (std::size_t v = 0; v < n && v < prepared.size(); ++v) clouds[v] = prepared[v].cloud;
  MultiviewResult r = merge_views(clouds, init, method, MultiviewOptions{}, 0);
  r.description["initial_poses"] = init_source;
  return r;
}

std::vector<std::vector<float>> run_depth_refinement(const Dataset& ds, const std::string& method, const MethodParams& params,
                                                     const std::optional<MultiviewResult>& merged) {
  const DepthRefineOptions options = depth_refine_options(method, params);
  const DepthNoise noise = dataset_depth_noise(ds);
  std::vector<DepthView> views(ds.views.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    views[v].measured = read_measured_depth(ds, v);
    views[v].depth = views[v].measured;
    if (!ds.view(v).rgb.empty()) {
      const std::vector<std::uint8_t> rgb = read_color(ds, v);
      views[v].color.resize(views[v].measured.size());
      for (std::size_t i = 0; i < views[v].color.size(); ++i)
        views[v].color[i] = Vec3f(srgb8_to_linear(rgb[3 * i]), srgb8_to_linear(rgb[3 * i + 1]), srgb8_to_linear(rgb[3 * i + 2]));
    }
    views[v].T_world_camera = merged ? merged->T_world_camera[v] : ds.views[v].T_world_camera;
  }
  refine_depths(views, ds.intrinsics, noise, options);
  std::vector<std::vector<float>> out;
  for (DepthView& v : views) out.push_back(std::move(v.depth));
  return out;
}

nlohmann::json depth_refinement_description(const std::string& method, const MethodParams& params, bool poses_from_multiview) {
  return {{"algorithm", "IKCP depth refinement (Algorithm 4; Algorithm 2 for two views)"},
          {"poses", poses_from_multiview ? "multiview (trajectory.txt)" : "dataset ground truth"},
          {"parameters", depth_refine_parameters(depth_refine_options(method, params))}};
}

Cloud fused_cloud(const Dataset& dataset, const std::vector<Mat4d>& T_world_camera, const std::vector<std::vector<float>>& depth,
                  double voxel) {
  const PinholeIntrinsics& k = dataset.intrinsics;
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  Cloud all;
  for (std::size_t v = 0; v < T_world_camera.size(); ++v) {
    const std::vector<float> d = v < depth.size() && !depth[v].empty() ? depth[v] : read_measured_depth(dataset, v);
    const Mat4d& T = T_world_camera[v];
    Cloud view;
    for (int y = 0; y < k.height; ++y)
      for (int x = 0; x < k.width; ++x) {
        const double z = d[static_cast<std::size_t>(y) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(x)];
        if (!(z > 0) || !std::isfinite(z)) continue;
        const Vec3d p = z * (*rays)(x, y);
        view.points.push_back(T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>());
      }
    append(all, voxel > 0 ? voxel_downsample(view, voxel) : view);
  }
  return voxel > 0 ? voxel_downsample(all, voxel) : all;
}

}  // namespace synthreg::reg
