#pragma once
// Standard normal draws by the ziggurat method (Marsaglia & Tsang 2000, "The Ziggurat Method for
// Generating Random Variables", J. Stat. Softw. 5(8)) with 256 layers, fed by a keyed Philox
// stream (rng.hpp), so that every draw is a pure function of (seed, view, stream, index).
//
// The density f(x) = exp(-x²/2) on x >= 0 is covered by 256 layers of equal area v: a base layer
// (the rectangle [0, r] x [0, f(r)] plus the tail beyond r) and 255 rectangles stacked on it. A
// draw picks a layer and a point x uniform in its width; x is accepted at once when the whole
// column under it lies inside the curve (98.5 % of draws: one multiply and one compare).
// Otherwise the exact rejection steps of the paper follow: the wedge test y < f(x) for the upper
// layers, Marsaglia's (1964) tail method beyond r for the base layer.
#include <array>
#include <cstddef>
#include <cstdint>

#include "synthreg/rng.hpp"

namespace synthreg {

/// The layers of a ziggurat for f(x) = exp(-x²/2), computed from the closing condition (no
/// tabulated constants): r is the root of "layer n-1 ends exactly at f(0) = 1", found by
/// bisection, and x[i+1] = f⁻¹(f(x[i]) + v / x[i]) (Marsaglia & Tsang 2000, section 2).
struct ZigguratLayers {
  static constexpr int kLayers = 256;
  double r = 0.0;  ///< where the tail starts (the base rectangle's right edge)
  double v = 0.0;  ///< area of each layer: r f(r) + ∫_r^∞ f
  /// Right edges: layer i is the rectangle [0, x[i]] x [y_low[i], y_high[i]]. x[0] = v / f(r) is
  /// the base layer's width with its tail folded in as area, x[1] = r, x[kLayers] = 0.
  std::array<double, kLayers + 1> x{};
  std::array<double, kLayers> y_low{};   ///< 0 for the base layer, f(x[i]) above it
  std::array<double, kLayers> y_high{};  ///< f(x[i + 1]); 1 for the top layer
  std::array<double, kLayers> scale{};   ///< x[i] / 2^32: 32 uniform bits u give x = (u + 1/2) scale[i]
};

/// Root r of the closing condition for a ziggurat of `layers` layers (Marsaglia & Tsang 2000
/// publish r = 3.442619855899 for 128 and 3.6541528853610088 for 256). `layers` >= 2.
[[nodiscard]] double ziggurat_tail_start(int layers);

/// The 256-layer tables, built on first use (thread-safe) and never changed.
[[nodiscard]] const ZigguratLayers& ziggurat_layers();

/// Independent standard normals of item `index` of a keyed stream, three at a time: the three
/// first tries come from Philox block 0 of the item (three 32-bit uniforms, and 8 layer bits and
/// a sign bit for each from the fourth word); each rejection (≈ 1.5 % of draws) consumes the
/// item's next block, 1, 2, …, in the order of the three draws. Every value is therefore a pure
/// function of (seed, view, stream, index), whatever the thread or the order of the calls.
/// @note x is resolved to 2^-32 of its layer's width (< 1e-9 σ); the tail's two uniforms have
///       53 bits each, which caps the largest possible value at ≈ 12.3 σ (P(|X| > 12) ≈ 4e-33).
class NormalSampler {
 public:
  NormalSampler(std::uint64_t seed, std::uint32_t view, RngStream stream)
      : rng_(seed, view, stream), layers_(ziggurat_layers()) {}

  [[nodiscard]] std::array<double, 3> three(std::uint64_t index) const {
    const std::array<std::uint32_t, 4> w = rng_.bits(index, 0);
    std::uint32_t block = 1;  // the next block a rejection takes
    std::array<double, 3> out{};
    for (int j = 0; j < 3; ++j) {
      const std::uint32_t layer = (w[3] >> (8 * j)) & 0xFFu;
      const bool negative = ((w[3] >> (24 + j)) & 1u) != 0;
      const double x = (static_cast<double>(w[static_cast<std::size_t>(j)]) + 0.5) * layers_.scale[layer];
      out[static_cast<std::size_t>(j)] =
          x < layers_.x[layer + 1] ? (negative ? -x : x) : rejected(index, block, layer, x, negative);
    }
    return out;
  }

 private:
  /// The slow path of one draw whose first try (layer, x, sign) was not accepted at once.
  [[nodiscard]] double rejected(std::uint64_t index, std::uint32_t& block, std::uint32_t layer, double x,
                                bool negative) const;

  KeyedRng rng_;
  const ZigguratLayers& layers_;
};

}  // namespace synthreg
