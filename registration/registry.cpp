// make_registration / registration_names: the built-in methods by name.
#include <algorithm>
#include <functional>
#include <map>

#include "method_common.hpp"
#include "peers/peers.hpp"
#include "synthreg/error.hpp"
#include "synthreg/registration/composite.hpp"
#include "synthreg/registration/fgr.hpp"
#include "synthreg/registration/ransac.hpp"
#include "synthreg/registration/registration.hpp"

// ---- IKCP hook (ikcp_k1 / ikcp_k5 / ikcp_k10, owned by registration/ikcp.cpp) ----------------
// Names starting with "ikcp" go to make_ikcp() when its header exists.
#if __has_include("synthreg/registration/ikcp.hpp")
#include "synthreg/registration/ikcp.hpp"
#define SYNTHREG_HAVE_IKCP 1
#else
#define SYNTHREG_HAVE_IKCP 0
#endif
// -----------------------------------------------------------------------------------------------

namespace synthreg::reg {

namespace {

using Factory = std::function<std::unique_ptr<Registration>(const MethodParams&)>;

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

const std::map<std::string, Factory>& builtin() {
  static const std::map<std::string, Factory> methods = {
      {"icp_p2p", make_icp_p2p},         {"icp_p2l", make_icp_p2l},
      {"gicp", make_gicp},               {"color_icp", make_color_icp},
      {"color6d_icp", make_color6d_icp}, {"color6d_gicp", make_color6d_gicp},
      {"multiscale_icp", make_multiscale_icp},
      {"ransac", make_ransac},  // global (composite.hpp): ignore the initial guess
      {"fgr", make_fgr},
  };
  return methods;
}

}  // namespace

std::unique_ptr<Registration> make_registration(const std::string& name, const MethodParams& params) {
  if (const auto it = builtin().find(name); it != builtin().end()) return it->second(params);
  if (name.find('+') != std::string::npos) return make_composite(name, params);  // GLOBAL+LOCAL
#if SYNTHREG_HAVE_IKCP
  if (name.rfind("ikcp", 0) == 0) return make_ikcp(name, params);
#endif
  const auto& peers = open3d_method_names();
  if (std::find(peers.begin(), peers.end(), name) != peers.end()) {
#if SYNTHREG_WITH_OPEN3D
    return make_open3d(name, params);
#else
    return std::make_unique<UnbuiltPeer>(name, params,
                                         "the Open3D backend was not built (libopen3d-dev was not found when SynthReg "
                                         "was configured; scripts/install-deps installs it)");
#endif
  }
  const auto& pcl_peers = pcl_method_names();
  if (std::find(pcl_peers.begin(), pcl_peers.end(), name) != pcl_peers.end()) {
#if SYNTHREG_WITH_PCL
    return make_pcl(name, params);
#else
    return std::make_unique<UnbuiltPeer>(name, params,
                                         "the PCL backend was not built (libpcl-dev was not found when SynthReg "
                                         "was configured; scripts/install-deps installs it)");
#endif
  }
  std::string known;
  for (const std::string& n : registration_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown registration method '" + name + "' (known: " + known + ", and GLOBAL+LOCAL such as ransac+icp_p2l, fgr+icp_p2l)");
}

const std::vector<std::string>& open3d_method_names() {
  static const std::vector<std::string> names = {"open3d_icp_p2p",   "open3d_icp_p2l", "open3d_gicp",
                                                 "open3d_color_icp", "open3d_ransac",  "open3d_fgr"};
  return names;
}

const std::vector<std::string>& pcl_method_names() {
  static const std::vector<std::string> names = {"pcl_gicp", "pcl_gicp6d", "pcl_ndt"};
  return names;
}

bool is_global_method(const std::string& name) {
  return name == "ransac" || name == "fgr" || name == "open3d_ransac" || name == "open3d_fgr";
}

std::vector<std::string> registration_names() {
  std::vector<std::string> names = {"icp_p2p",     "icp_p2l",      "gicp",          "color_icp",
                                    "color6d_icp", "color6d_gicp", "multiscale_icp", "ransac", "fgr"};
#if SYNTHREG_HAVE_IKCP
  for (const char* n : {"ikcp_k1", "ikcp_k5", "ikcp_k10"}) names.emplace_back(n);
#endif
#if SYNTHREG_WITH_OPEN3D
  for (const std::string& n : open3d_method_names()) names.push_back(n);
#endif
#if SYNTHREG_WITH_PCL
  for (const std::string& n : pcl_method_names()) names.push_back(n);
#endif
  return names;
}

}  // namespace synthreg::reg
