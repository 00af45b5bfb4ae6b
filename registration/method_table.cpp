// The method table (method_table.hpp) and the registry that reads it: make_registration,
// registration_names.
#include "synthreg/registration/method_table.hpp"

#include <algorithm>

#include "method_common.hpp"
#include "peers/peers.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/composite.hpp"
#include "synthreg/registration/fgr.hpp"
#include "synthreg/registration/ikcp.hpp"
#include "synthreg/registration/ransac.hpp"

namespace synthreg::reg {

namespace {

/// A peer method whose backend was not built: every problem fails with the reason, so a study
/// that lists it still runs the others and says why this one has no results.
class UnbuiltPeer final : public Registration {
 public:
  UnbuiltPeer(std::string name, MethodParams params, std::string why)
      : name_(std::move(name)), params_(std::move(params)), why_(std::move(why)) {}
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override {
    nlohmann::json j = {{"backend", "not built"}};
    for (const auto& [k, v] : params_) j[k] = v;
    return j;
  }
  [[nodiscard]] CloudNeeds needs() const override { return {}; }
  [[nodiscard]] RegistrationResult align(const Cloud&, const Cloud&, const Mat4d& T_guess) const override {
    return failed_result(T_guess, name_ + ": " + why_);
  }

 private:
  std::string name_;
  MethodParams params_;
  std::string why_;
};

/// A factory of a method whose constructor takes only its parameters (the name is its own).
MethodFactory by_params(std::unique_ptr<Registration> (*make)(const MethodParams&)) {
  return [make](const std::string&, const MethodParams& params) { return make(params); };
}

#if !SYNTHREG_WITH_OPEN3D || !SYNTHREG_WITH_PCL
MethodFactory unbuilt(const char* backend, const char* package) {
  const std::string why = std::string("the ") + backend + " backend was not built (" + package +
                          " was not found when SynthReg was configured; scripts/install-deps installs it)";
  return [why](const std::string& name, const MethodParams& params) {
    return std::make_unique<UnbuiltPeer>(name, params, why);
  };
}
#endif

MethodFactory open3d_factory() {
#if SYNTHREG_WITH_OPEN3D
  return make_open3d;
#else
  return unbuilt("Open3D", "libopen3d-dev");
#endif
}

MethodFactory pcl_factory() {
#if SYNTHREG_WITH_PCL
  return make_pcl;
#else
  return unbuilt("PCL", "libpcl-dev");
#endif
}

std::vector<MethodInfo> make_table() {
  constexpr MethodKind local = MethodKind::local, global = MethodKind::global;
  const bool open3d = SYNTHREG_WITH_OPEN3D + 0 != 0, pcl = SYNTHREG_WITH_PCL + 0 != 0;
  // name, kind, factory, sensor samples, refines depth, schedule, built
  return {
      {"icp_p2p", local, by_params(make_icp_p2p), false, false, true, true},
      {"icp_p2l", local, by_params(make_icp_p2l), false, false, true, true},
      {"gicp", local, by_params(make_gicp), false, false, true, true},
      {"color_icp", local, by_params(make_color_icp), false, false, true, true},
      {"color6d_icp", local, by_params(make_color6d_icp), false, false, true, true},
      {"color6d_gicp", local, by_params(make_color6d_gicp), false, false, true, true},
      {"multiscale_icp", local, by_params(make_multiscale_icp), false, false, false, true},
      {"ransac", global, by_params(make_ransac), false, false, false, true},
      {"fgr", global, by_params(make_fgr), false, false, false, true},
      {"ikcp_k1", local, make_ikcp, true, true, false, true},
      {"ikcp_k5", local, make_ikcp, true, true, false, true},
      {"ikcp_k10", local, make_ikcp, true, true, false, true},
      {"open3d_icp_p2p", local, open3d_factory(), false, false, true, open3d},
      {"open3d_icp_p2l", local, open3d_factory(), false, false, true, open3d},
      {"open3d_gicp", local, open3d_factory(), false, false, true, open3d},
      {"open3d_color_icp", local, open3d_factory(), false, false, true, open3d},
      {"open3d_ransac", global, open3d_factory(), false, false, false, open3d},
      {"open3d_fgr", global, open3d_factory(), false, false, false, open3d},
      {"pcl_gicp", local, pcl_factory(), false, false, true, pcl},
      {"pcl_gicp6d", local, pcl_factory(), false, false, true, pcl},
      {"pcl_ndt", local, pcl_factory(), false, false, false, pcl},
  };
}

const MethodInfo* table_entry(const std::string& name) {
  const auto& table = method_table();
  const auto it = std::find_if(table.begin(), table.end(), [&](const MethodInfo& m) { return m.name == name; });
  return it == table.end() ? nullptr : &*it;
}

/// ikcp and ikcp_k<K> (docs/ikcp.md "Presets"): ikcp_options checks the digits.
bool ikcp_family(const std::string& name) { return name == "ikcp" || name.rfind("ikcp_k", 0) == 0; }

MethodInfo composite_info(const std::string& name, std::size_t plus) {
  const std::string first = name.substr(0, plus), second = name.substr(plus + 1);
  const std::optional<MethodInfo> global = find_method(first);
  if (!global || global->kind != MethodKind::global)
    throw Error("composite '" + name + "': the first stage '" + first + "' is not a global method (ransac, fgr)");
  if (second.find('+') != std::string::npos || is_global_method(second))
    throw Error("composite '" + name + "': the second stage '" + second + "' must be a local method");
  const MethodInfo local = method_info(second);
  MethodInfo info;
  info.name = name;
  info.kind = MethodKind::composite;
  // The clouds are prepared for the local stage (the global stage downsamples its own copy).
  info.sensor_samples = local.sensor_samples;
  info.built = global->built && local.built;
  info.factory = [g = *global, local](const std::string& n, const MethodParams& params) {
    return make_composite(n, g, local, params);
  };
  return info;
}

}  // namespace

const std::vector<MethodInfo>& method_table() {
  static const std::vector<MethodInfo> table = make_table();
  return table;
}

std::optional<MethodInfo> find_method(const std::string& name) {
  if (const MethodInfo* m = table_entry(name)) return *m;
  if (const std::size_t plus = name.find('+'); plus != std::string::npos) return composite_info(name, plus);
  if (ikcp_family(name)) {
    MethodInfo m = *table_entry("ikcp_k10");
    m.name = name;
    return m;
  }
  return std::nullopt;
}

MethodInfo method_info(const std::string& name) {
  if (std::optional<MethodInfo> m = find_method(name)) return *m;
  std::string known;
  for (const std::string& n : registration_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown registration method '" + name + "' (known: " + known +
              ", and GLOBAL+LOCAL such as ransac+icp_p2l, fgr+icp_p2l)");
}

bool is_global_method(const std::string& name) {
  const MethodInfo* m = table_entry(name);
  return m && m->kind == MethodKind::global;
}

std::unique_ptr<Registration> make_registration(const std::string& name, const MethodParams& params) {
  const MethodInfo m = method_info(name);
  return m.factory(name, params);
}

std::vector<std::string> registration_names() {
  std::vector<std::string> names;
  for (const MethodInfo& m : method_table())
    if (m.built) names.push_back(m.name);
  return names;
}

}  // namespace synthreg::reg
