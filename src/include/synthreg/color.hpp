#pragma once
// sRGB transfer functions (IEC 61966-2-1). Shading is computed on linear values; images and
// PLY colours are 8-bit sRGB.
#include <cstdint>

namespace synthreg {

[[nodiscard]] float srgb_to_linear(float c);
[[nodiscard]] float linear_to_srgb(float c);
/// Linear [0, 1] to 8-bit sRGB, rounded to nearest, clamped.
[[nodiscard]] std::uint8_t linear_to_srgb8(float c);
/// 8-bit sRGB to linear, exact table lookup.
[[nodiscard]] float srgb8_to_linear(std::uint8_t c);

}  // namespace synthreg
