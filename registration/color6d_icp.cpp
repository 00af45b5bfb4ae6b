// Colour 6-D ICP (Johnson & Kang 1999, "Registration and integration of textured 3D data",
// Image and Vision Computing 17): nearest neighbours in the 6-D space (x, y, z, λ·r, λ·g, λ·b),
// so colour disambiguates geometrically similar matches, followed by the closed-form
// point-to-point step (Besl–McKay / Umeyama) on the matched 3-D positions. Matches farther than
// max_correspondence_distance in 3-D are rejected. λ (color_weight) is in metres per unit of
// colour; Johnson & Kang weight colour channels by constants in the same way (their Sec. 3).
#include <cmath>

#include "color6d_kdtree.hpp"
#include "method_common.hpp"
#include "synthreg/error.hpp"

namespace synthreg::reg {

namespace {

class Color6dIcp final : public Registration {
 public:
  explicit Color6dIcp(const MethodParams& params) {
    std::vector<NumericParam> extra = schedule_params(schedule_);
    extra.push_back(real_param("color_weight", &color_weight_));
    SolverSettings preset;
    preset.options.max_iterations = 100;  // point-to-point step, as icp_p2p
    settings_ = read_settings("color6d_icp", params, preset, extra);
    check_schedule("color6d_icp", schedule_);
    if (!(color_weight_ >= 0.0)) throw Error("method 'color6d_icp': color_weight must not be negative");
  }
  [[nodiscard]] std::string name() const override { return "color6d_icp"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    j["color_weight"] = color_weight_;
    schedule_json(schedule_, j);
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.colors = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (auto why = check_cloud(source, "source", 3); !why.empty()) return failed_result(T_guess, why);
    if (auto why = check_cloud(target, "target", 3); !why.empty()) return failed_result(T_guess, why);
    if (!source.has_colors() || !target.has_colors())
      return failed_result(T_guess, "color6d_icp needs colours on both clouds");
    try {
      const ColorKdTree tree(target, color_weight_);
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
            double d6 = 0.0;
            if (!tree.nearest_within_3d(p, source.colors[i], max_d2, j, d6)) return;
            const double d2 = (p - target.points[j]).squaredNorm();
            if (d2 > max_d2) return;
            const double w = robust_weight(o.kernel, o.kernel_scale, std::sqrt(d2));
            sum.add(p - anchor, target.points[j] - anchor, w, d2);
          });
        };
        return optimize_closed_form(source.size(), T0, stage, anchor, sum_pairs);
      });
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("exception: ") + e.what());
    }
  }

 private:
  SolverSettings settings_;
  DistanceSchedule schedule_;
  double color_weight_ = 0.05;  ///< m per unit colour: a full colour step counts as 5 cm
};

}  // namespace

std::unique_ptr<Registration> make_color6d_icp(const MethodParams& params) {
  return std::make_unique<Color6dIcp>(params);
}

}  // namespace synthreg::reg
