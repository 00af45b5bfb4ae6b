// IKCP depth refinement, Algorithms 2 and 4 (docs/ikcp.md).
#include "synthreg/registration/depth_refine.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "ikcp_internal.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

template <class Body>
void parallel_rows(int threads, std::size_t count, const Body& body) {
  tbb::task_arena arena(threads > 0 ? threads : int{tbb::task_arena::automatic});
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 64), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
    });
  });
}

}  // namespace

std::vector<Vec3d> knn_normals(const std::vector<Vec3d>& points, int k, const Vec3d& viewpoint, int threads) {
  std::vector<Vec3d> normals(points.size(), Vec3d::Zero());
  if (points.empty()) return normals;
  const KdTree tree(points);
  const auto kk = static_cast<std::size_t>(std::max(3, k));
  parallel_rows(threads, points.size(), [&](std::size_t i) {
    thread_local std::vector<std::size_t> idx;
    thread_local std::vector<double> d2;
    idx.resize(kk);
    d2.resize(kk);
    const std::size_t found = tree.knn(points[i], kk, idx.data(), d2.data());
    if (found < 3) return;
    Vec3d mean = Vec3d::Zero();
    for (std::size_t a = 0; a < found; ++a) mean += points[idx[a]];
    mean /= static_cast<double>(found);
    Mat3d cov = Mat3d::Zero();
    for (std::size_t a = 0; a < found; ++a) cov += (points[idx[a]] - mean) * (points[idx[a]] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Mat3d> es(cov);
    Vec3d n = es.eigenvectors().col(0);
    if (n.dot(viewpoint - points[i]) < 0) n = -n;
    normals[i] = n;
  });
  return normals;
}

DepthRefineOptions depth_refine_options(const std::string& method, const MethodParams& params) {
  // Split off the depth-refinement keys; the rest are IKCP's.
  MethodParams ikcp_params = params;
  DepthRefineOptions o;
  KeyValues own;
  for (const char* key : {"kappa", "min_curvature_ratio", "depth_iterations", "depth_sweeps", "normal_neighbours", "depth_gate"})
    if (const auto it = ikcp_params.find(key); it != ikcp_params.end()) {
      own[key] = it->second;
      ikcp_params.erase(it);
    }
  o.ikcp = ikcp_options(method, ikcp_params);
  ParamReader reader("method '" + method + "' (depth refinement)", own);
  reader.read("kappa", o.kappa);
  reader.read("min_curvature_ratio", o.min_curvature_ratio);
  reader.read_int("depth_iterations", o.iterations, 1, 1'000'000'000);
  reader.read_int("depth_sweeps", o.sweeps, 1, 1'000'000'000);
  reader.read_int("normal_neighbours", o.normal_neighbours, 3, 1'000'000'000);
  reader.read("depth_gate", o.gate);
  reader.finish();
  if (!(o.kappa >= 0) || o.min_curvature_ratio < 0 || !(o.gate > 0)) throw Error("method '" + method + "': bad depth refinement parameter");
  return o;
}

nlohmann::json depth_refine_parameters(const DepthRefineOptions& o) {
  nlohmann::json j = ikcp_parameters(o.ikcp);
  j["kappa"] = o.kappa;
  j["min_curvature_ratio"] = o.min_curvature_ratio;
  j["depth_iterations"] = o.iterations;
  j["depth_sweeps"] = o.sweeps;
  j["normal_neighbours"] = o.normal_neighbours;
  j["depth_gate"] = o.gate;
  return j;
}

Cloud depth_view_cloud(const DepthView& view, const PinholeIntrinsics& k, const DepthNoise& noise,
                       const DepthRefineOptions& options) {
  // Covariances from the measured depth (the sensor's noise), positions from the current one.
  Cloud c = cloud_from_depth(view.depth, {}, k, noise);
  if (!view.color.empty()) {
    c.colors.reserve(c.size());
    for (const std::size_t i : c.pixels) c.colors.push_back(view.color[i]);
  }
  c.normals = knn_normals(c.points, options.normal_neighbours, Vec3d::Zero(), options.ikcp.threads);
  return transformed(c, view.T_world_camera);
}

std::size_t refine_view_depth(DepthView& view, const Cloud& others, const PinholeIntrinsics& k, const DepthNoise& noise,
                              const DepthRefineOptions& options) {
  using namespace ikcp_detail;
  if (others.size() < 3) return 0;
  IkcpOptions io = options.ikcp;
  io.max_correspondence_distance = options.gate;
  if (!others.has_colors() || view.color.empty()) io.sigma_c = 0.0;
  if (!others.has_normals()) io.surface_sigma = 0.0;
  const TargetModel model(others, io);
  const Mat3d R = view.T_world_camera.topLeftCorner<3, 3>();
  const Vec3d t = view.T_world_camera.topRightCorner<3, 1>();
  const std::size_t kk = std::min<std::size_t>(static_cast<std::size_t>(std::max(1, io.k)), others.size());
  const double focal = 0.5 * (k.fx + k.fy);
  const auto width = static_cast<std::size_t>(k.width);
  std::size_t updated = 0;
  std::vector<float> next;
  std::vector<std::uint8_t> changed(view.depth.size(), 0);
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (int it = 0; it < options.iterations; ++it) {
    next = view.depth;
    std::fill(changed.begin(), changed.end(), std::uint8_t{0});
    parallel_rows(io.threads, static_cast<std::size_t>(k.height), [&](std::size_t v) {
      Scratch scratch(kk);
      for (std::size_t u = 0; u < width; ++u) {
        const std::size_t i = v * width + u;
        const double z_hat = view.measured[i];
        if (!(z_hat > 0.0) || !(view.depth[i] > 0.f)) continue;
        const Vec3d ray = (*rays)(static_cast<int>(u), static_cast<int>(v));
        const double theta = std::min(incidence_angle(view.measured, *rays, static_cast<int>(u), static_cast<int>(v)),
                                      kMaxCovarianceIncidence);
        const double sa = noise.sigma_axial(z_hat, theta);
        const double prior = 1.0 / (sa * sa);
        const Vec3d g = R * ray;
        const Vec3d x = view.depth[i] * g + t;
        // The source's own axial noise is the prior; only its lateral spread enters S_ij.
        const double sl = noise.sigma_lateral(z_hat, theta, focal);
        const Vec3d r = g.normalized();
        const Mat3d Cs = sl * sl * (Mat3d::Identity() - r * r.transpose());
        const Vec3f* color = io.sigma_c > 0.0 ? &view.color[i] : nullptr;
        double nearest = 0.0;
        const std::size_t m = soft_match(model, x, Cs, color, 0.0, io, scratch, nearest);
        if (m == 0) continue;
        double A = 0.0, B = 0.0;
        for (std::size_t a = 0; a < m; ++a) {
          const Match& mt = scratch.matches[a];
          const Vec3d Og = mt.info * g;
          A += mt.w * g.dot(Og);
          B += mt.w * Og.dot(others.points[mt.j] - t);
        }
        if (!(A > options.min_curvature_ratio * prior) || !std::isfinite(B)) continue;  // grazing: no information
        double z = (B + z_hat * prior) / (A + prior);
        z = std::clamp(z, z_hat - options.kappa * sa, z_hat + options.kappa * sa);
        if (!(z > 0.0)) continue;
        next[i] = static_cast<float>(z);
        changed[i] = 1;
      }
    });
    view.depth.swap(next);
    updated = static_cast<std::size_t>(std::count(changed.begin(), changed.end(), std::uint8_t{1}));
  }
  return updated;
}

void refine_depths(std::vector<DepthView>& views, const PinholeIntrinsics& k, const DepthNoise& noise,
                   const DepthRefineOptions& options) {
  if (views.size() < 2) return;
  for (int sweep = 0; sweep < options.sweeps; ++sweep)
    for (std::size_t v = 0; v < views.size(); ++v) {
      // The union of every other view's current cloud, in the world frame, in view order.
      Cloud others;
      for (std::size_t o = 0; o < views.size(); ++o) {
        if (o == v) continue;
        const Cloud c = depth_view_cloud(views[o], k, noise, options);
        others.points.insert(others.points.end(), c.points.begin(), c.points.end());
        others.normals.insert(others.normals.end(), c.normals.begin(), c.normals.end());
        others.colors.insert(others.colors.end(), c.colors.begin(), c.colors.end());
        others.covariances.insert(others.covariances.end(), c.covariances.begin(), c.covariances.end());
      }
      if (others.colors.size() != others.points.size()) others.colors.clear();
      refine_view_depth(views[v], others, k, noise, options);
    }
}

}  // namespace synthreg::reg
