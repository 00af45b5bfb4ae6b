// make_registration / registration_names: the built-in methods by name.
#include <functional>
#include <map>

#include "method_common.hpp"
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
  std::string known;
  for (const std::string& n : registration_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown registration method '" + name + "' (known: " + known + ", and GLOBAL+LOCAL such as ransac+icp_p2l, fgr+icp_p2l)");
}

bool is_global_method(const std::string& name) { return name == "ransac" || name == "fgr"; }

std::vector<std::string> registration_names() {
  std::vector<std::string> names = {"icp_p2p",     "icp_p2l",      "gicp",          "color_icp",
                                    "color6d_icp", "color6d_gicp", "multiscale_icp", "ransac", "fgr"};
#if SYNTHREG_HAVE_IKCP
  for (const char* n : {"ikcp_k1", "ikcp_k5", "ikcp_k10"}) names.emplace_back(n);
#endif
  return names;
}

}  // namespace synthreg::reg
