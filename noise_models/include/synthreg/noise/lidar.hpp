#pragma once
// Scanning range sensors (docs/sensors/lidar.md): a spinning multi-beam LiDAR (`vlp16`, `hdl64`)
// and a terrestrial laser scanner (`tls`). They do not make images, so they sit behind their own
// interface, ScanModel, next to the image SensorModel. A scan model casts its own rays: one beam
// per (azimuth step, channel), each beam a ring of sub-rays for its divergence.
//
// Sensor frame (Velodyne): x forward, y left, z up; azimuth = atan2(y, x), counter-clockwise
// from +x; elevation = asin(z / |p|). A station's pose is T_world_sensor (sensor-to-world).
// `sensor_pose_from_camera` maps a rig's camera pose (OpenCV axes) to a levelled station.
//
// A scan model is a pure function of its inputs: the same pose, view and seed give the same
// scan on any thread count. Random numbers: KeyedRng(seed, view, kLidar) at the beam index.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/geometry.hpp"
#include "synthreg/params.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/scan_ply.hpp"

namespace synthreg {

/// One beam to fire: direction in the sensor frame (unit), its firing time and labels.
struct Beam {
  Vec3d direction = Vec3d::UnitX();
  double time = 0.0;
  double azimuth = 0.0;
  std::uint16_t ring = 0;
};

/// How a beam's sub-ray returns become one range (docs/sensors/lidar.md §Divergence).
enum class ReturnMode : std::uint8_t { kStrongest, kFirst, kLast, kMean };
[[nodiscard]] const char* to_string(ReturnMode mode);
[[nodiscard]] ReturnMode return_mode_from_string(const std::string& name);

/// The measurement part every scanner shares: divergence, range limits, detection, noise.
struct BeamModel {
  double min_range = 0.1;          ///< m; returns closer are dropped
  double max_range = 100.0;        ///< m; sub-rays are cast up to here
  double range_sigma = 0.03;       ///< m, Gaussian range noise σ
  double divergence_mrad = 0.7;    ///< full-angle beam divergence
  int beam_samples = 2;            ///< Helios-style beam sample quality: 1 = central ray only; Q → rings 1..Q-1
  ReturnMode return_mode = ReturnMode::kStrongest;
  double min_reflectivity = 0.1;   ///< albedo·cosθ needed at max_range; scales with (range/max_range)²
  double dropout_probability = 0.0;///< random loss of any return
  /// Reads and validates the keys above from `reader` / `params` (return_mode is a word).
  void read(ParamReader& reader, const KeyValues& params, const std::string& owner);
  void validate(const std::string& owner) const;
  [[nodiscard]] nlohmann::json json() const;
};

class ScanModel;

/// Fires every beam of `model` from T_world_sensor and turns the returns into points, in beam
/// order (dropped beams left out). Shared by every ScanModel. Rays go to the caster in chunks
/// laid out sub-ray-major (the k-th sub-ray of consecutive beams adjacent), so that packets of
/// neighbouring rays travel together (RayCaster::intersect_coherent).
///
/// Moving platform: with `T_world_sensor_end`, the sensor moves during the scan, its pose at a
/// beam's firing time t being interpolate_pose(start, end, t / scan_seconds()); each point is
/// in the sensor frame at its own firing time, as a driver delivers it (no motion compensation).
[[nodiscard]] Scan fire_beams(const RayCaster& caster, const Mat4d& T_world_sensor, const ScanModel& model,
                              std::uint64_t seed, std::uint32_t view, const Mat4d* T_world_sensor_end = nullptr);

/// Pose at fraction u in [0, 1] from a to b: rotation by slerp, translation linear.
[[nodiscard]] Mat4d interpolate_pose(const Mat4d& a, const Mat4d& b, double u);

class ScanModel {
 public:
  virtual ~ScanModel() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  /// Every parameter with its value, as written to dataset.json.
  [[nodiscard]] virtual nlohmann::json parameters() const = 0;
  /// The beam pattern of one scan (one revolution / one TLS sweep), in firing order; made on
  /// the fly (a dense TLS pattern has tens of millions of beams).
  [[nodiscard]] virtual std::size_t beam_count() const = 0;
  [[nodiscard]] virtual Beam beam(std::size_t index) const = 0;
  /// Angular spacing of neighbouring beams, radians (the coarser of the two directions):
  /// the local point spacing at range r is about r · this.
  [[nodiscard]] virtual double angular_spacing() const = 0;
  [[nodiscard]] virtual const BeamModel& beam_model() const = 0;
  /// Duration of one scan (a revolution, a TLS sweep), seconds.
  [[nodiscard]] virtual double scan_seconds() const = 0;
  /// Scans from a static station at T_world_sensor.
  [[nodiscard]] Scan scan(const RayCaster& caster, const Mat4d& T_world_sensor, std::uint64_t seed, std::uint32_t view) const {
    return fire_beams(caster, T_world_sensor, *this, seed, view);
  }
  /// Scans while moving from T_world_sensor_start (t = 0) to T_world_sensor_end (t = scan_seconds()).
  [[nodiscard]] Scan scan_moving(const RayCaster& caster, const Mat4d& T_world_sensor_start, const Mat4d& T_world_sensor_end,
                                 std::uint64_t seed, std::uint32_t view) const {
    return fire_beams(caster, T_world_sensor_start, *this, seed, view, &T_world_sensor_end);
  }
};

/// Spinning multi-beam LiDAR: presets `vlp16`, `hdl64`; keys in docs/sensors/lidar.md.
class SpinningLidar final : public ScanModel {
 public:
  SpinningLidar(const std::string& preset, const KeyValues& params);
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] std::size_t beam_count() const override { return columns_ * elevations_deg_.size(); }
  [[nodiscard]] Beam beam(std::size_t index) const override;
  [[nodiscard]] double angular_spacing() const override;
  [[nodiscard]] const BeamModel& beam_model() const override { return model_; }
  [[nodiscard]] std::size_t columns() const { return columns_; }
  [[nodiscard]] double scan_seconds() const override;
  /// Elevations in degrees, in firing order (laser id order).
  [[nodiscard]] const std::vector<double>& elevations_deg() const { return elevations_deg_; }

 private:
  std::string name_;
  std::vector<double> elevations_deg_;
  double rotation_hz_ = 10.0;
  double azimuth_step_deg_ = 0.2;
  double azimuth_fov_deg_ = 360.0;
  double firing_interval_us_ = 2.304;  ///< between consecutive lasers of one firing cycle
  int lasers_per_slot_ = 1;            ///< lasers fired at once (HDL-64: upper and lower block)
  double azimuth_start_deg_ = 0.0;
  BeamModel model_;
  std::size_t columns_ = 0;
  std::vector<std::uint16_t> ring_of_laser_;
  std::vector<Vec3d> laser_dir_;  ///< (cos el, sin el) per laser, for speed
};

/// Terrestrial laser scanner (RIEGL VZ-400 class); keys in docs/sensors/lidar.md.
class TerrestrialScanner final : public ScanModel {
 public:
  explicit TerrestrialScanner(const KeyValues& params);
  [[nodiscard]] std::string name() const override { return "tls"; }
  [[nodiscard]] nlohmann::json parameters() const override;
  [[nodiscard]] std::size_t beam_count() const override { return columns_ * rows_; }
  [[nodiscard]] Beam beam(std::size_t index) const override;
  [[nodiscard]] double angular_spacing() const override;
  [[nodiscard]] const BeamModel& beam_model() const override { return model_; }
  [[nodiscard]] double scan_seconds() const override { return double(beam_count()) / pulse_rate_hz_; }

 private:
  double step_deg_ = 0.04;
  double elevation_min_deg_ = -40.0, elevation_max_deg_ = 60.0;
  double azimuth_fov_deg_ = 360.0;
  double azimuth_start_deg_ = 0.0;
  double pulse_rate_hz_ = 300000.0;
  BeamModel model_;
  std::size_t columns_ = 0, rows_ = 0;
};

/// Creates a scan model by name (`vlp16`, `hdl64`, `tls`) with `key=value` overrides.
/// Throws synthreg::Error for an unknown model, an unknown key or a bad value.
[[nodiscard]] std::unique_ptr<ScanModel> make_scan_model(const std::string& name, const KeyValues& params = {});
[[nodiscard]] std::vector<std::string> scan_model_names();
[[nodiscard]] bool is_scan_model(const std::string& name);

/// A levelled station at a rig camera's place: same origin, sensor z = world +Y (glTF up),
/// sensor x = the camera's viewing direction projected on the horizontal plane (camera z;
/// if it looks straight up or down, the camera's −y projected instead).
[[nodiscard]] Mat4d sensor_pose_from_camera(const Mat4d& T_world_camera);

}  // namespace synthreg
