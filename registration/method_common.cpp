// Parameter reading shared by the built-in methods (see method_common.hpp).
#include "method_common.hpp"

#include <cmath>

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg::reg {

namespace {

void check_integer(const std::string& method, const std::string& key, double value, double min) {
  if (value != std::floor(value) || value < min || value > 1e9)
    throw Error("method '" + method + "': parameter " + key + " must be an integer >= " +
                std::to_string(static_cast<long long>(min)));
}

}  // namespace

double integer_param(const std::string& method, const std::string& key, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi) || value != std::floor(value))
    throw Error("method '" + method + "': " + key + " must be an integer in [" + exact_number(lo) + ", " +
                exact_number(hi) + "], got " + exact_number(value));
  return value;
}

bool flag_param(const std::string& method, const std::string& key, double value) {
  if (value != 0.0 && value != 1.0)
    throw Error("method '" + method + "': " + key + " must be 0 or 1, got " + exact_number(value));
  return value == 1.0;
}

SolverSettings read_settings(const std::string& method, const MethodParams& params, SolverSettings preset,
                             const std::vector<NumericParam>& extra) {
  MethodParams numeric = params;
  if (const auto it = numeric.find("kernel"); it != numeric.end()) {
    try {
      preset.options.kernel = parse_kernel(it->second);
    } catch (const Error& e) {
      throw Error("method '" + method + "': " + e.what());
    }
    numeric.erase(it);
  }
  if (const auto it = numeric.find("optimizer"); it != numeric.end()) {
    if (it->second == "gn")
      preset.levenberg_marquardt = false;
    else if (it->second == "lm")
      preset.levenberg_marquardt = true;
    else
      throw Error("method '" + method + "': optimizer '" + it->second + "' is not gn or lm");
    numeric.erase(it);
  }
  ParamReader reader("method '" + method + "'", numeric);
  RegistrationOptions& o = preset.options;
  double iterations = o.max_iterations, threads = o.threads;
  reader.read("max_correspondence_distance", o.max_correspondence_distance);
  reader.read("max_iterations", iterations);
  reader.read("translation_tolerance", o.translation_tolerance);
  reader.read("rotation_tolerance", o.rotation_tolerance);
  reader.read("kernel_scale", o.kernel_scale);
  reader.read("threads", threads);
  reader.read("lm_initial_lambda", preset.lm_initial_lambda);
  for (const NumericParam& p : extra) {
    reader.read(p.key, *p.value);
    if (p.integer) check_integer(method, p.key, *p.value, 0);
  }
  reader.finish();
  check_integer(method, "max_iterations", iterations, 0);
  check_integer(method, "threads", threads, 0);
  o.max_iterations = static_cast<int>(iterations);
  o.threads = static_cast<int>(threads);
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
  return {{"coarse_correspondence_distance", &schedule.coarse}, {"distance_factor_per_stage", &schedule.factor}};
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
    if (r.status != "ok") {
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
  r.status = "failed";
  r.reason = std::move(reason);
  return r;
}

}  // namespace synthreg::reg
