// Colour 6-D GICP (Korn, Holzkothen, Pauli 2014, "Color supported generalized-ICP", VISAPP):
// correspondences by nearest neighbour in (x, y, z, λ·colour) as in Johnson & Kang, then the
// Generalized-ICP plane-to-plane cost of Segal et al. 2009 (eq. (2)) on the matched positions.
// Korn et al. use L*a*b*; we use the cloud's colours with one weight λ (color_weight, m per unit).
// 3-D matches farther than max_correspondence_distance are rejected.
#include <cmath>

#include "color6d_kdtree.hpp"
#include "gicp_factor.hpp"
#include "method_common.hpp"
#include "synthreg/error.hpp"

namespace synthreg::reg {

namespace {

struct Color6dGicpFactor {
  const Cloud& source;
  const Cloud& target;
  const ColorKdTree& tree;
  RegistrationOptions options;
  Vec3d anchor;
  double max_d2;

  bool linearize(std::size_t i, const Mat4d& T, LinearSystem& sum) const {
    const Mat3d R = T.topLeftCorner<3, 3>();
    const Vec3d p = R * source.points[i] + T.topRightCorner<3, 1>();
    std::size_t j = 0;
    double d6 = 0.0;
    if (!tree.nearest_within_3d(p, source.colors[i], max_d2, j, d6)) return false;
    const double d2 = (p - target.points[j]).squaredNorm();
    if (d2 > max_d2) return false;
    const double w = robust_weight(options.kernel, options.kernel_scale, std::sqrt(d2));
    add_gicp_term(p, target.points[j], R * source.covariances[i] * R.transpose(), target.covariances[j], anchor, w, d2,
                  sum);
    return true;
  }
};

class Color6dGicp final : public Registration {
 public:
  explicit Color6dGicp(const MethodParams& params) {
    std::vector<NumericParam> extra = schedule_params(schedule_);
    extra.push_back(real_param("color_weight", &color_weight_));
    settings_ = read_settings("color6d_gicp", params, {}, extra);
    check_schedule("color6d_gicp", schedule_);
    if (!(color_weight_ >= 0.0)) throw Error("method 'color6d_gicp': color_weight must not be negative");
  }
  [[nodiscard]] std::string name() const override { return "color6d_gicp"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    j["color_weight"] = color_weight_;
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.colors = true;
    n.covariances = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
    if (!source.has_colors() || !target.has_colors())
      return failed_result(T_guess, "color6d_gicp needs colours on both clouds");
    if (!source.has_covariances() || !target.has_covariances())
      return failed_result(T_guess, "color6d_gicp needs covariances on both clouds");
    try {
      const ColorKdTree tree(target, color_weight_);
      SolverSettings settings = settings_;
      settings.anchor = centroid(target.points);
      return run_schedule(settings, schedule_, T_guess, [&](const SolverSettings& stage, const Mat4d& T0, std::size_t, bool) {
        const RegistrationOptions& o = stage.options;
        const Color6dGicpFactor factor{source, target, tree, o, stage.anchor,
                                       o.max_correspondence_distance * o.max_correspondence_distance};
        return optimize(source.size(), T0, stage, linearizer(factor, source.size(), o.threads));
      });
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("exception: ") + e.what());
    }
  }

 private:
  SolverSettings settings_;
  DistanceSchedule schedule_;
  double color_weight_ = 0.05;  ///< m per unit colour
};

}  // namespace

std::unique_ptr<Registration> make_color6d_gicp(const MethodParams& params) {
  return std::make_unique<Color6dGicp>(params);
}

}  // namespace synthreg::reg
