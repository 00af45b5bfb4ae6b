#pragma once
// Procedural textures shared by the scenes. All colours are sRGB in [0, 1]; every texture
// is a pure function of its arguments (noise comes from random.hpp), so it is the same on
// every run. Textures meant to repeat (floors, walls, fabric) tile seamlessly.
#include <cstdint>

#include "image.hpp"

namespace author {

/// Wood grain at (along, across) in [0, 1)^2 of a tile: growth rings across the tile,
/// fibres along it. Tiles when `rings` is an integer.
Vec3 wood_colour(std::uint64_t seed, double along, double across, int rings, const Vec3& light,
                 const Vec3& dark);

/// Floor boards: `rows` rows of boards along u, 2 or 3 boards per row with staggered joints,
/// each board with its own grain and tint, dark gaps between boards. Tiles.
Image wood_planks(std::uint64_t seed, int size, int rows, const Vec3& light, const Vec3& dark);

/// A single piece of wood, grain along u.
Image wood_grain(std::uint64_t seed, int width, int height, int rings, const Vec3& light, const Vec3& dark);

/// Woven fabric: over-under threads of two colours with slub noise. Tiles.
Image fabric(std::uint64_t seed, int size, int threads, const Vec3& warp, const Vec3& weft);

/// Checkerboard of cells x cells squares.
Image checker(int size, int cells, const Vec3& a, const Vec3& b);

/// A base colour with blotchy multi-scale variation (plaster, paint, concrete, asphalt,
/// foliage). `cells` is the coarsest noise period per tile. Tiles.
Image mottled(std::uint64_t seed, int size, int cells, const Vec3& base, double amplitude);

/// A beach ball: six coloured gores on sphere texture coordinates (u longitude, v from the
/// north pole) with white caps at the poles.
Image beach_ball(int width, int height);

/// Wraps u into [0, 1).
double wrap01(double u);

/// 1 inside a band of half-width w around integer multiples of `period`, with a 1-texel
/// anti-aliased edge of width `aa`; used for lines, joints and gaps.
double line_mask(double x, double period, double w, double aa);

}  // namespace author
