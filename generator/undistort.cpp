#include "synthreg/generator/undistort.hpp"

#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

UndistortMap make_undistort_map(const PinholeIntrinsics& k) {
  UndistortMap map;
  map.width = k.width;
  map.height = k.height;
  map.source.resize(k.pixel_count());
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const Vec2d xy = k.distortion.distort({(u - k.cx) / k.fx, (v - k.cy) / k.fy});
      map.source[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)] =
          Vec2d(k.fx * xy.x() + k.cx, k.fy * xy.y() + k.cy);
    }
  return map;
}

namespace {

void check_size(const UndistortMap& map, std::size_t values, int channels) {
  if (values != map.source.size() * static_cast<std::size_t>(channels))
    throw Error("undistort: image of " + std::to_string(values) + " values for a " + std::to_string(map.width) + "x" +
                std::to_string(map.height) + "x" + std::to_string(channels) + " map");
}

}  // namespace

std::vector<std::uint8_t> undistort_bilinear(const UndistortMap& map, const std::vector<std::uint8_t>& image, int channels) {
  check_size(map, image.size(), channels);
  const auto c = static_cast<std::size_t>(channels);
  std::vector<std::uint8_t> out(image.size(), 0);
  const auto at = [&](int x, int y, std::size_t ch) -> double {
    if (x < 0 || y < 0 || x >= map.width || y >= map.height) return 0.0;  // OpenCV's BORDER_CONSTANT
    return image[(static_cast<std::size_t>(y) * static_cast<std::size_t>(map.width) + static_cast<std::size_t>(x)) * c + ch];
  };
  for (std::size_t i = 0; i < map.source.size(); ++i) {
    const Vec2d& s = map.source[i];
    // Beyond a pixel of the border every neighbour is outside: 0, as remap gives.
    if (!(s.x() > -1.0 && s.y() > -1.0 && s.x() < map.width && s.y() < map.height)) continue;
    const double fx0 = std::floor(s.x()), fy0 = std::floor(s.y());
    const int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
    const double a = s.x() - fx0, b = s.y() - fy0;
    for (std::size_t ch = 0; ch < c; ++ch) {
      const double value = (1 - b) * ((1 - a) * at(x0, y0, ch) + a * at(x0 + 1, y0, ch)) +
                           b * ((1 - a) * at(x0, y0 + 1, ch) + a * at(x0 + 1, y0 + 1, ch));
      out[i * c + ch] = static_cast<std::uint8_t>(std::min(255.0, std::floor(value + 0.5)));
    }
  }
  return out;
}

std::vector<std::uint16_t> undistort_nearest(const UndistortMap& map, const std::vector<std::uint16_t>& image) {
  check_size(map, image.size(), 1);
  std::vector<std::uint16_t> out(image.size(), 0);
  for (std::size_t i = 0; i < map.source.size(); ++i) {
    const Vec2d& s = map.source[i];
    const double x = std::floor(s.x() + 0.5), y = std::floor(s.y() + 0.5);
    if (!(x >= 0 && y >= 0 && x < map.width && y < map.height)) continue;  // also NaN
    out[i] = image[static_cast<std::size_t>(y) * static_cast<std::size_t>(map.width) + static_cast<std::size_t>(x)];
  }
  return out;
}

}  // namespace synthreg
