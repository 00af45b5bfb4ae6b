#pragma once
#include "synthreg/scene.hpp"

namespace synthreg {

/// Samples a texture at glTF texture coordinates (u right, v down, (0,0) the top-left corner of
/// the image, texel centres at (i + 0.5) / size). Texels are decoded from sRGB before they are
/// interpolated, so the result is linear RGBA. Bilinear unless the sampler says NEAREST.
[[nodiscard]] Vec4f sample_texture(const Texture& texture, const Eigen::Vector2f& uv);
/// The same sampling with texels taken as linear data (value / 255), as glTF stores
/// metallic-roughness textures.
[[nodiscard]] Vec4f sample_texture_linear(const Texture& texture, const Eigen::Vector2f& uv);

}  // namespace synthreg
