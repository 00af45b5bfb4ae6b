#pragma once
// FPFH's histogram bins (fpfh.cpp; a header of its own for the tests): 11 per feature, Open3D's
// formula, and θ's bin found without atan2 where that gives the same bin.
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>

namespace synthreg::reg::detail {

/// Open3D's bin of a feature in [lo, hi]: floor(11 (value − lo) / (hi − lo)), clamped to 0..10; a
/// NaN feature (from NaN normals) goes to bin 0, as the integer conversion gave on x86-64, but
/// without converting NaN to int (undefined behaviour).
inline int bin_of(double value, double lo, double hi) {
  const double b = std::floor(11.0 * (value - lo) / (hi - lo));
  if (!(b >= 0.0)) return 0;
  if (b >= 10.0) return 10;
  return static_cast<int>(b);
}

/// The unit vectors at θ's inner bin edges −π + 2πk/11, k = 1..10 (index k - 1).
struct ThetaEdges {
  std::array<double, 10> cos{}, sin{};
  ThetaEdges() {
    for (int k = 1; k <= 10; ++k) {
      const double edge = -M_PI + 2.0 * M_PI * k / 11.0;
      cos[static_cast<std::size_t>(k - 1)] = std::cos(edge);
      sin[static_cast<std::size_t>(k - 1)] = std::sin(edge);
    }
  }
};
inline const ThetaEdges kThetaEdges;

/// bin_of(atan2(y, x), −π, π) without the atan2 where that is safe. For y > 0, θ ∈ (0, π) and
/// the edges above 0 are k = 6..10, each within π of θ, so θ is past edge k exactly when the
/// cross product cos_k·y − sin_k·x = r·sin(θ − edge_k) is positive; for y < 0 likewise with
/// k = 1..5 below bin 5. A product within 1e-12·(|x| + |y|) of 0 (θ within ~1e-12 of an edge,
/// where the rounding of atan2 and of the bin formula could decide), y = ±0 (atan2 then depends
/// on the zero's sign: θ = ±π), non-finite input and |x| + |y| < 1e-290 (where the tolerance
/// itself would round away) take atan2 and the formula, so the bin is always the formula's.
inline int theta_bin(double y, double x) {
  const double scale = std::abs(x) + std::abs(y);
  const double tolerance = 1e-12 * scale;
  if (y != 0.0 && scale > 1e-290 && tolerance < std::numeric_limits<double>::infinity()) {
    const std::size_t first = y > 0.0 ? 5 : 0;
    int past = 0;
    bool safe = true;
    for (std::size_t e = first; e < first + 5; ++e) {
      const double cross = kThetaEdges.cos[e] * y - kThetaEdges.sin[e] * x;
      safe = safe && std::abs(cross) > tolerance;
      past += cross > 0.0 ? 1 : 0;
    }
    if (safe) return static_cast<int>(first) + past;
  }
  return bin_of(std::atan2(y, x), -M_PI, M_PI);
}

}  // namespace synthreg::reg::detail
