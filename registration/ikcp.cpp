// IKCP pose refinement (Algorithm 1), our reconstruction: docs/ikcp.md.
#include "synthreg/registration/ikcp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>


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
  nearest_d2 = std::numeric_limits<double>::infinity();
  const std::size_t k = scratch.index.size();
  const std::size_t found = model.tree.knn(x, k, scratch.index.data(), scratch.d2.data());
  const double gate2 = options.max_correspondence_distance * options.max_correspondence_distance;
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
    double lg = -0.5 * m.e.dot(m.info * m.e);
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
    result.status = "failed";
    result.reason = why;
    return result;
  }
  using namespace ikcp_detail;
  const TargetModel model(target, options);
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(options.k), target.size());
  const std::size_t n = source.size();
  const double gate2 = options.max_correspondence_distance * options.max_correspondence_distance;

  // Initial misalignment scale σ_m² (anneal): the mean squared nearest distance over the gated
  // pairs, per axis.
  double sigma_m2 = 0.0;
  if (options.anneal) {
    const Mat3d R = T_guess.topLeftCorner<3, 3>();
    const Vec3d t = T_guess.topRightCorner<3, 1>();
    const LinearSystem s = reduce_chunks<LinearSystem>(n, options.threads, [&](std::size_t i, LinearSystem& sum) {
      std::size_t j = 0;
      double d2 = 0.0;
      if (model.tree.nearest(R * source.points[i] + t, j, d2) && d2 <= gate2) {
        sum.squared_error += d2;
        ++sum.inliers;
      }
    });
    sigma_m2 = s.inliers > 0 ? s.squared_error / (3.0 * static_cast<double>(s.inliers)) : gate2 / 9.0;
  }

  // E-step + linearisation at T; updates σ_m² for the next call (EM, docs/ikcp.md step 2).
  const auto linearize_all = [&](const Mat4d& T) {
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d t = T.topRightCorner<3, 1>();
    const IkcpSystem total = reduce_chunks<IkcpSystem>(n, options.threads, [&](std::size_t i, IkcpSystem& p) {
      thread_local std::unique_ptr<Scratch> scratch_of_thread;
      if (!scratch_of_thread || scratch_of_thread->index.size() != k) scratch_of_thread = std::make_unique<Scratch>(k);
      Scratch& scratch = *scratch_of_thread;
      const Vec3d x = R * source.points[i] + t;
      const Mat3d Cs = R * source.covariances[i] * R.transpose();
      const Vec3f* color = options.sigma_c > 0.0 ? &source.colors[i] : nullptr;
      double nearest = 0.0;
      const std::size_t m = soft_match(model, x, Cs, color, sigma_m2, options, scratch, nearest);
      if (m == 0) return;
      p.sys.squared_error += nearest;
      ++p.sys.inliers;
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>() = -skew(x);
      J.rightCols<3>().setIdentity();
      for (std::size_t a = 0; a < m; ++a) {
        const Match& mt = scratch.matches[a];
        const Eigen::Matrix<double, 6, 3> JtW = mt.w * J.transpose() * mt.info;
        p.sys.H.noalias() += JtW * J;
        p.sys.b.noalias() += JtW * mt.e;
        p.sys.cost += mt.w * mt.e.dot(mt.info * mt.e);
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
    });
    if (options.anneal && total.var_den > 0.0) sigma_m2 = std::max(0.0, total.var_num / total.var_den);
    return total.sys;
  };

  SolverSettings settings;
  settings.options.max_correspondence_distance = options.max_correspondence_distance;
  settings.options.max_iterations = options.max_iterations;
  settings.options.translation_tolerance = options.translation_tolerance;
  settings.options.rotation_tolerance = options.rotation_tolerance;
  settings.options.threads = options.threads;
  result = optimize(n, T_guess, settings, linearize_all);
  if (result.status == "ok" && result.fitness * static_cast<double>(n) < 6.0) {
    result.status = "failed";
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
  double k = o.k, anneal = o.anneal ? 1.0 : 0.0, iters = o.max_iterations, threads = o.threads;
  reader.read("k", k);
  reader.read("sigma_c", o.sigma_c);
  reader.read("outlier_mahalanobis", o.outlier_mahalanobis);
  reader.read("surface_sigma", o.surface_sigma);
  reader.read("anneal", anneal);
  reader.read("max_correspondence_distance", o.max_correspondence_distance);
  reader.read("max_iterations", iters);
  reader.read("translation_tolerance", o.translation_tolerance);
  reader.read("rotation_tolerance", o.rotation_tolerance);
  reader.read("voxel_size", o.voxel_size);
  reader.read("threads", threads);
  reader.finish();
  const std::string where = "method '" + name + "': ";
  if (k < 1 || k > 1000 || k != std::floor(k)) throw Error(where + "k must be an integer in [1, 1000]");
  if (anneal != 0.0 && anneal != 1.0) throw Error(where + "anneal must be 0 or 1");
  if (iters < 1 || iters != std::floor(iters) || iters > 1e6) throw Error(where + "max_iterations must be a positive integer");
  if (threads < 0 || threads != std::floor(threads)) throw Error(where + "threads must be a non-negative integer");
  if (!(o.max_correspondence_distance > 0)) throw Error(where + "max_correspondence_distance must be > 0");
  if (o.surface_sigma < 0 || o.voxel_size < 0) throw Error(where + "surface_sigma and voxel_size must be >= 0");
  if (o.translation_tolerance < 0 || o.rotation_tolerance < 0) throw Error(where + "tolerances must be >= 0");
  o.k = static_cast<int>(k);
  o.anneal = anneal != 0.0;
  o.max_iterations = static_cast<int>(iters);
  o.threads = static_cast<int>(threads);
  return o;
}

nlohmann::json ikcp_parameters(const IkcpOptions& o) {
  return {{"k", o.k},
          {"sigma_c", o.sigma_c},
          {"outlier_mahalanobis", o.outlier_mahalanobis},
          {"surface_sigma", o.surface_sigma},
          {"anneal", o.anneal ? 1 : 0},
          {"max_correspondence_distance", o.max_correspondence_distance},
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
