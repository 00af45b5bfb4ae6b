#include "synthreg/color.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace synthreg {

float srgb_to_linear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float c) {
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

std::uint8_t linear_to_srgb8(float c) {
  if (!(c > 0.f)) return 0;  // also maps NaN to 0
  if (c >= 1.f) return 255;
  return static_cast<std::uint8_t>(std::lround(linear_to_srgb(c) * 255.f));
}

namespace {
// Built once at start-up rather than as a function-local static: no guard check on the
// per-texel path.
const std::array<float, 256> kSrgb8ToLinear = [] {
  std::array<float, 256> t{};
  for (std::size_t i = 0; i < 256; ++i) t[i] = srgb_to_linear(static_cast<float>(i) / 255.f);
  return t;
}();
}  // namespace

float srgb8_to_linear(std::uint8_t c) { return kSrgb8ToLinear[c]; }

}  // namespace synthreg
