#pragma once
// The exact per-pixel buffers of one rendered view (a G-buffer), in raster order
// (index = v * width + u). Pixels without a surface have depth = range = 0, instance 0,
// primitive kNoHit and zero normals and colours.
#include <cstdint>
#include <limits>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

inline constexpr std::uint32_t kNoHit = std::numeric_limits<std::uint32_t>::max();

struct Frame {
  int width = 0;
  int height = 0;
  std::vector<float> depth;                 ///< z in the camera frame, metres
  std::vector<float> range;                 ///< distance from the camera centre along the ray, metres
  std::vector<Vec3f> normal;                ///< geometric normal, camera frame, unit, facing the camera
  std::vector<Vec3f> shading_normal;        ///< interpolated vertex normal, camera frame, same side as `normal`
  std::vector<std::uint16_t> instance;      ///< node instance id, 0 = background
  std::vector<std::uint32_t> geometry;      ///< mesh index (spheres: meshes.size()), kNoHit = none
  std::vector<std::uint32_t> primitive;     ///< triangle (or sphere) index within the geometry, kNoHit = none
  std::vector<Eigen::Vector2f> uv;          ///< texture coordinates of the set the material samples
  std::vector<Vec3f> albedo;                ///< linear RGB base colour (factor × vertex colour × texture)
  std::vector<Vec3f> color;                 ///< linear RGB under the shading model

  /// Sizes every buffer for w x h; a no-op when the size is unchanged, so a frame that is
  /// rendered into again reuses its memory. Contents are unspecified until rendered.
  void resize(int w, int h);
  /// Writes the "no surface" values into pixel i.
  void clear_pixel(std::size_t i);
  [[nodiscard]] std::size_t size() const { return depth.size(); }
  [[nodiscard]] std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) + static_cast<std::size_t>(u);
  }
};

}  // namespace synthreg
