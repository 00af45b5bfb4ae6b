// Generalized ICP (Segal, Haehnel, Thrun 2009, "Generalized-ICP", RSS): plane-to-plane matching
// with per-point local-surface covariances regularised to (1, 1, ε) (Sec. III-B); each nearest
// match (p, q) contributes rᵀ(C_q + R·C_p·Rᵀ)⁻¹r (eq. (2)), minimised by Gauss–Newton on SE(3)
// (as Open3D and small_gicp do, rather than the paper's conjugate gradients).
#include <cmath>

#include "gicp_factor.hpp"
#include "method_common.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

struct GicpFactor {
  const Cloud& source;
  const Cloud& target;
  const WarmMatcher& matcher;
  RegistrationOptions options;
  Vec3d anchor;
  double max_d2;

  bool linearize(std::size_t i, const Mat4d& T, LinearSystem& sum) const {
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d p = R * source.points[i] + T.topRightCorner<3, 1>();
    std::size_t j = 0;
    double d2 = 0.0;
    if (!matcher.match(i, p, max_d2, j, d2)) return false;
    const double w = robust_weight(options.kernel, options.kernel_scale, std::sqrt(d2));
    add_gicp_term(p, target.points[j], R * source.covariances[i] * R.transpose(), target.covariances[j], anchor, w, d2,
                  sum);
    return true;
  }
};

class Gicp final : public Registration {
 public:
  explicit Gicp(const MethodParams& params) {
    settings_ = read_settings("gicp", params, {}, schedule_params(schedule_));
    check_schedule("gicp", schedule_);
  }
  [[nodiscard]] std::string name() const override { return "gicp"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.covariances = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    if (!source.has_covariances() || !target.has_covariances())
      return failed_result(T_guess, "gicp needs covariances on both clouds");
    const KdTree tree(target.points);
    const WarmMatcher matcher(tree, target.points, source.size());
    SolverSettings settings = settings_;
    settings.anchor = centroid(target.points);
    return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
      const RegistrationOptions& o = stage.options;
      const GicpFactor factor{source, target, matcher, o, stage.anchor,
                              o.max_correspondence_distance * o.max_correspondence_distance};
      return optimize(source.size(), T0, stage, linearizer(factor, source.size(), o.threads));
    });
  }

 private:
  SolverSettings settings_;
  DistanceSchedule schedule_;
};

}  // namespace

std::unique_ptr<Registration> make_gicp(const MethodParams& params) { return std::make_unique<Gicp>(params); }

}  // namespace synthreg::reg
