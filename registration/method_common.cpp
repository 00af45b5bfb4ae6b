// Parameter reading shared by the built-in methods (see method_common.hpp).
#include "method_common.hpp"

#include <cmath>

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"

namespace synthreg::reg {

namespace {

void check_integer(const std::string& method, const std::string& key, double value, double min) {
  if (value != std::floor(value) || value < min || value > 1e9)
    throw Error("method '" + method + "': parameter " + key + " must be an integer >= " +
                std::to_string(static_cast<long long>(min)));
}

}  // namespace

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

RegistrationResult failed_result(const Mat4d& T_guess, std::string reason) {
  RegistrationResult r;
  r.T_target_source = T_guess;
  r.status = "failed";
  r.reason = std::move(reason);
  return r;
}

}  // namespace synthreg::reg
