#pragma once
// Household objects shared by the room and tabletop scenes, in their own frames: standing on
// y = 0, axis along +Y, sizes in metres as noted.
#include <cstdint>

#include "mesh.hpp"

namespace author {

/// A mug 9.5 cm tall and 8 cm across, open at the top, handle towards +X.
MeshData mug_mesh();
/// A bowl 23.6 cm across and 8 cm tall, with an inner surface.
MeshData bowl_mesh();
/// A 30 cm baluster vase with a short bore at the top.
MeshData vase_mesh();
/// A 28 cm bottle.
MeshData bottle_mesh();

/// A lumpy ellipsoid centred at the origin: a UV sphere scaled by `radii`, displaced along
/// its radius by fractal noise (relative amplitude `bumpiness`, `frequency` lumps per unit
/// direction) and, if flat_bottom > 0, flattened below y = -flat_bottom * radii.y so it
/// stands. Normals are recomputed from the displaced surface.
MeshData blob(const Vec3& radii, double bumpiness, double frequency, std::uint64_t seed, int segments, int rings,
              double flat_bottom = 0.0);

}  // namespace author
