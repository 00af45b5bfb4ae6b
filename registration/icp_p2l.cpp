// Point-to-plane ICP (Chen & Medioni 1992), linearised as in Low 2004: minimise
// Σ w·((R·p + t − q)·n_q)² over the target normals n_q, one Gauss–Newton step per matching.
// Residual r = (p' − q)·n, Jacobian ∂r/∂δ = [(p' − c) × n ; n] for the left increment about c.
#include <cmath>

#include "method_common.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

struct PointToPlaneFactor {
  const Cloud& source;
  const Cloud& target;
  const WarmMatcher& matcher;
  RegistrationOptions options;
  Vec3d anchor;
  double max_d2;

  bool linearize(std::size_t i, const Mat4d& T, LinearSystem& sum) const {
    const Vec3d p = T.topLeftCorner<3, 3>() * source.points[i] + T.topRightCorner<3, 1>();
    std::size_t j = 0;
    double d2 = 0.0;
    if (!matcher.match(i, p, max_d2, j, d2)) return false;
    const Vec3d& n = target.normals[j];
    const double r = n.dot(p - target.points[j]);
    const double w = robust_weight(options.kernel, options.kernel_scale, r);
    Vec6d J;
    J.head<3>() = (p - anchor).cross(n);
    J.tail<3>() = n;
    sum.H.noalias() += w * J * J.transpose();
    sum.b.noalias() += w * r * J;
    sum.cost += w * r * r;
    sum.squared_error += d2;
    ++sum.inliers;
    return true;
  }
};

class IcpPointToPlane final : public Registration {
 public:
  explicit IcpPointToPlane(const MethodParams& params) {
    settings_ = read_settings("icp_p2l", params, {}, schedule_params(schedule_));
    check_schedule("icp_p2l", schedule_);
  }
  [[nodiscard]] std::string name() const override { return "icp_p2l"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    if (!target.has_normals()) return failed_result(T_guess, "icp_p2l needs target normals");
    const KdTree tree(target.points);
    const WarmMatcher matcher(tree, target.points, source.size());
    SolverSettings settings = settings_;
    settings.anchor = centroid(target.points);
    return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
      const RegistrationOptions& o = stage.options;
      const PointToPlaneFactor factor{source, target, matcher, o, stage.anchor,
                                      o.max_correspondence_distance * o.max_correspondence_distance};
      return optimize(source.size(), T0, stage, linearizer(factor, source.size(), o.threads));
    });
  }

 private:
  SolverSettings settings_;
  DistanceSchedule schedule_;
};

}  // namespace

std::unique_ptr<Registration> make_icp_p2l(const MethodParams& params) {
  return std::make_unique<IcpPointToPlane>(params);
}

}  // namespace synthreg::reg
