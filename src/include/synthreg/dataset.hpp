#pragma once
// Reading a dataset written by synthgen (docs/dataset_format.md): image datasets
// (RGB-D, intrinsics, per-view T_world_camera) and scan datasets ("output": "scan", LiDAR / TLS,
// per-view T_world_sensor and scan/NNNNNN.ply; docs/dataset_format.md "Scans"). The registration
// and evaluation stages use this, never the generator's internals.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/geometry.hpp"
#include "synthreg/problems_io.hpp"

namespace synthreg {

/// What a dataset's views hold: images (depth, colour, exact depth) or LiDAR / TLS scans.
enum class DatasetOutput { images, scan };

struct DatasetView {
  std::size_t index = 0;
  /// The view's frame to world: camera-to-world for images, sensor-to-world (the manifest's
  /// T_world_sensor) for scans, so Dataset::T_target_source applies to either kind's points.
  Mat4d T_world_camera = Mat4d::Identity();
  std::string sensor;  ///< this view's sensor model (scans: the view's own `sensor`; cross-sensor datasets differ per view)
  /// Absolute paths; empty when the dataset has no such file for this view (LiDAR datasets
  /// have `scan` instead of the image folders).
  std::filesystem::path rgb, depth, gt_depth, gt_range, gt_normal, gt_instance, cloud, scan;
};

struct Dataset {
  std::filesystem::path root;
  nlohmann::json manifest;          ///< dataset.json as read
  DatasetOutput output = DatasetOutput::images;
  PinholeIntrinsics intrinsics;     ///< image datasets only; scan datasets leave the default (unused)
  double depth_scale = 1000.0;      ///< depth PNG units per metre
  std::string sensor;               ///< sensor model name
  std::string scene_sha256;
  std::vector<DatasetView> views;   ///< views[i].index == i

  [[nodiscard]] bool is_scan() const { return output == DatasetOutput::scan; }

  [[nodiscard]] const DatasetView& view(std::size_t index) const;  ///< throws for a bad index
  /// T_gt = inv(T_world_target) · T_world_source: source-camera into target-camera coordinates.
  [[nodiscard]] Mat4d T_target_source(std::size_t source, std::size_t target) const;
};

/// dataset.json's `intrinsics`: width, height, fx, fy, cx, cy and, for a distorted camera, the
/// OpenCV form (`camera_matrix`, 3 rows, and `distortion`: `model` and `coefficients` in
/// OpenCV's order). A pinhole writes the six numbers only, as format v1 did.
[[nodiscard]] nlohmann::json intrinsics_to_json(const PinholeIntrinsics& k);
/// The inverse; checks every field and validate()s the camera. Throws synthreg::Error naming `where` and the field.
[[nodiscard]] PinholeIntrinsics intrinsics_from_json(const nlohmann::json& k, const std::string& where);
/// The dataset format versions this build reads (docs/dataset_format.md): 1, and 2 (a camera with distortion).
inline constexpr int kDatasetFormatVersionMax = 2;

/// Opens `dir/dataset.json` of either kind and checks format, version and every view's pose
/// (16 finite numbers, rigid). Image datasets: the intrinsics and `T_world_camera`; scan datasets
/// (`"output": "scan"`): `T_world_sensor` and the `scan` file of every view. Throws
/// synthreg::Error naming the file and field ("<dataset.json>: views[3]: T_world_sensor[5] is not a
/// finite number").
[[nodiscard]] Dataset open_dataset(const std::filesystem::path& dir);

/// The dataset's problems.csv (empty if the file lists none).
[[nodiscard]] std::vector<Problem> read_dataset_problems(const Dataset& dataset);

/// Depth images in metres, raster order, 0 = no measurement. Each checks the image size
/// against the intrinsics and throws naming the file.
[[nodiscard]] std::vector<float> read_measured_depth(const Dataset& dataset, std::size_t view);
[[nodiscard]] std::vector<float> read_exact_depth(const Dataset& dataset, std::size_t view);
/// The exact surface points of scan view `view` in its sensor frame, in file (beam firing) order:
/// the beam direction times `range_gt`, i.e. (x, y, z) · range_gt / range (Scan::exact_point).
/// Returns without a usable exact range (range_gt or range not finite and > 0, or a non-finite
/// point) are skipped. With a moving platform each point is in the sensor frame at its own firing
/// time, as in the file. Throws naming the file if the view has no scan or the PLY is malformed.
[[nodiscard]] std::vector<Vec3d> read_exact_scan_points(const Dataset& dataset, std::size_t view);
/// 8-bit sRGB colour, 3 channels interleaved.
[[nodiscard]] std::vector<std::uint8_t> read_color(const Dataset& dataset, std::size_t view);

/// Reads a depth image in the dataset convention: a 16-bit PNG divided by `png_scale`, or a
/// float EXR in metres. Throws unless it is width × height with one channel.
[[nodiscard]] std::vector<float> read_depth_image(const std::filesystem::path& path, int width, int height,
                                                  double png_scale);

}  // namespace synthreg
