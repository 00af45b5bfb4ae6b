#include "synthreg/texture.hpp"

#include <algorithm>
#include <cmath>

#include "synthreg/color.hpp"

namespace synthreg {

namespace {

// `i` is within one texel of [0, n) (coordinates are reduced first), so wrapping is a compare,
// not a division: this sits on the per-pixel path of every textured surface.
int wrap_index(int i, int n, Wrap mode) {
  if (i >= 0 && i < n) return i;
  switch (mode) {
    case Wrap::kClampToEdge:
      return i < 0 ? 0 : n - 1;
    case Wrap::kMirroredRepeat:
      // Reduced coordinates lie in [0, 2n): [n, 2n) mirrors back; -1 mirrors to 0 and 2n to 0.
      if (i < 0) return std::min(-i - 1, n - 1);
      if (i < 2 * n) return 2 * n - 1 - i;
      return 0;
    case Wrap::kRepeat:
    default:
      return i < 0 ? i + n : i - n;
  }
}

// Keeps huge coordinates representable as integers without changing the sampled value.
double reduce_coordinate(double c, Wrap mode) {
  if (mode == Wrap::kClampToEdge) return std::clamp(c, -1.0, 2.0);
  const double period = mode == Wrap::kMirroredRepeat ? 2.0 : 1.0;
  return c - period * std::floor(c / period);
}

Vec4f texel(const Texture& t, int x, int y) {
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(t.width) + static_cast<std::size_t>(x)) * 4;
  return {srgb8_to_linear(t.rgba[i]), srgb8_to_linear(t.rgba[i + 1]), srgb8_to_linear(t.rgba[i + 2]),
          static_cast<float>(t.rgba[i + 3]) / 255.f};
}

}  // namespace

Vec4f sample_texture(const Texture& t, const Eigen::Vector2f& uv) {
  const double x = reduce_coordinate(uv.x(), t.wrap_s) * t.width - 0.5;
  const double y = reduce_coordinate(uv.y(), t.wrap_t) * t.height - 0.5;
  if (t.nearest) {
    const auto xi = static_cast<int>(std::floor(x + 0.5));
    const auto yi = static_cast<int>(std::floor(y + 0.5));
    return texel(t, wrap_index(xi, t.width, t.wrap_s), wrap_index(yi, t.height, t.wrap_t));
  }
  const double x0 = std::floor(x), y0 = std::floor(y);
  const auto fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const auto xi = static_cast<int>(x0), yi = static_cast<int>(y0);
  const int xa = wrap_index(xi, t.width, t.wrap_s), xb = wrap_index(xi + 1, t.width, t.wrap_s);
  const int ya = wrap_index(yi, t.height, t.wrap_t), yb = wrap_index(yi + 1, t.height, t.wrap_t);
  const Vec4f top = (1.f - fx) * texel(t, xa, ya) + fx * texel(t, xb, ya);
  const Vec4f bottom = (1.f - fx) * texel(t, xa, yb) + fx * texel(t, xb, yb);
  return (1.f - fy) * top + fy * bottom;
}

}  // namespace synthreg
