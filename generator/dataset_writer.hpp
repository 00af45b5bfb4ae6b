#pragma once
// Internal to synthreg_generator: what generate_dataset and merge_shards share, so that a merged
// dataset is written by the same code as a one-machine run (docs/cluster.md).
#include <unistd.h>

#include <filesystem>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "synthreg/camera.hpp"
#include "synthreg/error.hpp"
#include "synthreg/generator/problems.hpp"

namespace synthreg::detail {

namespace fs = std::filesystem;

/// A hidden sibling of `target` for temporary or old copies. (Built with append: GCC 12 warns
/// falsely, -Wrestrict, on chained `"." + string + ...`.)
inline fs::path sibling(const fs::path& target, const char* tag) {
  std::string name = ".";
  name.append(target.filename().string()).append(tag).append(std::to_string(::getpid()));
  return target.parent_path() / name;
}

inline std::string view_name(std::size_t i) {
  std::ostringstream s;
  s << std::setw(6) << std::setfill('0') << i;
  return s.str();
}

/// The files of a view, by their dataset.json / shard.json key: folder and extension. The writer
/// names them with view_file and the merge accepts no other name (a shard.json could otherwise
/// make it overwrite another view's file or pairs.csv).
struct ViewFileKind {
  const char* key;
  const char* folder;
  const char* extension;
};
inline constexpr ViewFileKind kViewFiles[] = {
    {"rgb", "rgb", ".png"},          {"depth", "depth", ".png"},         {"gt_depth", "gt/depth", ".exr"},
    {"gt_range", "gt/range", ".exr"}, {"gt_normal", "gt/normal", ".exr"}, {"gt_instance", "gt/instance", ".png"},
    {"cloud", "cloud", ".ply"},      {"scan", "scan", ".ply"},           {"exact_points", "exact", ".f32"},  // exact: kShardExactFolder
    {"undistorted_rgb", "undistorted/rgb", ".png"}, {"undistorted_depth", "undistorted/depth", ".png"},  // --undistort
    {"gt_color", "gt/color", ".exr"},  {"raw", "raw", ".png"}};  // a colour camera other than ideal; --color-raw

/// The view files a dataset has only when made with them, each in every view entry or in none.
inline constexpr const char* kOptionalViewFiles[] = {"undistorted_rgb", "undistorted_depth", "gt_color", "raw"};

/// View i's file of kind `key`, relative to the dataset (or shard) folder, e.g. "gt/depth/000007.exr".
inline std::string view_file(std::string_view key, std::size_t i) {
  for (const ViewFileKind& f : kViewFiles)
    if (key == f.key) return std::string(f.folder).append("/").append(view_name(i)).append(f.extension);
  throw Error("view_file: unknown view file key '" + std::string(key) + "'");
}

/// Removes a folder on scope exit unless released: nothing half-written survives an error.
class FolderGuard {
 public:
  explicit FolderGuard(fs::path p) : path_(std::move(p)) {}
  ~FolderGuard() {
    if (!path_.empty()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  FolderGuard(const FolderGuard&) = delete;
  FolderGuard& operator=(const FolderGuard&) = delete;
  void release() { path_.clear(); }

 private:
  fs::path path_;
};

/// Renames `tmp` to `target`; an old `target` (`overwrite`) is only removed once the new one is in
/// place, and only if check_output_folder still accepts it.
void move_into_place(const fs::path& tmp, const fs::path& target, bool overwrite);

/// The absolute output folder: `output` without a trailing separator.
fs::path target_folder(const fs::path& output);

/// target_folder(output), refused if it exists (unless `overwrite` and synthgen wrote it:
/// check_output_folder) or its parent does not.
fs::path checked_target(const fs::path& output, bool overwrite);

/// The image folders of a dataset, created under `dir`, and the folders of the optional view
/// files `optional` (kOptionalViewFiles keys).
void create_image_folders(const fs::path& dir, const std::vector<std::string>& optional);

/// What the last stage of an image dataset needs: every view's pose and exact depth.
struct ImageDatasetParts {
  PinholeIntrinsics intrinsics;
  std::vector<Mat4d> T_world_camera;             ///< every view, index order
  std::vector<std::vector<float>> exact_depth;   ///< every view's exact z-depth (gt/depth), raster order
  ProblemSpec problems;
  std::vector<Problem> problems_from;            ///< read from problems.from, when given
  std::uint64_t seed = 0;
  nlohmann::json manifest;                       ///< dataset.json without "problems" and "views"
  nlohmann::json views;                          ///< dataset.json's "views", every view in index order
};

/// Writes pairs.csv (overlap of every ordered pair), problems.csv, groundtruth.txt, trajectory.log,
/// camera_intrinsic.json, the TUM indexes and dataset.json into `dir`. Returns the problem count.
std::size_t write_image_dataset_tail(const fs::path& dir, ImageDatasetParts parts, int threads);

/// What the last stage of a scan dataset needs (docs/dataset_format.md "Scans").
struct ScanDatasetParts {
  std::vector<Mat4d> T_world_sensor;              ///< every view, index order
  std::vector<std::vector<Vec3f>> exact_world;    ///< every view's exact points, world frame, scan order
  std::vector<double> angular_spacing;            ///< every view's scanner spacing (ScanModel::angular_spacing)
  std::vector<Vec3d> centroid_sensor;             ///< every view's exact-point centroid, sensor frame
  std::size_t per_sensor = 0;                     ///< cross-source: views < per_sensor are the --sensor; 0 = one sensor
  ProblemSpec problems;
  std::vector<Problem> problems_from;
  std::uint64_t seed = 0;
  nlohmann::json manifest;                        ///< dataset.json without "problems" and "views"
  nlohmann::json views;                           ///< dataset.json's "views", every view in index order
};

/// Writes pairs.csv, problems.csv, groundtruth.txt, trajectory.log and dataset.json of a scan
/// dataset into `dir`. Returns the problem count.
std::size_t write_scan_dataset_tail(const fs::path& dir, ScanDatasetParts parts, int threads);

/// A ProblemSpec as JSON (every field, numbers exact) and back, for shard.json.
nlohmann::json problem_spec_to_json(const ProblemSpec& spec);
ProblemSpec problem_spec_from_json(const nlohmann::json& j);

}  // namespace synthreg::detail
