#pragma once
// LiDAR / TLS scans (docs/dataset_format.md: scan/000000.ply) and their binary little-endian PLY file:
// vertex properties x y z intensity ring azimuth time range_gt range instance, in the sensor
// frame (x forward, y left, z up). Types: float, except ring and instance (ushort).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "synthreg/geometry.hpp"

namespace synthreg {

/// One return, sensor frame. `point` = direction · range (the noisy measurement); the exact
/// surface point is direction · range_gt (Scan::exact_point).
struct ScanPoint {
  Vec3f point = Vec3f::Zero();
  float intensity = 0.f;       ///< albedo · cos(incidence), in [0, 1] (docs/sensors/lidar.md)
  std::uint16_t ring = 0;      ///< channel sorted by elevation, 0 = lowest (as the Velodyne ROS driver)
  float azimuth = 0.f;         ///< radians in [0, 2π), of the beam at its firing time
  float time = 0.f;            ///< seconds since the start of the scan (firing time of the beam)
  float range_gt = 0.f;        ///< exact range of the beam's central ray, metres
  float range = 0.f;           ///< measured range, metres (> 0)
  std::uint16_t instance = 0;  ///< instance id of the surface the central ray hit
};

struct Scan {
  std::vector<ScanPoint> points;
  std::size_t beams = 0;  ///< beams fired (returns + misses + dropouts); not stored in the file
  /// The exact surface point of return i in the sensor frame: point · range_gt / range.
  [[nodiscard]] Vec3d exact_point(std::size_t i) const;
};

/// Writes the scan's points (binary little-endian PLY; `comment` lines go into the header).
void write_scan_ply(const std::filesystem::path& path, const Scan& scan, const std::vector<std::string>& comments = {});
/// Reads a file written by write_scan_ply: binary little-endian, exactly those properties in
/// that order and those types. Throws synthreg::Error naming the file and what is wrong.
[[nodiscard]] Scan read_scan_ply(const std::filesystem::path& path);

}  // namespace synthreg
