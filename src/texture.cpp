#include "synthreg/texture.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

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

// std::floor, inline: without SSE4.1 (the x86-64 baseline we build for) std::floor is a libm
// call, and this sits on the per-pixel path of every textured surface. Same value for every
// input (NaN and |c| ≥ 2^62 go to std::floor; −0.0 gives +0.0, which no caller can tell apart).
double floor_of(double c) {
  if (!(std::abs(c) < 4.6e18)) return std::floor(c);
  const auto i = static_cast<double>(static_cast<std::int64_t>(c));
  return i > c ? i - 1.0 : i;
}

// Keeps huge coordinates representable as integers without changing the sampled value.
// (c / 2 and 0.5·c are the same double.)
double reduce_coordinate(double c, Wrap mode) {
  if (mode == Wrap::kClampToEdge) return std::clamp(c, -1.0, 2.0);
  if (mode == Wrap::kMirroredRepeat) return c - 2.0 * floor_of(0.5 * c);
  return c - floor_of(c);
}

// The sRGB decode table, local to this file so the texel fetch inlines. Built from the
// stateless srgb_to_linear (the values of color.cpp's srgb8_to_linear table), never from that
// table: the two files' start-up order is the linker's, and reading color.cpp's table before it
// is built gave every texture black in some binaries.
const std::array<float, 256> kDecode = [] {
  std::array<float, 256> table{};
  for (int c = 0; c < 256; ++c) table[static_cast<std::size_t>(c)] = srgb_to_linear(static_cast<float>(c) / 255.f);
  return table;
}();

// sRGB-encoded colour (base colour) or linear data (metallic-roughness): glTF 2.0 §3.9.2.
template <bool kSrgb>
Vec4f texel(const Texture& t, int x, int y) {
  const std::uint8_t* p = &t.rgba[(static_cast<std::size_t>(y) * static_cast<std::size_t>(t.width) + static_cast<std::size_t>(x)) * 4];
  if constexpr (kSrgb) return {kDecode[p[0]], kDecode[p[1]], kDecode[p[2]], static_cast<float>(p[3]) / 255.f};
  else return Vec4f(p[0], p[1], p[2], p[3]) / 255.f;
}

template <bool kSrgb>
Vec4f sample(const Texture& t, const Eigen::Vector2f& uv) {
  const double x = reduce_coordinate(uv.x(), t.wrap_s) * t.width - 0.5;
  const double y = reduce_coordinate(uv.y(), t.wrap_t) * t.height - 0.5;
  if (t.nearest) {
    const auto xi = static_cast<int>(floor_of(x + 0.5));
    const auto yi = static_cast<int>(floor_of(y + 0.5));
    return texel<kSrgb>(t, wrap_index(xi, t.width, t.wrap_s), wrap_index(yi, t.height, t.wrap_t));
  }
  const double x0 = floor_of(x), y0 = floor_of(y);
  const auto fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const auto xi = static_cast<int>(x0), yi = static_cast<int>(y0);
  const int xa = wrap_index(xi, t.width, t.wrap_s), xb = wrap_index(xi + 1, t.width, t.wrap_s);
  const int ya = wrap_index(yi, t.height, t.wrap_t), yb = wrap_index(yi + 1, t.height, t.wrap_t);
  const Vec4f top = (1.f - fx) * texel<kSrgb>(t, xa, ya) + fx * texel<kSrgb>(t, xb, ya);
  const Vec4f bottom = (1.f - fx) * texel<kSrgb>(t, xa, yb) + fx * texel<kSrgb>(t, xb, yb);
  return (1.f - fy) * top + fy * bottom;
}

}  // namespace

Vec4f sample_texture(const Texture& t, const Eigen::Vector2f& uv) { return sample<true>(t, uv); }

Vec4f sample_texture_linear(const Texture& t, const Eigen::Vector2f& uv) { return sample<false>(t, uv); }

}  // namespace synthreg
