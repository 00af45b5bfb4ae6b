// The ziggurat normal sampler against the independent truth: Φ(x) = erfc(-x/√2)/2. Moments,
// a Kolmogorov-Smirnov statistic, tail frequencies (including the tail method's region beyond
// r), independence of the three draws of an item, the construction of the layers, and purity
// in (seed, view, stream, index).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/normal_sampler.hpp"

namespace synthreg {
namespace {

double phi_cdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }
double two_sided_tail(double a) { return std::erfc(a / std::numbers::sqrt2); }  // 2 (1 - Φ(a))

constexpr std::size_t kItems = 1'000'000;  // 3 x 10^6 draws

/// Every draw of items [0, kItems) of one stream, in item order (3 per item).
const std::vector<double>& draws() {
  static const std::vector<double> all = [] {
    const NormalSampler sampler(20261218, 3, RngStream::kDepthNoise);
    std::vector<double> out;
    out.reserve(3 * kItems);
    for (std::size_t i = 0; i < kItems; ++i)
      for (const double x : sampler.three(i)) out.push_back(x);
    return out;
  }();
  return all;
}

TEST(NormalSampler, LayersCloseAndMatchThePaper) {
  // The bisection's roots against the constants Marsaglia & Tsang (2000) publish.
  EXPECT_NEAR(ziggurat_tail_start(256), 3.6541528853610088, 1e-13);
  EXPECT_NEAR(ziggurat_tail_start(128), 3.442619855899, 1e-11);
  EXPECT_THROW((void)ziggurat_tail_start(1), Error);
  const ZigguratLayers& z = ziggurat_layers();
  EXPECT_NEAR(z.v, 0.00492867323399, 5e-14);  // the paper prints 12 digits, the last one off by 2
  const auto f = [](double x) { return std::exp(-0.5 * x * x); };
  // Every layer has area v; the base layer's is the rectangle up to r plus the exact tail.
  const double tail = std::sqrt(std::numbers::pi / 2.0) * std::erfc(z.r / std::numbers::sqrt2);
  EXPECT_NEAR(z.x[1] * f(z.x[1]) + tail, z.v, 1e-15);
  EXPECT_NEAR(z.x[0] * z.y_high[0], z.v, 1e-15);
  for (std::size_t i = 1; i < ZigguratLayers::kLayers; ++i) {
    EXPECT_NEAR(z.x[i] * (z.y_high[i] - z.y_low[i]), z.v, 1e-13) << "layer " << i;
    EXPECT_LT(z.x[i + 1], z.x[i]) << "layer " << i;
    EXPECT_DOUBLE_EQ(z.y_low[i], f(z.x[i])) << "layer " << i;
  }
  EXPECT_EQ(z.x[ZigguratLayers::kLayers], 0.0);
  EXPECT_EQ(z.y_high[ZigguratLayers::kLayers - 1], 1.0);
}

TEST(NormalSampler, MeanAndVariance) {
  const std::vector<double>& x = draws();
  const auto n = static_cast<double>(x.size());
  double sum = 0, sum2 = 0;
  for (const double v : x) {
    sum += v;
    sum2 += v * v;
  }
  const double mean = sum / n, var = sum2 / n - mean * mean;
  std::printf("[normal_sampler] %zu draws: mean %.5f (se %.5f), variance %.5f (se %.5f)\n", x.size(), mean,
              1 / std::sqrt(n), var, std::sqrt(2 / n));
  EXPECT_LT(std::abs(mean), 4.0 / std::sqrt(n));         // 4 standard errors
  EXPECT_LT(std::abs(var - 1.0), 4.0 * std::sqrt(2 / n));  // se of the variance of a normal: √(2/n)
}

/// sup |F_n - Φ| of the draws in `x` (sorted in place).
double ks_statistic(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const auto n = static_cast<double>(x.size());
  double d = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double cdf = phi_cdf(x[i]);
    d = std::max({d, static_cast<double>(i + 1) / n - cdf, cdf - static_cast<double>(i) / n});
  }
  return d;
}

TEST(NormalSampler, KolmogorovSmirnovAgainstPhi) {
  // The 1 % critical value of D_n for large n: K_0.99 / √n, K_0.99 = 1.6276 (Kolmogorov's
  // distribution). Each of the three draws of an item, and all of them together.
  const std::vector<double>& all = draws();
  for (std::size_t j = 0; j < 3; ++j) {
    std::vector<double> one;
    one.reserve(kItems);
    for (std::size_t i = j; i < all.size(); i += 3) one.push_back(all[i]);
    const double d = ks_statistic(one), critical = 1.6276 / std::sqrt(static_cast<double>(one.size()));
    std::printf("[normal_sampler] draw %zu: KS D = %.6f, 1%% critical %.6f\n", j, d, critical);
    EXPECT_LT(d, critical) << "draw " << j;
  }
  const double d = ks_statistic(all), critical = 1.6276 / std::sqrt(static_cast<double>(all.size()));
  std::printf("[normal_sampler] all %zu draws: KS D = %.6f, 1%% critical %.6f\n", all.size(), d, critical);
  EXPECT_LT(d, critical);
}

TEST(NormalSampler, TailFrequencies) {
  // Beyond 3σ and 4σ, and beyond r (only the tail method reaches there) and 4.5σ: counts against
  // n 2 (1 - Φ(a)) within 4 binomial standard deviations; each side alone within 4 as well.
  const std::vector<double>& x = draws();
  const auto n = static_cast<double>(x.size());
  for (const double a : {3.0, 4.0, ziggurat_layers().r, 4.5}) {
    std::size_t above = 0, below = 0;
    for (const double v : x) {
      above += v > a;
      below += v < -a;
    }
    const double p = two_sided_tail(a), expected = n * p, sd = std::sqrt(n * p * (1 - p));
    const double sd_side = std::sqrt(n * p / 2 * (1 - p / 2));
    std::printf("[normal_sampler] |x| > %.3f: %zu (+%zu, -%zu), expected %.1f +- %.1f\n", a, above + below, above,
                below, expected, sd);
    EXPECT_NEAR(static_cast<double>(above + below), expected, 4 * sd) << "a = " << a;
    EXPECT_NEAR(static_cast<double>(above), expected / 2, 4 * sd_side) << "a = " << a;
    EXPECT_NEAR(static_cast<double>(below), expected / 2, 4 * sd_side) << "a = " << a;
  }
}

TEST(NormalSampler, DrawsOfAnItemAreIndependent) {
  // Correlation of each pair of an item's draws, and of their squares (which a shared layer or
  // sign bit would correlate), within 4 / √n of 0.
  const std::vector<double>& x = draws();
  const auto n = static_cast<double>(kItems);
  for (std::size_t a = 0; a < 3; ++a)
    for (std::size_t b = a + 1; b < 3; ++b) {
      double xy = 0, sq = 0;
      for (std::size_t i = 0; i < kItems; ++i) {
        xy += x[3 * i + a] * x[3 * i + b];
        sq += (x[3 * i + a] * x[3 * i + a] - 1) * (x[3 * i + b] * x[3 * i + b] - 1);
      }
      EXPECT_LT(std::abs(xy / n), 4 / std::sqrt(n)) << a << "," << b;
      EXPECT_LT(std::abs(sq / n / 2), 4 / std::sqrt(n)) << a << "," << b;  // Var(x² - 1) = 2
    }
}

TEST(NormalSampler, PureFunctionOfSeedViewStreamAndIndex) {
  const NormalSampler sampler(7, 2, RngStream::kDepthNoise);
  const NormalSampler same(7, 2, RngStream::kDepthNoise);
  // Items whose draws went through the slow paths (wedge or tail: beyond r, or in the top layer
  // near 0 where no first try is accepted at once) must be reproducible too: evaluated in
  // reverse order on another instance, they give the same values.
  std::vector<std::array<double, 3>> forward(20000);
  for (std::size_t i = 0; i < forward.size(); ++i) forward[i] = sampler.three(i);
  std::size_t tail_items = 0;
  for (std::size_t i = forward.size(); i-- > 0;) {
    EXPECT_EQ(same.three(i), forward[i]) << "item " << i;
    for (const double v : forward[i]) tail_items += std::abs(v) > ziggurat_layers().r;
  }
  EXPECT_GT(tail_items, 0u);
  const std::array<double, 3> a = sampler.three(12345);
  EXPECT_NE(a, NormalSampler(8, 2, RngStream::kDepthNoise).three(12345));
  EXPECT_NE(a, NormalSampler(7, 3, RngStream::kDepthNoise).three(12345));
  EXPECT_NE(a, NormalSampler(7, 2, RngStream::kLateralNoise).three(12345));
  EXPECT_NE(a, sampler.three(12346));
  EXPECT_NE(a[0], a[1]);
  EXPECT_NE(a[1], a[2]);
}

}  // namespace
}  // namespace synthreg
