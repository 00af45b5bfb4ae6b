// Point-to-point ICP (Besl & McKay 1992): match each source point to its nearest target point,
// then move by the closed-form rigid motion that best aligns the matches (Umeyama 1991 / Horn
// 1987), repeated. Cost Σ ‖R·p + t − q‖² (Besl & McKay eq. (2) with the nearest-point operator).
#include <cmath>

#include "method_common.hpp"
#include "synthreg/registration/kdtree.hpp"

namespace synthreg::reg {

namespace {

class IcpPointToPoint final : public Registration {
 public:
  explicit IcpPointToPoint(const MethodParams& params) {
    settings_ = read_settings("icp_p2p", params, preset(), schedule_params(schedule_));
    check_schedule("icp_p2p", schedule_);
  }
  [[nodiscard]] std::string name() const override { return "icp_p2p"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override { return {}; }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 3); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 3); !why.empty()) return failed_result(T_guess, why);
    const KdTree tree(target.points);
    const WarmMatcher matcher(tree, target.points, source.size());
    const Vec3d anchor = centroid(target.points);
    return run_schedule(settings_, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
      const RegistrationOptions& o = stage.options;
      const double max_d2 = o.max_correspondence_distance * o.max_correspondence_distance;
      auto sum_pairs = [&](const Mat4d& T) {
        const Mat3d R = rotation_of(T);
        const Vec3d t = translation_of(T);
        return reduce_chunks<PointPairSums>(source.size(), o.threads, [&](std::size_t i, PointPairSums& sum) {
          const Vec3d p = R * source.points[i] + t;
          std::size_t j = 0;
          double d2 = 0.0;
          if (!matcher.match(i, p, max_d2, j, d2)) return;
          const double w = robust_weight(o.kernel, o.kernel_scale, std::sqrt(d2));
          sum.add(p - anchor, target.points[j] - anchor, w, d2);
        });
      };
      return optimize_closed_form(source.size(), T0, stage, anchor, sum_pairs);
    });
  }

 private:
  /// Point-to-point converges linearly, and slowly along directions only a few features constrain
  /// (a floor sliding under a wall): it gets more iterations per stage than the Gauss–Newton
  /// methods (docs/registration.md "Defaults").
  static SolverSettings preset() {
    SolverSettings s;
    s.options.max_iterations = 100;
    return s;
  }
  SolverSettings settings_;
  DistanceSchedule schedule_;
};

}  // namespace

std::unique_ptr<Registration> make_icp_p2p(const MethodParams& params) {
  return std::make_unique<IcpPointToPoint>(params);
}

}  // namespace synthreg::reg
