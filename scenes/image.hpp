#pragma once
// 8-bit sRGB images for procedural textures, and their PNG encoding.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "math.hpp"

namespace author {

/// An sRGB colour from 0xRRGGBB, components in [0, 1].
constexpr Vec3 hex(std::uint32_t rgb) {
  return {static_cast<double>((rgb >> 16) & 0xFFu) / 255.0, static_cast<double>((rgb >> 8) & 0xFFu) / 255.0,
          static_cast<double>(rgb & 0xFFu) / 255.0};
}

/// sRGB-encoded component to linear (IEC 61966-2-1), for baseColorFactor and COLOR_0,
/// which glTF defines as linear.
double srgb_to_linear(double c);
Vec3 srgb_to_linear(const Vec3& c);

/// RGB, 3 bytes per texel, row 0 at the top (glTF v = 0).
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;

  Image(int w, int h);
  /// Stores an sRGB colour, clamped to [0, 1] and rounded to 8 bits.
  void set(int x, int y, const Vec3& srgb);
  [[nodiscard]] Vec3 get(int x, int y) const;
};

/// Fills an image from f(u, v) -> sRGB, evaluated at texel centres: u = (x + 0.5) / width,
/// v = (y + 0.5) / height.
template <class F>
Image make_image(int width, int height, F&& f) {
  Image image(width, height);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      image.set(x, y, f((x + 0.5) / width, (y + 0.5) / height));
    }
  }
  return image;
}

/// Writes a PNG. The encoder (stb_image_write) is a pure function of the pixels, so the
/// bytes are the same on every run. Returns false on an I/O error.
bool write_png(const Image& image, const std::filesystem::path& path);

}  // namespace author
