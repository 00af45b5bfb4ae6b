#pragma once
// Reading a dataset written by synthgen (DESIGN.md "Dataset format (v1)"). The registration and
// evaluation stages use this, never the generator's internals.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/geometry.hpp"
#include "synthreg/problems_io.hpp"

namespace synthreg {

struct DatasetView {
  std::size_t index = 0;
  Mat4d T_world_camera = Mat4d::Identity();
  /// Absolute paths; empty when the dataset has no such file for this view (LiDAR datasets
  /// have `scan` instead of the image folders).
  std::filesystem::path rgb, depth, gt_depth, gt_range, gt_normal, gt_instance, cloud, scan;
};

struct Dataset {
  std::filesystem::path root;
  nlohmann::json manifest;          ///< dataset.json as read
  PinholeIntrinsics intrinsics;
  double depth_scale = 1000.0;      ///< depth PNG units per metre
  std::string sensor;               ///< sensor model name
  std::string scene_sha256;
  std::vector<DatasetView> views;   ///< views[i].index == i

  [[nodiscard]] const DatasetView& view(std::size_t index) const;  ///< throws for a bad index
  /// T_gt = inv(T_world_target) · T_world_source: source-camera into target-camera coordinates.
  [[nodiscard]] Mat4d T_target_source(std::size_t source, std::size_t target) const;
};

/// Opens `dir/dataset.json` and checks format, version, intrinsics and every view's pose.
/// Throws synthreg::Error naming the file and field.
[[nodiscard]] Dataset open_dataset(const std::filesystem::path& dir);

/// The dataset's problems.csv (empty if the file lists none).
[[nodiscard]] std::vector<Problem> read_dataset_problems(const Dataset& dataset);

/// Depth images in metres, raster order, 0 = no measurement. Each checks the image size
/// against the intrinsics and throws naming the file.
[[nodiscard]] std::vector<float> read_measured_depth(const Dataset& dataset, std::size_t view);
[[nodiscard]] std::vector<float> read_exact_depth(const Dataset& dataset, std::size_t view);
/// 8-bit sRGB colour, 3 channels interleaved.
[[nodiscard]] std::vector<std::uint8_t> read_color(const Dataset& dataset, std::size_t view);

/// Reads a depth image in the dataset convention: a 16-bit PNG divided by `png_scale`, or a
/// float EXR in metres. Throws unless it is width × height with one channel.
[[nodiscard]] std::vector<float> read_depth_image(const std::filesystem::path& path, int width, int height,
                                                  double png_scale);

}  // namespace synthreg
