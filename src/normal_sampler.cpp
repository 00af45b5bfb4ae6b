// Ziggurat tables and the rejection steps (Marsaglia & Tsang 2000; tail: Marsaglia 1964).
#include "synthreg/normal_sampler.hpp"

#include <cmath>
#include <numbers>

#include "synthreg/error.hpp"

namespace synthreg {

namespace {

double density(double x) { return std::exp(-0.5 * x * x); }  // f, unnormalised: f(0) = 1

double inverse_density(double y) { return std::sqrt(-2.0 * std::log(y)); }  // f⁻¹ on (0, 1]

/// Area of the base layer for a tail starting at r: the rectangle [0, r] x [0, f(r)] plus
/// ∫_r^∞ f = √(π/2) erfc(r/√2).
double layer_area(double r) {
  return r * density(r) + std::sqrt(std::numbers::pi / 2.0) * std::erfc(r / std::numbers::sqrt2);
}

/// Stacks `layers` - 1 layers of area v(r) on the base and returns how far the last one's top,
/// f(x) + v/x, overshoots f(0) = 1: > 0 if the stack runs out of room early (r too small), < 0 if
/// it ends below the top of the curve (r too large). Decreasing in r.
double closing_gap(double r, int layers) {
  const double v = layer_area(r);
  double x = r;
  for (int i = 1; i < layers - 1; ++i) {
    const double top = density(x) + v / x;
    if (top >= 1.0) return 1.0;
    x = inverse_density(top);
  }
  return density(x) + v / x - 1.0;
}

/// 53 uniform bits from (hi, lo) on the open interval (0, 1), so log() is finite.
double open_unit(std::uint32_t hi, std::uint32_t lo) {
  const std::uint64_t bits = (std::uint64_t{hi} << 21) | (lo >> 11);
  return (static_cast<double>(bits) + 0.5) * 0x1p-53;
}

ZigguratLayers make_layers() {
  constexpr std::size_t n = ZigguratLayers::kLayers;
  ZigguratLayers z;
  z.r = ziggurat_tail_start(ZigguratLayers::kLayers);
  z.v = layer_area(z.r);
  z.x[0] = z.v / density(z.r);
  z.x[1] = z.r;
  for (std::size_t i = 1; i + 1 < n; ++i) z.x[i + 1] = inverse_density(density(z.x[i]) + z.v / z.x[i]);
  z.x[n] = 0.0;  // the closing condition, exact by definition of r (its residual is ~1e-16)
  for (std::size_t i = 0; i < n; ++i) {
    z.y_low[i] = i == 0 ? 0.0 : density(z.x[i]);
    z.y_high[i] = i + 1 == n ? 1.0 : density(z.x[i + 1]);
    z.scale[i] = z.x[i] * 0x1p-32;
  }
  return z;
}

}  // namespace

double ziggurat_tail_start(int layers) {
  if (layers < 2) throw Error("ziggurat_tail_start: need at least 2 layers, got " + std::to_string(layers));
  // closing_gap(1) > 0 (the base layer alone has area > 1) and closing_gap(20) < 0 for every
  // layer count that fits in memory; bisect until the bracket stops shrinking.
  double lo = 1.0, hi = 20.0;
  for (;;) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) return hi;
    (closing_gap(mid, layers) > 0.0 ? lo : hi) = mid;
  }
}

const ZigguratLayers& ziggurat_layers() {
  static const ZigguratLayers layers = make_layers();
  return layers;
}

double NormalSampler::rejected(std::uint64_t index, std::uint32_t& block, std::uint32_t layer, double x,
                               bool negative) const {
  for (;;) {
    const std::array<std::uint32_t, 4> w = rng_.bits(index, block++);
    if (layer == 0) {
      // Beyond r (Marsaglia 1964): t = -ln(U1)/r, accepted if -2 ln(U2) > t², gives r + t with the
      // normal tail's density; a rejected pair is retried from the next block, still in the tail.
      const double t = -std::log(open_unit(w[0], w[1])) / layers_.r;
      const double e = -std::log(open_unit(w[2], w[3]));
      if (2.0 * e > t * t) return negative ? -(layers_.r + t) : layers_.r + t;
      continue;
    }
    // The wedge: (x, y) uniform in the layer's rectangle, accepted if under the curve.
    const double y = layers_.y_low[layer] + open_unit(w[0], w[1]) * (layers_.y_high[layer] - layers_.y_low[layer]);
    if (y < density(x)) return negative ? -x : x;
    // Rejected: a new first try from the rest of this block, as in the fast path.
    layer = w[3] & 0xFFu;
    negative = ((w[3] >> 8) & 1u) != 0;
    x = (static_cast<double>(w[2]) + 0.5) * layers_.scale[layer];
    if (x < layers_.x[layer + 1]) return negative ? -x : x;
  }
}

}  // namespace synthreg
