// The method table (registration/method_table.cpp): every method once, with its kind and needs,
// read by the registry, the composite, regrun and the fixture library.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/registration/composite.hpp"
#include "synthreg/registration/method_table.hpp"
#include "synthreg/registration/registration.hpp"

using namespace synthreg;
using namespace synthreg::reg;

TEST(RegMethodTable, EachNameOnceAndTheRegistryListsTheBuiltOnes) {
  std::set<std::string> names;
  std::vector<std::string> built;
  for (const MethodInfo& m : method_table()) {
    EXPECT_TRUE(names.insert(m.name).second) << m.name << " twice";
    EXPECT_NE(m.kind, MethodKind::composite) << m.name;  // composites are made from two entries
    ASSERT_TRUE(m.factory) << m.name;
    if (m.built) built.push_back(m.name);
    // Every entry makes its method under its name, with its defaults.
    const auto method = make_registration(m.name);
    EXPECT_EQ(method->name(), m.name);
  }
  EXPECT_EQ(registration_names(), built);
  for (const char* n : {"icp_p2p", "icp_p2l", "gicp", "color_icp", "color6d_icp", "color6d_gicp", "multiscale_icp", "ransac",
                        "fgr", "ikcp_k1", "ikcp_k5", "ikcp_k10"})
    EXPECT_TRUE(names.count(n)) << n;
}

TEST(RegMethodTable, KindsAndNeeds) {
  EXPECT_EQ(method_info("icp_p2l").kind, MethodKind::local);
  EXPECT_EQ(method_info("ransac").kind, MethodKind::global);
  EXPECT_EQ(method_info("fgr").kind, MethodKind::global);
  EXPECT_TRUE(is_global_method("ransac"));
  EXPECT_FALSE(is_global_method("icp_p2l"));
  EXPECT_FALSE(is_global_method("ransac+icp_p2l"));
  // Sensor samples and depth refinement: IKCP, and a composite keeps its local stage's samples.
  for (const char* n : {"ikcp_k1", "ikcp_k5", "ikcp_k10", "ikcp", "ikcp_k3"}) {
    EXPECT_TRUE(method_info(n).sensor_samples) << n;
    EXPECT_TRUE(method_info(n).refines_depth) << n;
  }
  EXPECT_EQ(method_info("ikcp_k3").name, "ikcp_k3");
  EXPECT_FALSE(method_info("gicp").sensor_samples);
  EXPECT_FALSE(method_info("gicp").refines_depth);
  const MethodInfo composite = method_info("ransac+ikcp_k10");
  EXPECT_EQ(composite.kind, MethodKind::composite);
  EXPECT_TRUE(composite.sensor_samples);
  EXPECT_FALSE(composite.refines_depth);
  EXPECT_FALSE(method_info("fgr+icp_p2l").sensor_samples);
  // The schedule: the ICP family has one, multiscale_icp (its levels) and IKCP (annealing) not.
  EXPECT_TRUE(method_info("icp_p2p").schedule);
  EXPECT_FALSE(method_info("multiscale_icp").schedule);
  EXPECT_FALSE(method_info("ikcp_k10").schedule);
}

TEST(RegMethodTable, TheCompositeStartsALocalScheduleOnlyWhereThereIsOne) {
  // icp_p2l has a schedule: it starts at ransac's 0.15 m inlier distance.
  const auto with = make_registration("ransac+icp_p2l");
  EXPECT_EQ(with->parameters()["local"]["parameters"]["coarse_correspondence_distance"].get<double>(), 0.15);
  // multiscale_icp and IKCP have none (the key would be refused): their own settings.
  EXPECT_NO_THROW((void)make_registration("ransac+multiscale_icp"));
  const auto ikcp = make_registration("fgr+ikcp_k1");
  EXPECT_FALSE(ikcp->parameters()["local"]["parameters"].contains("coarse_correspondence_distance"));
  // The factory is passed in: the composite of two table entries, made without the registry.
  const auto direct = make_composite("ransac+gicp", method_info("ransac"), method_info("gicp"), {{"local.max_iterations", "7"}});
  EXPECT_EQ(direct->parameters()["local"]["parameters"]["max_iterations"].get<int>(), 7);
  EXPECT_THROW((void)make_composite("gicp+ransac", method_info("gicp"), method_info("ransac"), {}), Error);
}

TEST(RegMethodTable, UnknownNamesAndBadCompositesAreErrors) {
  EXPECT_FALSE(find_method("no_such_method").has_value());
  try {
    (void)method_info("no_such_method");
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown registration method 'no_such_method'"), std::string::npos) << what;
    EXPECT_NE(what.find("icp_p2l"), std::string::npos) << what;  // the known ones are listed
  }
  EXPECT_THROW((void)make_registration("no_such_method"), Error);
  EXPECT_THROW((void)method_info("icp_p2p+icp_p2l"), Error);   // first stage not global
  EXPECT_THROW((void)method_info("ransac+fgr"), Error);        // second stage global
  EXPECT_THROW((void)method_info("ransac+gicp+icp_p2l"), Error);
  EXPECT_THROW((void)method_info("ransac+no_such_method"), Error);
  EXPECT_THROW((void)make_registration("ikcp_kx"), Error);    // the family checks its K
}

TEST(RegMethodTable, TypedParametersOfTheMethods) {
  // An integer given a fraction, a flag given 3, an unknown choice: errors naming the method and key.
  const auto message = [](const std::string& name, const MethodParams& p) -> std::string {
    try {
      (void)make_registration(name, p);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  std::string e = message("icp_p2l", {{"max_iterations", "2.5"}});
  EXPECT_NE(e.find("method 'icp_p2l': parameter max_iterations must be an integer"), std::string::npos) << e;
  e = message("ransac", {{"mutual_filter", "3"}});
  EXPECT_NE(e.find("method 'ransac': parameter mutual_filter is a flag (0 or 1), got 3"), std::string::npos) << e;
  e = message("gicp", {{"optimizer", "bfgs"}});
  EXPECT_NE(e.find("method 'gicp': parameter optimizer=bfgs is not one of gn, lm"), std::string::npos) << e;
  e = message("ikcp_k10", {{"anneal", "2"}});
  EXPECT_NE(e.find("anneal is a flag"), std::string::npos) << e;
  e = message("color_icp", {{"gradient_max_nn", "3"}});
  EXPECT_NE(e.find("gradient_max_nn must be an integer in [4, "), std::string::npos) << e;
  e = message("ransac+icp_p2l", {{"local.threads", "1.5"}});
  EXPECT_NE(e.find("threads must be an integer"), std::string::npos) << e;
  // Flags and integers read back as they were given.
  const auto m = make_registration("color_icp", {{"geometric_warmup", "0"}, {"gradient_max_nn", "12"}});
  EXPECT_EQ(m->parameters()["geometric_warmup"].get<int>(), 0);
  EXPECT_EQ(m->parameters()["gradient_max_nn"].get<int>(), 12);
}
