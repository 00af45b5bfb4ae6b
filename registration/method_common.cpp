// Parameter reading shared by the built-in methods (see method_common.hpp).
#include "method_common.hpp"

#include <cmath>

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg::reg {

SolverSettings read_settings(const std::string& method, const MethodParams& params, SolverSettings preset,
                             const std::vector<NumericParam>& extra) {
  ParamReader reader("method '" + method + "'", params);
  std::string kernel = kernel_name(preset.options.kernel), optimizer = preset.levenberg_marquardt ? "lm" : "gn";
  reader.read_choice("kernel", kernel, {"none", "huber", "tukey"});
  reader.read_choice("optimizer", optimizer, {"gn", "lm"});
  preset.options.kernel = parse_kernel(kernel);
  preset.levenberg_marquardt = optimizer == "lm";
  RegistrationOptions& o = preset.options;
  reader.read("max_correspondence_distance", o.max_correspondence_distance);
  reader.read_int("max_iterations", o.max_iterations, 0, 1'000'000'000);
  reader.read("translation_tolerance", o.translation_tolerance);
  reader.read("rotation_tolerance", o.rotation_tolerance);
  reader.read("kernel_scale", o.kernel_scale);
  reader.read_int("threads", o.threads, 0, 1'000'000'000);
  reader.read("lm_initial_lambda", preset.lm_initial_lambda);
  for (const NumericParam& p : extra) {
    if (p.real) reader.read(p.key, *p.real);
    if (p.integer) reader.read_int(p.key, *p.integer, p.lo, p.hi);
    if (p.flag) reader.read_bool(p.key, *p.flag);
  }
  reader.finish();
  if (!(o.max_correspondence_distance > 0.0))
    throw Error("method '" + method + "': max_correspondence_distance must be positive");
  if (!(o.kernel_scale > 0.0)) throw Error("method '" + method + "': kernel_scale must be positive");
  if (o.translation_tolerance < 0.0 || o.rotation_tolerance < 0.0)
    throw Error("method '" + method + "': tolerances must not be negative");
  return preset;
}

nlohmann::json settings_json(const SolverSettings& s) {
  const RegistrationOptions& o = s.options;
  return {{"max_correspondence_distance", o.max_correspondence_distance},
          {"max_iterations", o.max_iterations},
          {"translation_tolerance", o.translation_tolerance},
          {"rotation_tolerance", o.rotation_tolerance},
          {"kernel", kernel_name(o.kernel)},
          {"kernel_scale", o.kernel_scale},
          {"threads", o.threads},
          {"optimizer", s.levenberg_marquardt ? "lm" : "gn"},
          {"lm_initial_lambda", s.lm_initial_lambda}};
}

std::vector<NumericParam> schedule_params(DistanceSchedule& schedule) {
  return {real_param("coarse_correspondence_distance", &schedule.coarse),
          real_param("distance_factor_per_stage", &schedule.factor)};
}

void check_schedule(const std::string& method, const DistanceSchedule& schedule) {
  if (!(schedule.coarse >= 0.0) || !std::isfinite(schedule.coarse))
    throw Error("method '" + method + "': coarse_correspondence_distance must be >= 0");
  if (!(schedule.factor > 0.0 && schedule.factor < 1.0))
    throw Error("method '" + method + "': distance_factor_per_stage must be in (0, 1)");
}

void schedule_json(const DistanceSchedule& schedule, nlohmann::json& j) {
  j["coarse_correspondence_distance"] = schedule.coarse;
  j["distance_factor_per_stage"] = schedule.factor;
}

std::vector<double> stage_distances(const DistanceSchedule& schedule, double fine) {
  std::vector<double> d;
  // Stages closer than 10 % to `fine` are merged into it (they would repeat the final stage).
  for (double x = schedule.coarse; x > 1.1 * fine && d.size() < 64; x *= schedule.factor) d.push_back(x);
  d.push_back(fine);
  return d;
}

RegistrationResult run_schedule(const SolverSettings& settings, const DistanceSchedule& schedule, const Mat4d& T_guess,
                                const StageFunction& run_stage) {
  const std::vector<double> distances = stage_distances(schedule, settings.options.max_correspondence_distance);
  RegistrationResult total;
  total.T_target_source = T_guess;
  int offset = 0;
  for (std::size_t k = 0; k < distances.size(); ++k) {
    const bool last = k + 1 == distances.size();
    SolverSettings stage = settings;
    stage.options.max_correspondence_distance = distances[k];
    RegistrationResult r = run_stage(stage, total.T_target_source, k, last);
    if (r.status != Status::ok) {
      if (!last) continue;
      r.T_target_source = total.T_target_source;
      r.log.insert(r.log.begin(), total.log.begin(), total.log.end());
      r.iterations += offset;
      if (distances.size() > 1) r.reason = "final stage (" + std::to_string(distances[k]) + " m): " + r.reason;
      return r;
    }
    for (IterationLog e : r.log) {
      e.iteration += offset;
      total.log.push_back(e);
    }
    offset += r.iterations;
    total.T_target_source = r.T_target_source;
    total.iterations = offset;
    total.rmse = r.rmse;
    total.fitness = r.fitness;
    total.converged = r.converged;
    total.status = r.status;
    total.reason = r.reason;
  }
  return total;
}

RegistrationResult failed_result(const Mat4d& T_guess, std::string reason) {
  RegistrationResult r;
  r.T_target_source = T_guess;
  r.status = Status::failed;
  r.reason = std::move(reason);
  return r;
}

}  // namespace synthreg::reg
