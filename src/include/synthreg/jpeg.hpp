#pragma once
// A JPEG round trip in memory (stb_image_write's baseline encoder, stb_image's decoder): what a
// camera that records its colour stream as JPEG leaves of an 8-bit image.
#include <cstdint>
#include <vector>

namespace synthreg {

/// `rgb` (3 interleaved 8-bit channels, w x h) encoded at `quality` (1..100) and decoded again.
/// Throws synthreg::Error for a bad size or quality.
[[nodiscard]] std::vector<std::uint8_t> jpeg_round_trip(const std::vector<std::uint8_t>& rgb, int w, int h, int quality);

}  // namespace synthreg
