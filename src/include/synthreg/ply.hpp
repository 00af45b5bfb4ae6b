#pragma once
// Binary little-endian PLY point clouds with the vertex properties docs/dataset_format.md names.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

struct PointCloud {
  std::vector<Vec3f> points;
  std::vector<Vec3f> normals;                     ///< empty or one per point
  std::vector<std::array<std::uint8_t, 3>> colors;  ///< empty or one per point, 8-bit sRGB
  [[nodiscard]] std::size_t size() const { return points.size(); }
};

/// Writes x y z [nx ny nz] [red green blue] as float / float / uchar.
void write_ply(const std::filesystem::path& path, const PointCloud& cloud);
/// Reads a binary little-endian or ASCII PLY with float or double x y z and optional normals and
/// uchar colours. Throws synthreg::Error naming the file and what is wrong.
[[nodiscard]] PointCloud read_ply(const std::filesystem::path& path);

}  // namespace synthreg
