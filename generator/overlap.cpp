#include "synthreg/generator/overlap.hpp"

#include <algorithm>
#include <cmath>

#include "synthreg/error.hpp"

namespace synthreg {

double view_overlap(const PinholeIntrinsics& k, const std::vector<float>& source_depth, const Mat4d& T_world_source,
                    const std::vector<float>& target_depth, const Mat4d& T_world_target) {
  if (source_depth.size() != k.pixel_count() || target_depth.size() != k.pixel_count())
    throw Error("overlap: depth buffers do not match the intrinsics");
  const Mat4d T_target_source = rigid_inverse(T_world_target) * T_world_source;
  const Mat3d R = T_target_source.topLeftCorner<3, 3>();
  const Vec3d t = T_target_source.topRightCorner<3, 1>();
  std::size_t valid = 0, seen = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const float z = source_depth[static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
      if (!(z > 0.f)) continue;
      ++valid;
      const Vec3d p = R * (k.ray_z1(u, v) * static_cast<double>(z)) + t;
      if (p.z() <= 0.0) continue;
      const Vec2d uv = k.project(p);
      const double ut = std::floor(uv.x() + 0.5), vt = std::floor(uv.y() + 0.5);
      if (ut < 0 || vt < 0 || ut >= k.width || vt >= k.height) continue;
      const float zt = target_depth[static_cast<std::size_t>(vt) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(ut)];
      if (!(zt > 0.f)) continue;
      const double tolerance = std::max(0.01, 0.01 * p.z());
      if (std::abs(p.z() - zt) <= tolerance) ++seen;
    }
  }
  return valid == 0 ? 0.0 : static_cast<double>(seen) / static_cast<double>(valid);
}

}  // namespace synthreg
