#include "image.hpp"

#include <algorithm>
#include <cmath>

#include <stb_image_write.h>

namespace author {

double srgb_to_linear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

Vec3 srgb_to_linear(const Vec3& c) { return {srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z)}; }

Image::Image(int w, int h) : width(w), height(h), rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3u) {}

void Image::set(int x, int y, const Vec3& srgb) {
  const auto byte = [](double c) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
  };
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3u;
  rgb[i] = byte(srgb.x);
  rgb[i + 1] = byte(srgb.y);
  rgb[i + 2] = byte(srgb.z);
}

Vec3 Image::get(int x, int y) const {
  const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3u;
  return {rgb[i] / 255.0, rgb[i + 1] / 255.0, rgb[i + 2] / 255.0};
}

bool write_png(const Image& image, const std::filesystem::path& path) {
  // Maximum zlib effort of stb's encoder: smaller files, still deterministic.
  stbi_write_png_compression_level = 9;
  return stbi_write_png(path.c_str(), image.width, image.height, 3, image.rgb.data(), image.width * 3) != 0;
}

}  // namespace author
