#include "room_textures.hpp"

#include <algorithm>
#include <cmath>

#include "random.hpp"
#include "textures.hpp"

namespace author::room_textures {
namespace {

constexpr std::uint64_t kSeed = 0x524F4F4D0001ull;  // "ROOM" 1, as in room.cpp

}  // namespace

/// Sage and cream stripes with small five-petal flowers; one tile is 0.6 m.
Image wallpaper_floral(int size) {
  return make_image(size, size, [](double u, double v) {
    const bool sage = u < 0.5;
    Vec3 c = sage ? hex(0x9DB39A) : hex(0xEDE4CF);
    // Gold pinstripes at the stripe edges.
    const double pin = std::max(line_mask(u, 0.5, 0.006, 0.008), 0.0);
    c = lerp(c, hex(0xC9A45C), pin);
    // Two flowers per stripe and tile, offset by a quarter tile between stripes.
    const double cx = sage ? 0.25 : 0.75, cy = sage ? 0.0 : 0.25;
    double dx = u - cx, dy = v - cy;
    dy -= 0.5 * std::round(2.0 * dy);
    const double r = std::hypot(dx, dy), theta = std::atan2(dy, dx);
    const double petal = 0.085 * (0.55 + 0.45 * std::fabs(std::cos(2.5 * theta)));
    if (r < 0.025) {
      c = hex(0xE8C547);
    } else if (r < petal) {
      c = sage ? hex(0xF3EBDD) : hex(0xC77D8A);
    }
    // Leaves: two small ellipses below each flower.
    for (const double side : {-1.0, 1.0}) {
      const double lx = (dx - side * 0.07) / 0.045, ly = (dy - 0.09) / 0.02;
      if (lx * lx + ly * ly < 1.0) {
        c = hex(0x5E7F55);
      }
    }
    const double paper = fbm(kSeed + 11, u * 64.0, v * 64.0, 2);
    return c * (0.94 + 0.1 * paper);
  });
}

/// Blue-grey ground with a light diagonal trellis and ochre dots at the crossings; 0.5 m.
Image wallpaper_lattice(int size) {
  return make_image(size, size, [](double u, double v) {
    Vec3 c = hex(0x6F8AA6);
    const double a = line_mask(2.0 * (u + v), 1.0, 0.03, 0.04);
    const double b = line_mask(2.0 * (u - v), 1.0, 0.03, 0.04);
    c = lerp(c, hex(0xD8DEE6), std::max(a, b));
    // Crossings sit where 2(u+v) and 2(u-v) are both integers: u, v in {0, 0.5} + 0.25 shifts.
    for (const double ox : {0.0, 0.5, 1.0}) {
      for (const double oy : {0.0, 0.5, 1.0}) {
        for (const double s : {0.0, 0.25}) {
          if (std::hypot(u - ox - s, v - oy - s) < 0.04) {
            c = hex(0xD9A441);
          }
        }
      }
    }
    return c * (0.95 + 0.08 * fbm(kSeed + 12, u * 48.0, v * 48.0, 2));
  });
}

/// A Persian-style rug, 2.4 x 1.7 m: fringe, patterned border, red field with a blue
/// diamond lattice and a central medallion.
Image rug(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    const double x = (u - 0.5) * 2.4, y = (v - 0.5) * 1.7;
    const double edge = std::min(1.2 - std::fabs(x), 0.85 - std::fabs(y));
    Vec3 c;
    if (edge < 0.03) {
      c = hex(0xE9DFC8);  // fringe
      c = c * (0.8 + 0.2 * line_mask(x * 60.0, 1.0, 0.3, 0.3));
    } else if (edge < 0.05) {
      c = hex(0x1E2A4A);
    } else if (edge < 0.16) {
      // Border: gold diamonds on navy.
      const double along = std::fabs(x) > 1.2 - 0.16 - 1e-9 && std::fabs(y) < 0.85 - 0.16 ? y : x;
      const double phase = along / 0.11 - std::floor(along / 0.11) - 0.5;
      const double dist = std::fabs(phase) * 0.11 + std::fabs(edge - 0.105);
      c = dist < 0.04 ? hex(0xD8A93B) : hex(0x1E2A4A);
      if (dist < 0.018) {
        c = hex(0xA8322D);
      }
    } else if (edge < 0.18) {
      c = hex(0xE9DFC8);
    } else {
      // Field: madder red with a diamond lattice; medallion in the middle.
      const double m = std::fabs(x) / 0.72 + std::fabs(y) / 0.46;
      if (m < 1.0) {
        const double ring = m * 7.0 - std::floor(m * 7.0);
        const int band = static_cast<int>(std::floor(m * 7.0));
        constexpr std::uint32_t kBands[7] = {0xE9DFC8, 0xD8A93B, 0x1E2A4A, 0x2F6F8F, 0x1E2A4A, 0xD8A93B, 0x1E2A4A};
        c = hex(kBands[band]);
        if (ring < 0.12) {
          c = hex(0xA8322D);
        }
      } else {
        c = hex(0xA8322D);
        const double p = line_mask((x + y) / 0.16, 1.0, 0.06, 0.08);
        const double q = line_mask((x - y) / 0.16, 1.0, 0.06, 0.08);
        c = lerp(c, hex(0x2F4F7F), std::max(p, q));
        const double cellx = x / 0.16 - std::floor(x / 0.16) - 0.5, celly = y / 0.16 - std::floor(y / 0.16) - 0.5;
        if (std::fabs(cellx) + std::fabs(celly) < 0.12) {
          c = hex(0xE9DFC8);
        }
      }
    }
    // Pile and wear.
    const double pile = fbm(kSeed + 13, u * 160.0, v * 120.0, 2);
    const double wear = fbm(kSeed + 14, u * 6.0, v * 4.0, 3);
    return c * (0.82 + 0.22 * pile) * (0.9 + 0.15 * wear);
  });
}

/// Mondrian-like composition of black lines and primary-colour cells.
Image painting_blocks(int size) {
  constexpr double kVertical[] = {0.0, 0.22, 0.61, 0.86, 1.0};
  constexpr double kHorizontal[] = {0.0, 0.3, 0.55, 0.8, 1.0};
  constexpr std::uint32_t kCells[4][4] = {{0xF2EFE6, 0xD62718, 0xF2EFE6, 0xF2EFE6},
                                          {0xF2EFE6, 0xF2EFE6, 0xF2EFE6, 0x1C3F94},
                                          {0xF6C90E, 0xF2EFE6, 0x1C3F94, 0xF2EFE6},
                                          {0xF2EFE6, 0xF2EFE6, 0xD62718, 0xF6C90E}};
  return make_image(size, size, [&](double u, double v) {
    int i = 0, j = 0;
    while (i < 3 && u > kVertical[i + 1]) {
      ++i;
    }
    while (j < 3 && v > kHorizontal[j + 1]) {
      ++j;
    }
    double line = 0.0;
    for (const double x : kVertical) {
      line = std::max(line, line_mask(u - x, 10.0, 0.014, 0.006));
    }
    for (const double y : kHorizontal) {
      line = std::max(line, line_mask(v - y, 10.0, 0.014, 0.006));
    }
    const Vec3 c = lerp(hex(kCells[j][i]), hex(0x151515), line);
    return c * (0.93 + 0.1 * fbm(kSeed + 15, u * 90.0, v * 90.0, 2));
  });
}

/// Sunset landscape: graded sky, sun, two mountain ranges, a lake and a meadow.
Image painting_landscape(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    const Vec3 sky = lerp(hex(0x3B5BA5), hex(0xF2A65A), std::pow(v / 0.55, 1.6));
    Vec3 c = sky;
    if (std::hypot((u - 0.7) * 1.5, v - 0.42) < 0.07) {
      c = hex(0xFFE9A8);
    }
    const double far = 0.38 + 0.12 * fbm(kSeed + 16, u * 4.0, 0.5, 4);
    const double near = 0.5 + 0.08 * fbm(kSeed + 17, u * 6.0, 3.5, 4);
    if (v > far) {
      c = lerp(hex(0x6A5D8C), hex(0x4B4470), std::min((v - far) * 4.0, 1.0));
    }
    if (v > near) {
      c = hex(0x3E5F3A) * (0.8 + 0.4 * fbm(kSeed + 18, u * 30.0, v * 30.0, 3));
    }
    if (v > 0.7 && v < 0.8 + 0.05 * std::sin(u * 9.0)) {
      c = lerp(hex(0x4C7DB8), hex(0xF2C08A), 0.3 * fbm(kSeed + 19, u * 40.0, v * 8.0, 2));
    }
    // Brush texture.
    return c * (0.92 + 0.14 * fbm(kSeed + 20, u * 120.0, v * 40.0, 2));
  });
}

/// Op-art poster: offset concentric rings in two colours over a title block of bars.
Image poster_rings(int width, int height) {
  return make_image(width, height, [&](double u, double v) {
    const double aspect = static_cast<double>(height) / width;
    const double y = v * aspect;
    if (v > 0.8) {
      // "Text": bars of hashed widths.
      const double row = std::floor((v - 0.8) / 0.05);
      const double word = std::floor(u * 9.0);
      const bool ink = std::fmod(row, 2.0) == 0.0 && u > 0.08 && u < 0.92 &&
                       to_unit(hash64(kSeed + 21, static_cast<std::int64_t>(row), static_cast<std::int64_t>(word))) < 0.75 &&
                       std::fmod(u * 9.0, 1.0) < 0.85;
      return ink ? hex(0x20232B) : hex(0xEFE7D6);
    }
    const double r1 = std::hypot(u - 0.4, y - 0.45), r2 = std::hypot(u - 0.62, y - 0.6);
    const bool a = std::fmod(r1 * 12.0, 1.0) < 0.5, b = std::fmod(r2 * 12.0, 1.0) < 0.5;
    return a != b ? hex(0xE4572E) : hex(0x17BEBB);
  });
}

/// Retro poster: stacked sine-wave bands in warm colours.
Image poster_waves(int width, int height) {
  constexpr std::uint32_t kBands[] = {0x2B2D42, 0xEF8354, 0xF6BD60, 0x84A59D, 0xF28482, 0x2B2D42};
  return make_image(width, height, [&](double u, double v) {
    const double w = v + 0.06 * std::sin(2.0 * kPi * (u * 2.0 + v));
    const auto band = static_cast<std::size_t>(std::clamp(std::floor(w * 6.0), 0.0, 5.0));
    const double margin = std::min({u, 1.0 - u, v, 1.0 - v});
    return margin < 0.04 ? hex(0xF4EBDD) : hex(kBands[band]);
  });
}

/// The view out of the window: sky with clouds, a tree line and a neighbouring roof.
Image window_view(int size) {
  return make_image(size, size, [](double u, double v) {
    Vec3 c = lerp(hex(0x8EC1EA), hex(0xD8ECF7), v / 0.6);
    const double cloud = fbm(kSeed + 22, u * 5.0, v * 10.0, 5);
    c = lerp(c, hex(0xFFFFFF), std::clamp((cloud - 0.55) * 4.0, 0.0, 1.0));
    const double trees = 0.58 + 0.06 * fbm(kSeed + 23, u * 14.0, 1.0, 4);
    if (v > trees) {
      c = hex(0x3D6B35) * (0.7 + 0.5 * fbm(kSeed + 24, u * 50.0, v * 50.0, 3));
    }
    if (u > 0.55 && u < 0.95 && v > 0.7 - (u - 0.55) * 0.3) {
      c = hex(0xA5553A) * (0.85 + 0.15 * line_mask(v * 30.0, 1.0, 0.1, 0.2));
    }
    return c;
  });
}

/// Corrugated cardboard with a strip of parcel tape across the middle.
Image cardboard(int size) {
  return make_image(size, size, [](double u, double v) {
    Vec3 c = hex(0xB48A5A) * (0.9 + 0.15 * fbm(kSeed + 25, u * 12.0, v * 12.0, 4));
    if (std::fabs(u - 0.5) < 0.09) {
      c = hex(0xCDB38A) * (0.95 + 0.08 * fbm(kSeed + 26, u * 40.0, v * 4.0, 2));
    }
    if (u > 0.12 && u < 0.3 && v > 0.12 && v < 0.22) {
      c = hex(0x2A2A2A);  // a printed label
    }
    return c;
  });
}

/// Blue-and-white porcelain: bands and a scalloped frieze around the vase.
Image porcelain(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    Vec3 c = hex(0xF3F4F0);
    const double frieze = 0.45 + 0.04 * std::cos(2.0 * kPi * u * 12.0);
    if (std::fabs(v - frieze) < 0.05) {
      c = hex(0x1F4E9C);
    }
    if (line_mask(v, 1.0, 0.01, 0.01) > 0.0 || std::fabs(v - 0.3) < 0.012 || std::fabs(v - 0.62) < 0.012) {
      c = hex(0x1F4E9C);
    }
    const double fx = u * 8.0 - std::floor(u * 8.0) - 0.5, fy = (v - 0.78) / 0.1;
    if (fx * fx * 16.0 + fy * fy < 1.0) {
      c = hex(0x3A6FC4);
    }
    return c;
  });
}

/// Equirectangular "Earth": noise continents in greens and browns on a blue ocean, ice caps.
Image globe_map(int width, int height) {
  return make_image(width, height, [](double u, double v) {
    const double lon = 2.0 * kPi * u, lat = kPi * (v - 0.5);
    const Vec3 p{std::cos(lat) * std::cos(lon), std::sin(lat), std::cos(lat) * std::sin(lon)};
    const double land = fbm(kSeed + 27, 1.8 * p.x + 5.0, 1.8 * p.y + 5.0, 1.8 * p.z + 5.0, 5);
    const double relief = fbm(kSeed + 28, 6.0 * p.x + 9.0, 6.0 * p.y, 6.0 * p.z, 3);
    if (std::fabs(lat) > 1.3) {
      return hex(0xF2F5F7);
    }
    if (land < 0.52) {
      return lerp(hex(0x1B4F8C), hex(0x3C7DC4), std::clamp((land - 0.3) * 4.0, 0.0, 1.0));
    }
    return lerp(hex(0x4E8A3E), hex(0xB49A63), std::clamp(relief * 1.6 - 0.4 + 0.5 * std::fabs(p.y), 0.0, 1.0));
  });
}

/// A clock face: cream dial, twelve hour marks, sixty minute ticks.
Image clock_face(int size) {
  return make_image(size, size, [](double u, double v) {
    const double x = 2.0 * u - 1.0, y = 2.0 * v - 1.0;
    const double r = std::hypot(x, y), a = std::atan2(y, x) / (2.0 * kPi) + 0.5;
    Vec3 c = hex(0xF4EEDC);
    if (r > 0.72 && r < 0.9 && line_mask(a * 12.0, 1.0, 0.06, 0.05) > 0.5) {
      c = hex(0x1A1A1A);
    } else if (r > 0.82 && r < 0.9 && line_mask(a * 60.0, 1.0, 0.08, 0.1) > 0.5) {
      c = hex(0x3A3A3A);
    }
    if (r > 0.95) {
      c = hex(0x7A1F1F);
    }
    return c;
  });
}

}  // namespace author::room_textures
