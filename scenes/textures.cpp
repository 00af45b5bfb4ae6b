#include "textures.hpp"

#include <algorithm>
#include <cmath>

#include "random.hpp"

namespace author {

double wrap01(double u) { return u - std::floor(u); }

double line_mask(double x, double period, double w, double aa) {
  const double d = std::fabs(x - period * std::round(x / period));
  return std::clamp((w + 0.5 * aa - d) / aa, 0.0, 1.0);
}

Vec3 wood_colour(std::uint64_t seed, double along, double across, int rings, const Vec3& light,
                 const Vec3& dark) {
  // Growth rings: a sine across the board, its phase bent by low-frequency noise.
  const double bend = tiled_fbm(seed, along * 2.0, across * 3.0, 2, 3, 3) - 0.5;
  const double w = across * rings + 1.4 * bend;
  const double ring = std::pow(0.5 + 0.5 * std::sin(2.0 * kPi * w), 3.0);
  // Fibres: noise stretched along the grain.
  const double fibre = tiled_fbm(seed + 101, along * 4.0, across * 64.0, 4, 64, 3);
  const double t = std::clamp(0.5 * ring + 0.6 * (fibre - 0.5) + 0.25, 0.0, 1.0);
  return lerp(light, dark, t);
}

Image wood_planks(std::uint64_t seed, int size, int rows, const Vec3& light, const Vec3& dark) {
  const double texel = 1.0 / size;
  return make_image(size, size, [&](double u, double v) {
    const double row_f = v * rows;
    const auto row = static_cast<std::int64_t>(std::floor(row_f));
    const double across = row_f - static_cast<double>(row);
    const int boards = 2 + static_cast<int>(hash64(seed, row, 1) % 2u);
    const double shift = to_unit(hash64(seed, row, 2));
    const double s = wrap01(u - shift) * boards;
    const auto board = static_cast<std::int64_t>(std::floor(s));
    const double along = s - static_cast<double>(board);
    const std::uint64_t id = hash64(seed, row, board, 3);
    const double tint = 0.82 + 0.3 * to_unit(id);
    const double warmth = 0.06 * (to_unit(mix64(id)) - 0.5);
    Vec3 c = wood_colour(id, along, across, 3, light, dark) * tint;
    c = {c.x * (1.0 + warmth), c.y, c.z * (1.0 - warmth)};
    // Gaps: about one texel wide between rows, and at the board joints.
    const double gap_across = std::min(across, 1.0 - across) * (1.0 / rows) / texel;
    const double gap_along = std::min(along, 1.0 - along) * (1.0 / boards) / texel;
    const double gap = std::min(gap_across, gap_along);
    if (gap < 1.0) {
      c = c * (0.35 + 0.4 * gap);
    }
    return c;
  });
}

Image wood_grain(std::uint64_t seed, int width, int height, int rings, const Vec3& light, const Vec3& dark) {
  return make_image(width, height, [&](double u, double v) { return wood_colour(seed, u, v, rings, light, dark); });
}

Image fabric(std::uint64_t seed, int size, int threads, const Vec3& warp, const Vec3& weft) {
  return make_image(size, size, [&](double u, double v) {
    const double x = u * threads, y = v * threads;
    const auto i = static_cast<long>(std::floor(x)), j = static_cast<long>(std::floor(y));
    // 2/2 twill: the warp thread is on top in two of every four cells, shifting by one per row.
    const bool warp_on_top = ((i + j) % 4 + 4) % 4 < 2;
    const double across = warp_on_top ? x - static_cast<double>(i) : y - static_cast<double>(j);
    const double shade = 0.72 + 0.28 * std::sin(kPi * across);
    const double slub = tiled_fbm(seed, u * 8.0, v * 8.0, 8, 8, 4);
    return (warp_on_top ? warp : weft) * (shade * (0.85 + 0.3 * slub));
  });
}

Image checker(int size, int cells, const Vec3& a, const Vec3& b) {
  return make_image(size, size, [&](double u, double v) {
    const auto i = static_cast<long>(std::floor(u * cells)), j = static_cast<long>(std::floor(v * cells));
    return (i + j) % 2 == 0 ? a : b;
  });
}

Image mottled(std::uint64_t seed, int size, int cells, const Vec3& base, double amplitude) {
  return make_image(size, size, [&](double u, double v) {
    const double n = tiled_fbm(seed, u * cells, v * cells, cells, cells, 5) - 0.5;
    const double grain = tiled_noise(seed + 7, u * size * 0.5, v * size * 0.5, size / 2, size / 2) - 0.5;
    const double k = 1.0 + amplitude * (2.0 * n + 0.5 * grain);
    return base * k;
  });
}

Image beach_ball(int width, int height) {
  constexpr std::uint32_t kGores[6] = {0xD7263D, 0xF4F1E8, 0x1B6CB5, 0xF5C400, 0x2E9E4F, 0xF4F1E8};
  return make_image(width, height, [&](double u, double v) {
    if (v < 0.07 || v > 0.93) {
      return hex(0xF4F1E8);
    }
    const auto gore = static_cast<std::size_t>(std::floor(wrap01(u) * 6.0)) % 6u;
    // A thin dark seam between gores.
    const double seam = line_mask(u * 6.0, 1.0, 0.012 / std::max(std::sin(kPi * v), 0.1), 0.02);
    return hex(kGores[gore]) * (1.0 - 0.5 * seam);
  });
}

}  // namespace author
