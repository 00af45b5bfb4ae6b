// IKCP pose refinement (Algorithm 1), our reconstruction: docs/ikcp.md.
#include "synthreg/registration/ikcp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "ikcp_internal.hpp"
#include "synthreg/registration/solver.hpp"
#include "synthreg/error.hpp"

#include <Eigen/LU>

namespace synthreg::reg {

namespace ikcp_detail {

TargetModel::TargetModel(const Cloud& target, const IkcpOptions& options) : cloud(target), tree(target.points) {
  covariance.resize(target.size());
  const double s2 = options.surface_sigma * options.surface_sigma;
  for (std::size_t j = 0; j < target.size(); ++j) {
    Mat3d c = target.has_covariances() ? target.covariances[j] : Mat3d::Zero();
    if (s2 > 0.0 && target.has_normals()) {
      const Vec3d& n = target.normals[j];
      c += s2 * (Mat3d::Identity() - n * n.transpose());
    }
    covariance[j] = c;
  }
}

std::size_t soft_match(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                       double sigma_m2, const IkcpOptions& options, Scratch& scratch, double& nearest_d2) {
  return soft_match(model, x, Cs, color, sigma_m2,
                    options.max_correspondence_distance * options.max_correspondence_distance, options, scratch,
                    nearest_d2);
}

std::size_t soft_match(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                       double sigma_m2, double gate2, const IkcpOptions& options, Scratch& scratch,
                       double& nearest_d2) {
  const std::size_t found = model.tree.knn(x, scratch.index.size(), scratch.index.data(), scratch.d2.data());
  return weigh_matches(model, x, Cs, color, sigma_m2, gate2, options, found, scratch, nearest_d2);
}

std::size_t weigh_matches(const TargetModel& model, const Vec3d& x, const Mat3d& Cs, const Vec3f* color,
                          double sigma_m2, double gate2, const IkcpOptions& options, std::size_t found,
                          Scratch& scratch, double& nearest_d2) {
  nearest_d2 = std::numeric_limits<double>::infinity();
  const bool use_color = options.sigma_c > 0.0 && color != nullptr;
  const double inv_2sc2 = use_color ? 1.0 / (2.0 * options.sigma_c * options.sigma_c) : 0.0;
  std::size_t count = 0;
  double max_log = -std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < found; ++a) {
    if (scratch.d2[a] > gate2) break;  // sorted by distance
    const std::size_t j = scratch.index[a];
    if (count == 0) nearest_d2 = scratch.d2[a];
    Match& m = scratch.matches[count];
    m.j = j;
    m.e = x - model.cloud.points[j];
    Mat3d S = Cs + model.covariance[j];
    if (sigma_m2 > 0.0) S.diagonal().array() += sigma_m2;
    // Closed-form 3×3 inverse (cofactors); S is SPD unless every covariance term vanished.
    bool invertible = false;
    double det = 0.0;
    S.computeInverseAndDetWithCheck(m.info, det, invertible, 0.0);
    if (!invertible || !(det > 0.0)) continue;
    m.info_e = m.info * m.e;
    double lg = -0.5 * m.e.dot(m.info_e);
    if (use_color) lg -= (model.cloud.colors[j] - *color).cast<double>().squaredNorm() * inv_2sc2;
    scratch.log_g[count] = lg;
    max_log = std::max(max_log, lg);
    ++count;
  }
  if (count == 0) return 0;
  // w_ij = g_ij / (Σ_j g_ij + g_out), evaluated relative to the largest log term.
  const bool outlier = options.outlier_mahalanobis > 0.0;
  const double log_out = -0.5 * options.outlier_mahalanobis * options.outlier_mahalanobis;
  const double ref = outlier ? std::max(max_log, log_out) : max_log;
  double sum = outlier ? std::exp(log_out - ref) : 0.0;
  for (std::size_t a = 0; a < count; ++a) {
    scratch.matches[a].w = std::exp(scratch.log_g[a] - ref);
    sum += scratch.matches[a].w;
  }
  for (std::size_t a = 0; a < count; ++a) scratch.matches[a].w /= sum;
  return count;
}

}  // namespace ikcp_detail

namespace {

/// One E-step's sums: the shared solver's linear system plus the EM variance statistics.
struct IkcpSystem {
  LinearSystem sys;
  double var_num = 0.0, var_den = 0.0;
  IkcpSystem& operator+=(const IkcpSystem& o) {
    sys += o.sys;
    var_num += o.var_num;
    var_den += o.var_den;
    return *this;
  }
};

/// What the shared check_cloud does not know: IKCP's attributes.
std::string check_attributes(const Cloud& source, const Cloud& target, const IkcpOptions& o) {
  if (o.k < 1) return "k must be >= 1";
  if (!source.has_covariances() || !target.has_covariances()) return "ikcp needs per-point sensor covariances on both clouds";
  if (o.sigma_c > 0.0 && (!source.has_colors() || !target.has_colors())) return "ikcp with sigma_c > 0 needs colours on both clouds";
  if (o.surface_sigma > 0.0 && !target.has_normals()) return "ikcp with surface_sigma > 0 needs target normals";
  return {};
}

}  // namespace

RegistrationResult ikcp_align(const Cloud& source, const Cloud& target, const Mat4d& T_guess, const IkcpOptions& options) {
  RegistrationResult result;
  result.T_target_source = T_guess;
  std::string why = check_cloud(source, "source", 3);
  if (why.empty()) why = check_cloud(target, "target", 3);
  if (why.empty()) why = check_attributes(source, target, options);
  if (!why.empty()) {
    result.status = Status::failed;
    result.reason = why;
    return result;
  }
  using namespace ikcp_detail;
  const TargetModel model(target, options);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(options.k), target.size());
  const std::size_t n = source.size();
  const double gate_min2 = options.max_correspondence_distance * options.max_correspondence_distance;
  // Beyond τ Mahalanobis units the outlier component outweighs a candidate; the gate follows
  // the annealed scale so that it never cuts what the mixture would still weigh (step 1).
  const double tau = options.outlier_mahalanobis > 0.0 ? options.outlier_mahalanobis : 3.0;
  const double gate_max2 = options.max_gate * options.max_gate;
  // Rotations about the target centroid keep the 6×6 system well conditioned far from the origin.
  const Vec3d anchor = centroid(target.points);

  // Initial misalignment scale σ_0² (anneal, step 2): the median squared distance of the
  // source points to their nearest target point at the guess, ungated. The median ignores the
  // non-overlapping part as long as the overlap is at least half the source.
  double sigma_m2 = 0.0;
  if (options.anneal) {
    const Mat3d R = T_guess.topLeftCorner<3, 3>();
    const Vec3d t = T_guess.topRightCorner<3, 1>();
    std::vector<double> d2(n, 0.0);
    for_each_chunk(n, options.threads, [&](std::size_t, std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        std::size_t j = 0;
        model.tree.nearest(R * source.points[i] + t, j, d2[i]);
      }
    });
    const auto mid = d2.begin() + static_cast<std::ptrdiff_t>(n / 2);
    std::nth_element(d2.begin(), mid, d2.end());
    // The annealed gate stops at max_gate: a local method's capture range; clouds farther
    // apart than that fail instead of being matched across the room.
    sigma_m2 = std::min(*mid, gate_max2 / (tau * tau));
  }
  // Deterministic annealing (Granger & Pennec's multi-scale EM-ICP, Chui & Rangarajan): σ_m is
  // never below σ_0·r^it. The EM estimate alone collapses early on partial overlap (the outlier
  // component takes the far points, so the remaining residuals look small while the pose is
  // still centimetres off); the floor keeps the basin wide until it has shrunk to nothing.
  double floor2 = sigma_m2;
  const double rate2 = options.anneal_rate * options.anneal_rate;
  // Neighbour cache (exact, not an approximation): at its last query point x0 each source point
  // kept its K + extra nearest targets and r, the distance of the last of them. Any other target
  // is at least r − |x − x0| from the current x, so while the K-th nearest cached candidate is
  // closer than that, the cached candidates contain the true K nearest and the tree is not asked
  // again. Late iterations move points by far less than the candidates' spread.
  const std::size_t kc = std::min(target.size(), k + k / 2 + 4);
  std::vector<std::size_t> cache_index(n * kc);
  std::vector<double> cache_r(n, -1.0);  // < 0: no query yet
  std::vector<Vec3d> cache_x0(n);
  const auto neighbours = [&](std::size_t i, const Vec3d& x, double gate2, Scratch& scratch, double* d2c) -> std::size_t {
    std::size_t* idx = &cache_index[i * kc];
    if (cache_r[i] >= 0.0) {
      const double moved = (x - cache_x0[i]).norm();
      for (std::size_t a = 0; a < kc; ++a) {
        const Vec3d& q = target.points[idx[a]];
        double d2 = 0.0;  // the KD-tree's metric, term by term
        for (int dim = 0; dim < 3; ++dim) {
          const double diff = x[dim] - q[dim];
          d2 += diff * diff;
        }
        d2c[a] = d2;
      }
      for (std::size_t a = 1; a < kc; ++a)  // insertion sort by (distance, index), as the tree
        for (std::size_t b = a; b > 0 && (d2c[b] < d2c[b - 1] || (d2c[b] == d2c[b - 1] && idx[b] < idx[b - 1])); --b) {
          std::swap(d2c[b], d2c[b - 1]);
          std::swap(idx[b], idx[b - 1]);
        }
      if (std::sqrt(d2c[k - 1]) + moved < cache_r[i] * (1.0 - 1e-9)) {
        std::copy_n(idx, k, scratch.index.data());
        std::copy_n(d2c, k, scratch.d2.data());
        return k;
      }
      // Every target point is at least min(d_1, r − moved) away: beyond the gate there is no
      // candidate at all, whichever the K nearest are (points outside the overlap).
      const double lower = std::min(std::sqrt(d2c[0]), cache_r[i] - moved) * (1.0 - 1e-9);
      if (lower > 0.0 && lower * lower > gate2) return 0;
    }
    const std::size_t found = model.tree.knn(x, kc, idx, d2c);
    cache_x0[i] = x;
    // kc ≤ target size, so the tree fills the list; when it holds the whole target it never goes stale.
    cache_r[i] = found < kc ? -1.0 : kc < target.size() ? std::sqrt(d2c[kc - 1]) : std::numeric_limits<double>::infinity();
    const std::size_t m = std::min(k, found);
    std::copy_n(idx, m, scratch.index.data());
    std::copy_n(d2c, m, scratch.d2.data());
    return m;
  };

  // E-step + linearisation at T; updates σ_m² for the next call (EM, docs/ikcp.md step 2).
  const auto linearize_all = [&](const Mat4d& T) {
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d t = T.topRightCorner<3, 1>();
    const double gate2 = std::max(gate_min2, std::min(gate_max2, tau * tau * sigma_m2));
    const IkcpSystem total = reduce_chunks<IkcpSystem>(n, options.threads, [&](std::size_t i, IkcpSystem& p) {
      thread_local std::unique_ptr<Scratch> scratch_of_thread;
      if (!scratch_of_thread || scratch_of_thread->index.size() != k) scratch_of_thread = std::make_unique<Scratch>(k);
      Scratch& scratch = *scratch_of_thread;
      const Vec3d x = R * source.points[i] + t;
      const Mat3d Cs = R * source.covariances[i] * R.transpose();
      const Vec3f* color = options.sigma_c > 0.0 ? &source.colors[i] : nullptr;
      double nearest = 0.0;
      thread_local std::vector<double> d2c;
      if (d2c.size() < kc) d2c.resize(kc);
      const std::size_t found = neighbours(i, x, gate2, scratch, d2c.data());
      const std::size_t m = weigh_matches(model, x, Cs, color, sigma_m2, gate2, options, found, scratch, nearest);
      if (m == 0) return;
      p.sys.squared_error += nearest;
      ++p.sys.inliers;
      // All K residuals of point i share its Jacobian J = [−[x − c]× | I]: sum the weighted
      // information A = Σ w S⁻¹ and gradient g = Σ w S⁻¹ e first, then H += Jᵀ A J, b += Jᵀ g.
      Mat3d A = Mat3d::Zero();
      Vec3d g = Vec3d::Zero();
      for (std::size_t a = 0; a < m; ++a) {
        const Match& mt = scratch.matches[a];
        A.noalias() += mt.w * mt.info;
        g.noalias() += mt.w * mt.info_e;
        p.sys.cost += mt.w * mt.e.dot(mt.info_e);
        // EM variance of the misalignment beyond the modelled sensor noise: along the target
        // normal when there is one, else isotropic.
        const Mat3d Sn = Cs + target.covariances[mt.j];
        if (target.has_normals()) {
          const Vec3d& nj = target.normals[mt.j];
          const double en = nj.dot(mt.e);
          p.var_num += mt.w * (en * en - nj.dot(Sn * nj));
        } else {
          p.var_num += mt.w * (mt.e.squaredNorm() - Sn.trace()) / 3.0;
        }
        p.var_den += mt.w;
      }
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>() = -skew(x - anchor);
      J.rightCols<3>().setIdentity();
      const Eigen::Matrix<double, 6, 3> JtA = J.transpose() * A;
      p.sys.H.noalias() += JtA * J;
      p.sys.b.noalias() += J.transpose() * g;
    });
    if (options.anneal) {
      floor2 *= rate2;
      const double em = total.var_den > 0.0 ? std::max(0.0, total.var_num / total.var_den) : 0.0;
      sigma_m2 = std::max(em, floor2);
    }
    return total.sys;
  };

  SolverSettings settings;
  settings.options.max_correspondence_distance = options.max_correspondence_distance;
  settings.options.max_iterations = options.max_iterations;
  settings.options.translation_tolerance = options.translation_tolerance;
  settings.options.rotation_tolerance = options.rotation_tolerance;
  settings.options.threads = options.threads;
  settings.anchor = anchor;
  // The EM fixed-point iteration contracts slowly near the end (each step ~0.9 of the last);
  // over-relaxation walks the rest of that geometric series in one step (docs/ikcp.md step 5).
  settings.overrelax_max = options.overrelax_max;
  double radius2 = 0.0;
  for (const Vec3d& q : target.points) radius2 += (q - anchor).squaredNorm();
  settings.rotation_scale = std::sqrt(radius2 / static_cast<double>(target.size()));
  result = optimize(n, T_guess, settings, linearize_all);
  if (result.status == Status::ok && result.fitness * static_cast<double>(n) < 6.0) {
    result.status = Status::failed;
    result.reason = "fewer than 6 source points have a target neighbour within max_correspondence_distance";
  }
  return result;
}

IkcpOptions ikcp_options(const std::string& name, const MethodParams& params) {
  IkcpOptions o;
  if (name == "ikcp_k1") o.k = 1;
  else if (name == "ikcp_k5") o.k = 5;
  else if (name == "ikcp_k10" || name == "ikcp") o.k = 10;
  else if (name.rfind("ikcp_k", 0) == 0) {
    const std::string digits = name.substr(6);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 4)
      throw Error("method '" + name + "': expected ikcp_k<K>");
    o.k = std::stoi(digits);
  } else {
    throw Error("method '" + name + "': not an IKCP method (ikcp, ikcp_k1, ikcp_k5, ikcp_k10, ikcp_k<K>)");
  }
  // Depth-refinement keys (depth_refine.hpp) belong to the same method; they are read there.
  MethodParams pose_params = params;
  for (const char* key : {"kappa", "min_curvature_ratio", "depth_iterations", "depth_sweeps", "normal_neighbours", "depth_gate"})
    pose_params.erase(key);
  ParamReader reader("method '" + name + "'", pose_params);
  reader.read_int("k", o.k, 1, 1000);
  reader.read("sigma_c", o.sigma_c);
  reader.read("outlier_mahalanobis", o.outlier_mahalanobis);
  reader.read("surface_sigma", o.surface_sigma);
  reader.read_bool("anneal", o.anneal);
  reader.read("anneal_rate", o.anneal_rate);
  reader.read("max_gate", o.max_gate);
  reader.read("max_correspondence_distance", o.max_correspondence_distance);
  reader.read("overrelax_max", o.overrelax_max);
  reader.read_int("max_iterations", o.max_iterations, 1, 1'000'000);
  reader.read("translation_tolerance", o.translation_tolerance);
  reader.read("rotation_tolerance", o.rotation_tolerance);
  reader.read("voxel_size", o.voxel_size);
  reader.read_int("threads", o.threads, 0, 1'000'000'000);
  reader.finish();
  const std::string where = "method '" + name + "': ";
  if (o.k < 1 || o.k > 1000) throw Error(where + "k must be an integer in [1, 1000]");  // ikcp_k<K> names it too
  if (!(o.anneal_rate >= 0.0 && o.anneal_rate < 1.0)) throw Error(where + "anneal_rate must be in [0, 1)");
  if (!(o.max_gate > 0.0)) throw Error(where + "max_gate must be > 0");
  if (!(o.overrelax_max >= 0.0 && o.overrelax_max <= 1000.0)) throw Error(where + "overrelax_max must be in [0, 1000]");
  if (!(o.max_correspondence_distance > 0)) throw Error(where + "max_correspondence_distance must be > 0");
  if (o.surface_sigma < 0 || o.voxel_size < 0) throw Error(where + "surface_sigma and voxel_size must be >= 0");
  if (o.translation_tolerance < 0 || o.rotation_tolerance < 0) throw Error(where + "tolerances must be >= 0");
  return o;
}

nlohmann::json ikcp_parameters(const IkcpOptions& o) {
  return {{"k", o.k},
          {"sigma_c", o.sigma_c},
          {"outlier_mahalanobis", o.outlier_mahalanobis},
          {"surface_sigma", o.surface_sigma},
          {"anneal", o.anneal ? 1 : 0},
          {"anneal_rate", o.anneal_rate},
          {"max_gate", o.max_gate},
          {"max_correspondence_distance", o.max_correspondence_distance},
          {"overrelax_max", o.overrelax_max},
          {"max_iterations", o.max_iterations},
          {"translation_tolerance", o.translation_tolerance},
          {"rotation_tolerance", o.rotation_tolerance},
          {"voxel_size", o.voxel_size},
          {"threads", o.threads},
          {"covariance", "sensor: sigma_a(z,theta)^2 r r^T + sigma_l^2 (I - r r^T) (docs/ikcp.md)"}};
}

namespace {

class Ikcp final : public Registration {
 public:
  Ikcp(std::string name, IkcpOptions options) : name_(std::move(name)), options_(options) {}
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override { return ikcp_parameters(options_); }
  [[nodiscard]] CloudNeeds needs() const override {
    // Sensor covariances come with the cloud (cloud_from_view); local-surface covariances
    // would replace them, so they are not asked for.
    CloudNeeds needs;
    needs.normals = options_.surface_sigma > 0.0;
    needs.colors = options_.sigma_c > 0.0;
    needs.covariances = false;
    needs.voxel_size = options_.voxel_size;
    return needs;
  }
  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    return ikcp_align(source, target, T_guess, options_);
  }

 private:
  std::string name_;
  IkcpOptions options_;
};

}  // namespace

std::unique_ptr<Registration> make_ikcp(const std::string& name, const MethodParams& params) {
  return std::make_unique<Ikcp>(name, ikcp_options(name, params));
}

}  // namespace synthreg::reg
