#include "synthreg/poisson.hpp"

#include <cmath>

namespace synthreg {

double poisson(const KeyedRng& rng, std::uint64_t index, std::uint32_t first_k, double mean) {
  if (!(mean > 0.0) || !std::isfinite(mean)) return 0.0;
  std::uint32_t k = first_k;
  if (mean < 10.0) {
    // The count of uniforms whose running product stays above e^-mean.
    const double limit = std::exp(-mean);
    double product = rng.uniform(index, k++);
    double count = 0.0;
    while (product > limit) {
      product *= rng.uniform(index, k++);
      count += 1.0;
    }
    return count;
  }
  // PTRS, Hörmann 1993, with his constants.
  const double slam = std::sqrt(mean), loglam = std::log(mean);
  const double b = 0.931 + 2.53 * slam, a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4), vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double u = rng.uniform(index, k++) - 0.5, v = rng.uniform(index, k++);
    const double us = 0.5 - std::abs(u);
    const double count = std::floor((2.0 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= vr) return count;
    if (count < 0.0 || (us < 0.013 && v > us)) continue;
    if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <= -mean + count * loglam - std::lgamma(count + 1.0))
      return count;
  }
}

}  // namespace synthreg
