// Multi-scale point-to-plane ICP, coarse to fine (the Comparative Evaluation thesis's defaults: voxel 0.1 / 0.05 /
// 0.01 m with 50 / 30 / 14 iterations). Each level voxel-downsamples both clouds (normals are
// the re-normalised voxel means of the input normals), runs point-to-plane ICP (Chen & Medioni)
// with max_correspondence_distance = distance_factor · voxel, and hands its pose to the next
// level. The per-iteration log runs on across levels. A coarse level that cannot run (too few
// points at that voxel size) is skipped; the last level decides the status.
#include <array>
#include <cstdio>
#include <cmath>
#include <string>

#include "method_common.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/preprocess.hpp"

namespace synthreg::reg {

namespace {

constexpr int kLevels = 3;

class MultiscaleIcp final : public Registration {
 public:
  explicit MultiscaleIcp(const MethodParams& params) {
    std::vector<NumericParam> extra{real_param("distance_factor", &distance_factor_)};
    for (int l = 0; l < kLevels; ++l) {
      const auto k = static_cast<std::size_t>(l);
      extra.push_back(real_param("voxel_" + std::to_string(l), &voxel_[k]));
      extra.push_back(int_param("iterations_" + std::to_string(l), &iterations_[k], 0, 1'000'000'000));
    }
    SolverSettings preset;
    settings_ = read_settings("multiscale_icp", params, preset, extra);
    for (double v : voxel_)
      if (!(v >= 0.0)) throw Error("method 'multiscale_icp': voxel sizes must not be negative");
    if (!(distance_factor_ > 0.0)) throw Error("method 'multiscale_icp': distance_factor must be positive");
  }
  [[nodiscard]] std::string name() const override { return "multiscale_icp"; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = settings_json(settings_);
    j.erase("max_iterations");               // per level instead
    j.erase("max_correspondence_distance");  // distance_factor · voxel per level
    j["distance_factor"] = distance_factor_;
    for (int l = 0; l < kLevels; ++l) {
      const auto k = static_cast<std::size_t>(l);
      j["voxel_" + std::to_string(l)] = voxel_[k];
      j["iterations_" + std::to_string(l)] = iterations_[k];
    }
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n;
    n.normals = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    if (!target.has_normals()) return failed_result(T_guess, "multiscale_icp needs target normals");
    RegistrationResult total;
    total.T_target_source = T_guess;
    int iteration_offset = 0;
    try {
      for (int l = 0; l < kLevels; ++l) {
        const auto k = static_cast<std::size_t>(l);
        if (iterations_[k] <= 0) continue;
        if (auto why = check_cloud(source, "source", 6); !why.empty()) return failed_result(T_guess, why);
        if (auto why = check_cloud(target, "target", 6); !why.empty()) return failed_result(T_guess, why);
        const Cloud s = voxel_downsample(source, voxel_[k]);
        const Cloud t = voxel_downsample(target, voxel_[k]);
        MethodParams level;
        auto set = [&](const std::string& key, double v) {
          char buf[64];
          std::snprintf(buf, sizeof buf, "%.17g", v);
          level[key] = buf;
        };
        const RegistrationOptions& o = settings_.options;
        set("max_correspondence_distance", distance_factor_ * (voxel_[k] > 0.0 ? voxel_[k] : 0.01));
        set("max_iterations", iterations_[k]);
        set("coarse_correspondence_distance", 0.0);  // the levels are this method's own schedule
        set("translation_tolerance", o.translation_tolerance);
        set("rotation_tolerance", o.rotation_tolerance);
        set("kernel_scale", o.kernel_scale);
        set("threads", o.threads);
        level["kernel"] = kernel_name(o.kernel);
        level["optimizer"] = settings_.levenberg_marquardt ? "lm" : "gn";
        const RegistrationResult r = make_icp_p2l(level)->align(s, t, total.T_target_source);
        const bool last = l == kLevels - 1;
        if (r.status != Status::ok) {
          if (last) {
            total.status = r.status;
            total.reason = "level " + std::to_string(l) + " (voxel " + std::to_string(voxel_[k]) + " m): " + r.reason;
            total.converged = false;
            return total;
          }
          continue;
        }
        for (IterationLog e : r.log) {
          e.iteration += iteration_offset;
          total.log.push_back(e);
        }
        iteration_offset += r.iterations;
        total.T_target_source = r.T_target_source;
        total.iterations = iteration_offset;
        total.rmse = r.rmse;
        total.fitness = r.fitness;
        total.converged = r.converged;
      }
      if (total.log.empty()) return failed_result(T_guess, "no level could run");
      return total;
    } catch (const std::exception& e) {
      return failed_result(T_guess, std::string("exception: ") + e.what());
    }
  }

 private:
  SolverSettings settings_;
  std::array<double, kLevels> voxel_{0.1, 0.05, 0.01};
  std::array<int, kLevels> iterations_{50, 30, 14};
  double distance_factor_ = 1.5;
};

}  // namespace

std::unique_ptr<Registration> make_multiscale_icp(const MethodParams& params) {
  return std::make_unique<MultiscaleIcp>(params);
}

}  // namespace synthreg::reg
