#pragma once
// The three bundled scenes. Each function builds its document from nothing but fixed
// seeds, so the written files are the same on every run.
#include "gltf_document.hpp"

namespace author {

/// An indoor room, 5 x 4 x 2.7 m, furnished; the default scene.
Document author_room();
/// Objects on a round table top about 1 m across, for ring rigs.
Document author_tabletop();
/// A street block about 60 x 36 m for LiDAR.
Document author_street();

/// Placement helper for baking parts into a mesh: translation * rotation * scale.
inline Affine at(const Vec3& translation, const Quat& rotation = {}, const Vec3& scale = {1, 1, 1}) {
  return Affine::trs(translation, rotation, scale);
}

}  // namespace author
