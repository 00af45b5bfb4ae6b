#pragma once
// The capture loop and the dataset writer: scene + rig + sensor -> dataset folder
// (docs/dataset_format.md). In memory, `capture_view` gives the same exact frame and measurement that the
// files hold, so tests and other modules can make fixtures without touching disk.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "synthreg/camera.hpp"
#include "synthreg/noise/color_camera.hpp"
#include "synthreg/generator/problems.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/generator/timing.hpp"
#include "synthreg/noise/sensor_model.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/scene.hpp"

namespace synthreg {

inline constexpr int kDatasetFormatVersion = 1;
inline constexpr double kDepthPngScale = 1000.0;  ///< depth PNG units per metre (millimetres)

struct CapturedView {
  Mat4d T_world_camera;
  Frame exact;
  Measurement measured;  ///< its colour is the colour camera's output (the ideal camera: the sensor's colour)
  /// With a colour camera other than ideal: the sensor's colour before it (the exact linear
  /// colour, gt/color), and the camera's raw image and exposure. Empty for the ideal camera.
  std::vector<Vec3f> exact_color;
  ColorImage color_camera;
};

[[nodiscard]] CapturedView capture_view(const RayCaster& caster, const SensorModel& sensor, const PinholeIntrinsics& k,
                                        const Mat4d& T_world_camera, const RenderOptions& render, std::uint64_t seed,
                                        std::uint32_t view);
/// The same into `out`, reusing its exact-frame buffers.
/// `camera`: the colour camera the sensor's colour goes through (nullptr or ideal: none).
/// `color_render`: a colour camera that moves in time (timed_color_render); a sensor with its
/// own colour camera renders through it, and for any other the sensor's colour (the depth
/// camera's exact colour) is replaced by its render at the depth camera (kColor).
void capture_view(const RayCaster& caster, const SensorModel& sensor, const PinholeIntrinsics& k, const Mat4d& T_world_camera,
                  const RenderOptions& render, std::uint64_t seed, std::uint32_t view, CapturedView& out,
                  const ColorCamera* camera = nullptr, const ColorRender* color_render = nullptr);

/// The simulated measurement as a camera-frame cloud (x y z, exact geometric normal, sRGB colour),
/// valid pixels in raster order.
[[nodiscard]] PointCloud measurement_cloud(const PinholeIntrinsics& k, const CapturedView& view);

struct GenerateOptions {
  std::filesystem::path scene;               ///< empty = the bundled default scene
  std::filesystem::path output;
  LoadOptions load;
  PinholeIntrinsics intrinsics;
  std::string camera = "kinect_v1";          ///< preset name, or "custom"
  RigSpec rig;
  /// Rolling shutter, motion blur and colour-depth offset of the colour camera (needs a timed
  /// rig: rig.fps or rig.speed, or a TUM file rig); default: none, the colour at the depth instant.
  TimingSpec timing;
  std::string sensor = "ideal";               ///< an image model, or a scan model (vlp16, hdl64, tls: writes scan/)
  SensorParams sensor_params;
  /// Cross-source scans (docs/dataset_format.md): a second scan model; the rig then has
  /// 2 × rig.views stations, views 0..n-1 are `sensor` at the even ones, n..2n-1 this model at
  /// the odd ones, and problems pair only views of different sensors. Empty = none.
  std::string cross_sensor;
  SensorParams cross_sensor_params;
  /// Moving platform for spinning LiDARs, m/s: each station drives forward (sensor +x) at this
  /// speed during its revolution, starting at the rig pose (docs/sensors/lidar.md). 0 = static.
  double platform_speed = 0.0;
  RenderOptions render;
  /// Also write each view's rectified colour and depth (undistorted/, generator/undistort.hpp);
  /// needs a distorted camera.
  bool undistort = false;
  /// The colour camera (noise_models/include/synthreg/noise/color_camera.hpp): ideal or cmos,
  /// with key=value overrides; anything but ideal also writes gt/color (the exact linear colour).
  std::string color_camera = "ideal";
  KeyValues color_params;
  bool color_raw = false;  ///< write raw/NNNNNN.png, the colour camera's DN (needs a camera other than ideal)
  ProblemSpec problems;
  std::uint64_t seed = 0;
  int threads = 0;                           ///< 0 = all cores; never changes the output
  /// Shard `shard_index` of `shard_count` (docs/cluster.md): render only the views i with
  /// i % shard_count == shard_index into a shard folder (shard.json, no pairs or problems) for
  /// merge_shards. 0 = a whole dataset. Image and scan datasets. Need 0 <= index < count (else
  /// synthreg::Error); index 0 when count is 0.
  int shard_index = 0;
  int shard_count = 0;
  bool overwrite = false;
  std::vector<std::string> command_line;     ///< recorded in dataset.json (output and threads elided, shard options left out)
  std::function<void(int done, int total)> progress;  ///< called after each view is written
};

struct GenerateSummary {
  std::filesystem::path output;
  std::filesystem::path scene;
  std::size_t triangles = 0;
  int views = 0;
  std::size_t problems = 0;
  double mean_valid_fraction = 0.0;
  double min_depth = 0.0, max_depth = 0.0;
  double seconds_load = 0.0, seconds_bvh = 0.0, seconds_render = 0.0;  // render includes the sensor model
  double seconds_write = 0.0;  // encoding and writing files, the overlap of every pair, problems, manifest
  double seconds_total = 0.0;
  std::vector<std::string> warnings;
  bool shard = false;              ///< a shard folder (views = the shard's views; no problems)
  bool scan = false;               ///< a scan dataset (min/max_depth then hold the measured range)
  std::size_t scan_points = 0;     ///< total returns over all scans
  double scan_return_fraction = 0.0;  ///< returns / beams fired, over all scans
};

/// The bundled default scene (room.gltf): $SYNTHREG_SCENE_DIR, the build tree, then the install tree.
[[nodiscard]] std::filesystem::path default_scene_path();

/// Loads, renders and writes a whole dataset. Output is atomic: written into a temporary
/// sibling folder and renamed into place; on any error nothing is left behind. An existing
/// output folder is an error unless `overwrite`. Throws synthreg::Error.
GenerateSummary generate_dataset(const GenerateOptions& options);

}  // namespace synthreg
