#pragma once
// Rectified ("undistorted") images of a distorted camera, as device drivers and OpenCV users
// make them: the rectified camera has the same camera matrix K and no distortion, and its pixel
// (u, v) takes the distorted image's value at K · distort(K⁻¹ (u, v, 1)) — the map OpenCV's
// initUndistortRectifyMap(K, D, I, K) computes. Colour is interpolated bilinearly (remap's
// INTER_LINEAR, 0 outside the image); depth takes the nearest pixel (INTER_NEAREST), since a
// blend across a depth edge would invent points. A z-depth needs no conversion: the rectified
// camera has the same centre and axes.
#include <cstdint>
#include <vector>

#include "synthreg/camera.hpp"

namespace synthreg {

/// Where each rectified pixel samples the distorted image, raster order (NaN where the lens
/// model has no value: the pixel stays 0).
struct UndistortMap {
  int width = 0, height = 0;
  std::vector<Vec2d> source;  ///< continuous pixel coordinates in the distorted image
};

[[nodiscard]] UndistortMap make_undistort_map(const PinholeIntrinsics& k);
/// An interleaved 8-bit image with `channels` channels, resampled bilinearly and rounded to nearest.
[[nodiscard]] std::vector<std::uint8_t> undistort_bilinear(const UndistortMap& map, const std::vector<std::uint8_t>& image,
                                                          int channels);
/// A one-channel 16-bit image (depth in PNG units), the nearest pixel.
[[nodiscard]] std::vector<std::uint16_t> undistort_nearest(const UndistortMap& map, const std::vector<std::uint16_t>& image);

}  // namespace synthreg
