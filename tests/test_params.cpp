// The typed parameter reader (src/params.cpp): numbers, integers in bounds, flags, named
// choices, and unknown keys, each bad value an error naming the owner, the key and the value.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/params.hpp"
#include "test_support.hpp"

using synthreg::Error;
using synthreg::KeyValues;
using synthreg::ParamReader;
using synthreg::test::error_of;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

}  // namespace

TEST(Params, ReadsEachTypeAndKeepsDefaultsOfAbsentKeys) {
  const KeyValues kv = {{"d", "0.25"}, {"n", "30"}, {"n2", "3e1"}, {"f", "1"}, {"g", "false"}, {"c", "lm"}, {"big", "9007199254740992"}};
  ParamReader r("method 'x'", kv);
  double d = 1, absent = 7;
  int n = 0, n2 = 0, untouched = 5;
  bool f = false, g = true, h = true;
  std::string c = "gn";
  std::uint64_t big = 0;
  r.read("d", d);
  r.read("absent", absent);
  r.read_int("n", n, 0, 100);
  r.read_int("n2", n2, 0, 100);
  r.read_int("untouched", untouched, 0, 100);
  r.read_bool("f", f);
  r.read_bool("g", g);
  r.read_bool("h", h);
  r.read_choice("c", c, {"gn", "lm"});
  r.read_uint64("big", big, 0, std::uint64_t{1} << 53);
  r.finish();
  EXPECT_EQ(d, 0.25);
  EXPECT_EQ(absent, 7);
  EXPECT_EQ(n, 30);
  EXPECT_EQ(n2, 30);
  EXPECT_EQ(untouched, 5);
  EXPECT_TRUE(f);
  EXPECT_FALSE(g);
  EXPECT_TRUE(h);
  EXPECT_EQ(c, "lm");
  EXPECT_EQ(big, std::uint64_t{1} << 53);
}

TEST(Params, AnIntegerGivenAFractionOrOutOfBoundsIsAnError) {
  int n = 3;
  const std::string fraction = error_of([&] {
    const KeyValues kv = {{"max_iterations", "2.5"}};
    ParamReader("method 'icp_p2p'", kv).read_int("max_iterations", n, 0, 100);
  });
  EXPECT_TRUE(contains(fraction, "method 'icp_p2p'")) << fraction;
  EXPECT_TRUE(contains(fraction, "max_iterations must be an integer in [0, 100], got 2.5")) << fraction;
  const std::string high = error_of([&] {
    const KeyValues kv = {{"k", "1001"}};
    ParamReader("method 'ikcp_k10'", kv).read_int("k", n, 1, 1000);
  });
  EXPECT_TRUE(contains(high, "k must be an integer in [1, 1000], got 1001")) << high;
  const std::string text = error_of([&] {
    const KeyValues kv = {{"k", "ten"}};
    ParamReader("method 'ikcp_k10'", kv).read_int("k", n, 1, 1000);
  });
  EXPECT_TRUE(contains(text, "k=ten is not a finite number")) << text;
  EXPECT_EQ(n, 3);  // a refused value leaves the default
  std::uint64_t seed = 1;
  const std::string negative = error_of([&] {
    const KeyValues kv = {{"seed", "-1"}};
    ParamReader("method 'ransac'", kv).read_uint64("seed", seed, 0, 100);
  });
  EXPECT_TRUE(contains(negative, "seed must be an integer in [0, 100], got -1")) << negative;
}

TEST(Params, AFlagGivenAnythingButZeroOneTrueFalseIsAnError) {
  bool flag = false;
  for (const char* bad : {"3", "0.5", "yes", "", "nan"}) {
    const KeyValues kv = {{"mutual_filter", bad}};
    const std::string e = error_of([&] { ParamReader("method 'fgr'", kv).read_bool("mutual_filter", flag); });
    EXPECT_TRUE(contains(e, "method 'fgr': parameter mutual_filter is a flag (0 or 1), got " + std::string(bad))) << e;
  }
  const KeyValues one = {{"anneal", "1.0"}};
  ParamReader r("method 'ikcp_k1'", one);
  r.read_bool("anneal", flag);
  EXPECT_TRUE(flag);
}

TEST(Params, AnUnknownChoiceIsAnErrorListingTheChoices) {
  std::string kernel = "none";
  const KeyValues kv = {{"kernel", "cauchy"}};
  const std::string e = error_of([&] { ParamReader("method 'gicp'", kv).read_choice("kernel", kernel, {"none", "huber", "tukey"}); });
  EXPECT_TRUE(contains(e, "method 'gicp': parameter kernel=cauchy is not one of none, huber, tukey")) << e;
  EXPECT_EQ(kernel, "none");
}

TEST(Params, UnusedKeysAreReportedWithTheKnownOnes) {
  const KeyValues kv = {{"sigma", "1"}, {"sigmaa", "2"}};
  ParamReader r("sensor 'tof'", kv);
  double sigma = 0;
  bool flag = false;
  r.read("sigma", sigma);
  r.read_bool("flag", flag);
  const std::string e = error_of([&] { r.finish(); });
  EXPECT_TRUE(contains(e, "sensor 'tof': unknown parameter 'sigmaa' (known: flag, sigma)")) << e;
}
