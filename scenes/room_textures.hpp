#pragma once
// The room's procedural textures (sRGB). Each is a pure function of its size.
#include "image.hpp"

namespace author::room_textures {

/// Sage and cream stripes with small five-petal flowers; one tile is 0.6 m.
Image wallpaper_floral(int size);

/// Blue-grey ground with a light diagonal trellis and ochre dots at the crossings; 0.5 m.
Image wallpaper_lattice(int size);

/// A Persian-style rug, 2.4 x 1.7 m: fringe, patterned border, red field with a blue
/// diamond lattice and a central medallion.
Image rug(int width, int height);

/// Mondrian-like composition of black lines and primary-colour cells.
Image painting_blocks(int size);

/// Sunset landscape: graded sky, sun, two mountain ranges, a lake and a meadow.
Image painting_landscape(int width, int height);

/// Op-art poster: offset concentric rings in two colours over a title block of bars.
Image poster_rings(int width, int height);

/// Retro poster: stacked sine-wave bands in warm colours.
Image poster_waves(int width, int height);

/// The view out of the window: sky with clouds, a tree line and a neighbouring roof.
Image window_view(int size);

/// Corrugated cardboard with a strip of parcel tape across the middle.
Image cardboard(int size);

/// Blue-and-white porcelain: bands and a scalloped frieze around the vase.
Image porcelain(int width, int height);

/// Equirectangular "Earth": noise continents in greens and browns on a blue ocean, ice caps.
Image globe_map(int width, int height);

/// A clock face: cream dial, twelve hour marks, sixty minute ticks.
Image clock_face(int size);

}  // namespace author::room_textures
