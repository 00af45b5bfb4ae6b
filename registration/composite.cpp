// GLOBAL+LOCAL composition (composite.hpp).
#include "synthreg/registration/composite.hpp"

#include <utility>

#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg::reg {

namespace {

class Composite final : public Registration {
 public:
  Composite(std::string name, std::unique_ptr<Registration> global, std::unique_ptr<Registration> local)
      : name_(std::move(name)), global_(std::move(global)), local_(std::move(local)) {}

  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override {
    return {{"global", {{"method", global_->name()}, {"parameters", global_->parameters()}}},
            {"local", {{"method", local_->name()}, {"parameters", local_->parameters()}}}};
  }
  [[nodiscard]] CloudNeeds needs() const override {
    CloudNeeds n = local_->needs();
    n.normals = true;
    return n;
  }

  [[nodiscard]] RegistrationResult align(const Cloud& source, const Cloud& target, const Mat4d& T_guess) const override {
    RegistrationResult g = global_->align(source, target, T_guess);
    if (g.status != Status::ok) {
      g.status = Status::failed;
      g.reason = "global stage (" + global_->name() + "): " + g.reason;
      return g;
    }
    RegistrationResult l = local_->align(source, target, g.T_target_source);
    RegistrationResult r = l;
    r.log = g.log;
    const int offset = g.log.empty() ? 0 : g.log.back().iteration + 1;
    for (IterationLog e : l.log) {
      e.iteration += offset;
      r.log.push_back(e);
    }
    r.iterations = g.iterations + l.iterations;
    if (l.status != Status::ok) {
      r.status = Status::failed;
      r.reason = "local stage (" + local_->name() + "): " + l.reason;
    }
    return r;
  }

 private:
  std::string name_;
  std::unique_ptr<Registration> global_, local_;
};

}  // namespace

std::unique_ptr<Registration> make_composite(const std::string& name, const MethodInfo& global, const MethodInfo& local,
                                             const MethodParams& params) {
  if (global.kind != MethodKind::global)
    throw Error("composite '" + name + "': the first stage '" + global.name + "' is not a global method (ransac, fgr)");
  if (local.kind != MethodKind::local)
    throw Error("composite '" + name + "': the second stage '" + local.name + "' must be a local method");
  MethodParams global_params, local_params;
  for (const auto& [key, value] : params) {
    if (key.rfind("global.", 0) == 0)
      global_params[key.substr(7)] = value;
    else if (key.rfind("local.", 0) == 0)
      local_params[key.substr(6)] = value;
    else
      throw Error("method '" + name + "': parameter '" + key + "' needs a 'global.' or 'local.' prefix (e.g. local.max_iterations)");
  }
  std::unique_ptr<Registration> global_method = global.factory(global.name, global_params);
  // The local stage starts within the global stage's inlier distance of the answer: its
  // coarse-to-fine schedule (docs/registration.md) starts there too, unless set: a coarser start
  // (0.5 m, the default once) let a partially overlapping pair slide away from a good global pose.
  const nlohmann::json gp = global_method->parameters();
  // The global method's inlier bound: fgr's fitness_distance (its max_correspondence_distance is
  // the robust kernel's floor), ransac's max_correspondence_distance.
  const char* bound = gp.contains("fitness_distance") ? "fitness_distance" : "max_correspondence_distance";
  if (local.schedule && !local_params.count("coarse_correspondence_distance") && gp.contains(bound))
    local_params["coarse_correspondence_distance"] = exact_number(gp[bound].get<double>());
  std::unique_ptr<Registration> local_method = local.factory(local.name, local_params);
  return std::make_unique<Composite>(name, std::move(global_method), std::move(local_method));
}

}  // namespace synthreg::reg
