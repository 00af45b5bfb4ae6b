#pragma once
// The solver core every ICP-family method shares (small_gicp's factor × reduction × optimizer
// split, KISS-ICP's short pipeline): for each iteration, every source point's factor finds its
// correspondence at the current pose and adds its linearisation (6×6 H, 6×1 b) to a per-chunk
// accumulator; the chunk partials are summed in chunk order, so the result is bit-identical at
// any thread count; the increment is solved by Gauss–Newton or Levenberg–Marquardt and applied
// on the left about a fixed anchor c (the target centroid), T ← A·exp(δ)·A⁻¹·T with A the
// translation by c, δ = (ω, v), so the point Jacobian is [−[p − c]× | I]: clouds far from the
// origin keep a well-conditioned 6×6 system.
//
// A factor is any type with
//   bool linearize(std::size_t i, const Mat4d& T_target_source, LinearSystem& sum) const;
// that adds point i's contribution (weighted by the robust kernel) to `sum` — H, b, cost, and the
// inlier count and squared correspondence distance for RMSE / fitness — and returns whether i
// had an inlier correspondence. It must not allocate.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "synthreg/geometry.hpp"
#include "synthreg/registration/registration.hpp"

namespace synthreg::reg {

using Mat6d = Eigen::Matrix<double, 6, 6>;
using Vec6d = Eigen::Matrix<double, 6, 1>;

struct LinearSystem {
  Mat6d H = Mat6d::Zero();
  Vec6d b = Vec6d::Zero();
  double cost = 0.0;            ///< Σ w·rᵀr (what GN/LM minimise, robust-weighted)
  double squared_error = 0.0;   ///< Σ ‖p' − q‖² over inliers (for RMSE)
  std::size_t inliers = 0;
  LinearSystem& operator+=(const LinearSystem& other) {
    H += other.H;
    b += other.b;
    cost += other.cost;
    squared_error += other.squared_error;
    inliers += other.inliers;
    return *this;
  }
};

/// Source points per reduction chunk. Fixed, so the summation order never depends on threads.
inline constexpr std::size_t kChunkSize = 256;

/// Runs body(chunk, begin, end) for the fixed chunks of [0, n) on `threads` threads (0 = all).
void for_each_chunk(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t, std::size_t)>& body);

/// Σ over i of accumulate(i, partial), summed per fixed chunk and then in chunk order.
template <class Accumulator, class Body>
Accumulator reduce_chunks(std::size_t n, int threads, const Body& accumulate) {
  const std::size_t chunks = (n + kChunkSize - 1) / kChunkSize;
  std::vector<Accumulator> partial(chunks);
  for_each_chunk(n, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    Accumulator& sum = partial[chunk];
    for (std::size_t i = begin; i < end; ++i) accumulate(i, sum);
  });
  Accumulator total{};
  for (const Accumulator& p : partial) total += p;
  return total;
}

/// Weight of a residual of magnitude `r` (m) under the kernel (IRLS form): Huber
/// min(1, k/|r|); Tukey biweight (1 − (r/k)²)² inside k, 0 outside.
[[nodiscard]] double robust_weight(RobustKernel kernel, double scale, double r);

/// Robust kernel names as they appear in parameters: none | huber | tukey.
[[nodiscard]] std::string kernel_name(RobustKernel kernel);
[[nodiscard]] RobustKernel parse_kernel(const std::string& name);

/// exp: se(3) → SE(3) for δ = (ω, v) (rotation first).
[[nodiscard]] Mat4d se3_exp(const Vec6d& delta);
[[nodiscard]] Mat3d skew(const Vec3d& v);

struct SolverSettings {
  RegistrationOptions options;
  bool levenberg_marquardt = false;  ///< GN (as Open3D) unless set
  double lm_initial_lambda = 1e-4;   ///< LM damping start, scaled by max diag(H)
  Vec3d anchor = Vec3d::Zero();      ///< c above; factors must linearise with p − c
  /// Over-relaxation of slowly contracting fixed-point iterations (EM, GN only; 0 = off).
  /// When two consecutive increments point the same way (cosine > 0.95 in metres, rotation
  /// scaled by `rotation_scale`) and shrink by ρ < 1, the second is applied (1 + α) times,
  /// α = min(overrelax_max, ρ/(1 − ρ)): the rest of the geometric series ρ + ρ² + …, which
  /// the plain iteration would take many more steps to walk. Never two extrapolations in a
  /// row, so an overshoot is corrected by a plain step.
  double overrelax_max = 0.0;
  double rotation_scale = 1.0;  ///< m per rad in the cosine test (the cloud's radius)
};

/// A·exp(δ)·A⁻¹ for the anchor translation A (the increment optimize() applies).
[[nodiscard]] Mat4d anchored_exp(const Vec6d& delta, const Vec3d& anchor);

/// Mean of the points (the anchor every method uses: the target's centroid).
[[nodiscard]] Vec3d centroid(const std::vector<Vec3d>& points);

/// Checks shared by every method before iterating; returns "" when usable, else the reason
/// (too few points, non-finite points, collinear or coincident points, attribute sizes).
[[nodiscard]] std::string check_cloud(const Cloud& cloud, const char* which, std::size_t min_points);

/// The Gauss–Newton / LM loop. Logs RMSE and fitness at each linearisation point, stops when
/// the increment is below both tolerances, and evaluates the final pose once more for the
/// reported RMSE / fitness. Never throws: failures come back as status "failed".
RegistrationResult optimize(std::size_t source_size, const Mat4d& T_guess, const SolverSettings& settings,
                            const std::function<LinearSystem(const Mat4d&)>& linearize_all);

/// Weighted sums over point pairs (p' = current source point, q = its target match), both
/// relative to a fixed anchor (so far-from-origin clouds keep their precision), for the
/// closed-form point-to-point step (Umeyama 1991 / Horn 1987).
struct PointPairSums {
  double weight = 0.0;
  Vec3d p = Vec3d::Zero();
  Vec3d q = Vec3d::Zero();
  Mat3d qp = Mat3d::Zero();  ///< Σ w·q·pᵀ
  double squared_error = 0.0;
  double cost = 0.0;
  std::size_t inliers = 0;
  void add(const Vec3d& p_anchored, const Vec3d& q_anchored, double w, double squared_distance) {
    weight += w;
    p += w * p_anchored;
    q += w * q_anchored;
    qp.noalias() += w * q_anchored * p_anchored.transpose();
    squared_error += squared_distance;
    cost += w * squared_distance;
    ++inliers;
  }
  PointPairSums& operator+=(const PointPairSums& o) {
    weight += o.weight;
    p += o.p;
    q += o.q;
    qp += o.qp;
    squared_error += o.squared_error;
    cost += o.cost;
    inliers += o.inliers;
    return *this;
  }
};

/// Besl–McKay ICP: at each iteration the increment is the closed-form rigid motion (Umeyama's
/// SVD with the reflection fix) that best maps the current correspondences; T ← ΔT·T. The sums
/// are taken with points minus `anchor`. Same logging / convergence / failure rules as optimize().
RegistrationResult optimize_closed_form(std::size_t source_size, const Mat4d& T_guess, const SolverSettings& settings,
                                        const Vec3d& anchor,
                                        const std::function<PointPairSums(const Mat4d&)>& sum_pairs);

/// linearize_all for a factor: the chunked reduction of factor.linearize over all points.
template <class Factor>
std::function<LinearSystem(const Mat4d&)> linearizer(const Factor& factor, std::size_t n, int threads) {
  return [&factor, n, threads](const Mat4d& T_target_source) {
    return reduce_chunks<LinearSystem>(n, threads, [&](std::size_t i, LinearSystem& sum) {
      factor.linearize(i, T_target_source, sum);
    });
  };
}

}  // namespace synthreg::reg
