// Colored point cloud registration (Park, Zhou, Koltun 2017, "Colored Point Cloud Registration
// Revisited", ICCV), as Open3D's registration_colored_icp. The objective is
//   E(T) = (1 − σ)·E_C + σ·E_G                                 (Sec. 3, joint objective)
// with E_G = Σ ((p' − q)·n_q)² (point-to-plane) and E_C = Σ (C_q(f(p')) − C(p))², where
// C_q(u) = C(q) + d_qᵀ(u − q) is the target intensity continued on q's tangent plane, f the
// projection of p' onto that plane, and d_q the intensity gradient fitted to q's neighbours
// within the plane (Sec. 3.2, least squares with the gradient constrained orthogonal to n_q).
// σ = λ_geometric = 0.968 as Open3D. Intensity = mean of the three colour channels.
// Gauss–Newton with both residuals per match; the geometric one's Jacobian is [(p' − c) × n ; n]
// and the photometric one's is [(p' − c) × m ; m] with m = −(I − n·nᵀ)·d_q.
#include <cmath>
#include <vector>

#include <Eigen/Cholesky>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

double intensity(const Vec3f& c) { return (static_cast<double>(c.x()) + c.y() + c.z()) / 3.0; }

/// Per-point intensity gradients on the tangent plane (Park et al. Sec. 3.2, as Open3D's
/// InitializePointCloudForColoredICP): the ≤ max_nn nearest neighbours within `radius` (the
/// point itself first), projected onto the tangent plane, fit I(q') − I(q) ≈ dᵀ(q' − q) with
/// the extra row (n − 1)·nᵀd = 0. Fewer than 4 neighbours → zero gradient.
std::vector<Vec3d> color_gradients(const Cloud& cloud, const KdTree& tree, double radius, std::size_t max_nn) {
  std::vector<Vec3d> gradients(cloud.size(), Vec3d::Zero());
  const double r2 = radius * radius;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cloud.size(), 512), [&](const auto& range) {
    std::vector<std::size_t> idx(max_nn);
    std::vector<double> d2(max_nn);
    for (std::size_t k = range.begin(); k != range.end(); ++k) {
      std::size_t found = tree.knn(cloud.points[k], max_nn, idx.data(), d2.data());
      while (found > 0 && d2[found - 1] > r2) --found;
      if (found < 4) continue;
      const Vec3d& q = cloud.points[k];
      const Vec3d& n = cloud.normals[k];
      const double iq = intensity(cloud.colors[k]);
      Mat3d AtA = Mat3d::Zero();
      Vec3d Atb = Vec3d::Zero();
      for (std::size_t i = 1; i < found; ++i) {
        const Vec3d& a = cloud.points[idx[i]];
        const Vec3d row = a - (a - q).dot(n) * n - q;
        AtA.noalias() += row * row.transpose();
        Atb += row * (intensity(cloud.colors[idx[i]]) - iq);
      }
      const Vec3d row = static_cast<double>(found - 1) * n;
      AtA.noalias() += row * row.transpose();
      const Eigen::LDLT<Mat3d> ldlt(AtA);
      if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) continue;
      const Vec3d g = ldlt.solve(Atb);
      if (g.allFinite()) gradients[k] = g;
    }
  });
  return gradients;
}

struct ColoredFactor {
  const Cloud& source;
  const Cloud& target;
  const WarmMatcher& matcher;
  const std::vector<Vec3d>& gradients;
  RegistrationOptions options;
  Vec3d anchor;
  double max_d2;
  double sqrt_geometric;
  double sqrt_photometric;

  bool linearize(std::size_t i, const Mat4d& T, LinearSystem& sum) const {
    const Vec3d p = T.topLeftCorner<3, 3>() * source.points[i] + T.topRightCorner<3, 1>();
    std::size_t j = 0;
    double d2 = 0.0;
    if (!matcher.match(i, p, max_d2, j, d2)) return false;
    const Vec3d& q = target.points[j];
    const Vec3d& n = target.normals[j];
    const Vec3d& d = gradients[j];
    const Vec3d arm = p - anchor;

    const double rg = sqrt_geometric * (p - q).dot(n);
    Vec6d Jg;
    Jg.head<3>() = sqrt_geometric * arm.cross(n);
    Jg.tail<3>() = sqrt_geometric * n;

    const Vec3d projected = p - (p - q).dot(n) * n;
    const double predicted = intensity(target.colors[j]) + d.dot(projected - q);
    const double ri = sqrt_photometric * (intensity(source.colors[i]) - predicted);
    const Vec3d m = -d + d.dot(n) * n;
    Vec6d Ji;
    Ji.head<3>() = sqrt_photometric * arm.cross(m);
    Ji.tail<3>() = sqrt_photometric * m;

    const double wg = robust_weight(options.kernel, options.kernel_scale, rg);
    const double wi = robust_weight(options.kernel, options.kernel_scale, ri);
    sum.H.noalias() += wg * Jg * Jg.transpose() + wi * Ji * Ji.transpose();
    sum.b.noalias() += wg * rg * Jg + wi * ri * Ji;
    sum.cost += wg * rg * rg + wi * ri * ri;
    sum.squared_error += d2;
    ++sum.inliers;
    return true;
  }
};

class ColorIcp final : public Registration {
 public:
  explicit ColorIcp(const MethodParams& params) {
    std::vector<NumericParam> extra = schedule_params(schedule_);
    extra.push_back(real_param("lambda_geometric", &lambda_geometric_));
    extra.push_back(real_param("gradient_radius_factor", &gradient_radius_factor_));
    extra.push_back(int_param("gradient_max_nn", &gradient_max_nn_, 4, 1'000'000'000));
    extra.push_back(flag_param("geometric_warmup", &geometric_warmup_));
    settings_ = read_settings("color_icp", params, {}, extra);
    check_schedule("color_icp", schedule_);
    if (!(lambda_geometric_ >= 0.0 && lambda_geometric_ <= 1.0))
      throw Error("method 'color_icp': lambda_geometric must be in [0, 1]");
  }
  [[nodiscard]] std::string name() const override { return "color_icp"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    j["lambda_geometric"] = lambda_geometric_;
    j["gradient_radius_factor"] = gradient_radius_factor_;
    j["gradient_max_nn"] = gradient_max_nn_;
    j["geometric_warmup"] = geometric_warmup_ ? 1 : 0;
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = true;
    n.colors = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    if (!target.has_normals()) return failed_result(T_guess, "color_icp needs target normals");
    if (!source.has_colors() || !target.has_colors()) return failed_result(T_guess, "color_icp needs colours on both clouds");
    try {
      const KdTree tree(target.points);
      const WarmMatcher matcher(tree, target.points, source.size());
      SolverSettings settings = settings_;
      settings.anchor = centroid(target.points);
      std::vector<Vec3d> gradients;
      double gradient_radius = -1.0;
      return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool last) {
        const RegistrationOptions& o = stage.options;
        // Geometric warm-up: before the final stage the photometric term is left out (σ = 1,
        // point-to-plane). The intensity model C_q(u) = C(q) + d_qᵀ(u − q) is a first-order
        // expansion valid within a texture feature of q; far from convergence it pulls matches
        // toward texture edges that are the wrong ones (docs/registration.md).
        const double sigma = (geometric_warmup_ && !last) ? 1.0 : lambda_geometric_;
        const double radius = gradient_radius_factor_ * o.max_correspondence_distance;
        if (sigma < 1.0 && radius != gradient_radius) {
          gradients = color_gradients(target, tree, radius, static_cast<std::size_t>(gradient_max_nn_));
          gradient_radius = radius;
        }
        if (gradients.empty()) gradients.assign(target.size(), Vec3d::Zero());
        const ColoredFactor factor{source,
                                   target,
                                   matcher,
                                   gradients,
                                   o,
                                   stage.anchor,
                                   o.max_correspondence_distance * o.max_correspondence_distance,
                                   std::sqrt(sigma),
                                   std::sqrt(1.0 - sigma)};
        return optimize(source.size(), T0, stage, linearizer(factor, source.size(), o.threads));
      });
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("exception: ") + e.what());
    }
  }

 private:
  SolverSettings settings_;
  DistanceSchedule schedule_;
  bool geometric_warmup_ = true;           ///< 1: stages before the last are point-to-plane
  double lambda_geometric_ = 0.968;       ///< σ, Open3D's default
  double gradient_radius_factor_ = 2.0;   ///< gradient neighbourhood radius / max distance (Open3D: 2)
  int gradient_max_nn_ = 30;              ///< Open3D: 30
};

}  // namespace

std::unique_ptr<Registration> make_color_icp(const MethodParams& params) { return std::make_unique<ColorIcp>(params); }

}  // namespace synthreg::reg
