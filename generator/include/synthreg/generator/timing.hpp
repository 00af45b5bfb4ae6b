#pragma once
// Time in an image dataset (docs/sensors.md "Time"): the colour camera's rolling shutter and
// motion blur, and the colour-depth time offset of an unsynchronised RGB-D sensor (Kinect v1).
//
// Instants are seconds after the view's depth instant t_i (Rig::timed: i / fps on the path rig,
// the file's timestamp on a TUM file rig). The colour
// frame starts at dt_c = color_offset + jitter draw; row v opens its exposure at
// dt_c + v · line_delay (a rolling shutter, Liang et al. 2008, "Analysis and compensation of
// rolling shutter effect", IEEE TIP 17(8)) and integrates for exposure_s: its colour is the
// mean of blur_samples linear-colour renders at dt_c + v · line_delay + (j + 1/2) / N · exposure,
// j = 0..N-1 (the midpoint rule for the time integral of radiance). The depth camera stays
// global-shutter at t_i: the exact buffers (gt/) are the depth camera's at t_i.
#include <cstdint>
#include <functional>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/params.hpp"
#include "synthreg/noise/sensor_model.hpp"
#include "synthreg/raycaster.hpp"

namespace synthreg {

struct TimingSpec {
  double line_delay_s = 0.0;    ///< --line-delay: row v starts v · line_delay_s after row 0, seconds
  double exposure_s = 0.0;      ///< --exposure-time: the interval each row integrates over, seconds
  int blur_samples = 1;         ///< --blur-samples: instants per row inside the exposure (1 = no blur)
  double color_offset_s = 0.0;  ///< --color-time-offset: colour frame start minus depth instant, seconds (any sign)
  double color_jitter_s = 0.0;  ///< --color-time-jitter: half-width of a uniform per-view draw added to the offset

  /// Whether any of them moves the colour camera in time.
  [[nodiscard]] bool active() const;
  /// Throws synthreg::Error naming the option: negative or non-finite times, zero samples, blur
  /// without an exposure, or any of them without a timed rig.
  void check_values(bool timed_rig) const;
  /// check_values(fps > 0), and a frame
  /// ((height - 1) · line_delay + exposure) longer than the frame period 1 / fps.
  void validate(int image_height, double fps) const;
  /// The "time" block of dataset.json (the parameters and the rules above).
  [[nodiscard]] nlohmann::json to_json(double fps) const;
};

/// The colour camera's parameters under --exposure-time: a camera other than ideal exposes for
/// exactly the blur window (auto_exposure=0, exposure_s=E), so the photometric and the geometric
/// exposure agree. A --color-param auto_exposure=1 or another exposure_s contradicts it:
/// synthreg::Error naming both. Unchanged without --exposure-time or for the ideal camera.
[[nodiscard]] KeyValues color_params_for_exposure(const TimingSpec& spec, const std::string& camera, KeyValues params);

/// dt_c of `view`: color_offset_s + color_jitter_s · (2 U - 1), U uniform in (0, 1) from
/// KeyedRng(seed, view, kTime); no draw when the jitter is 0.
[[nodiscard]] double color_start_offset(const TimingSpec& spec, std::uint64_t seed, std::uint32_t view);

/// The pose of the depth camera dt seconds after a view's depth instant.
using PoseAtTime = std::function<Mat4d(double dt)>;

/// Colour of a camera at T_camera_color (in the depth camera's frame) over time, the rule
/// above: one render_rows per sample instant, averaged in sample order (bit-identical at any
/// thread count). With one sample `out.color` is that render's, unscaled. `scratch` holds the
/// per-sample renders. Only `out.color` is meaningful (options.buffers as the caller asks).
void render_color_over_time(const RayCaster& caster, const PinholeIntrinsics& k, const PoseAtTime& T_world_camera_at,
                            const Mat4d& T_camera_color, double color_start_dt, const TimingSpec& spec,
                            const RenderOptions& options, Frame& out, Frame& scratch);

/// A ColorRender for view `view` of a timed rig (for capture_view).
[[nodiscard]] ColorRender timed_color_render(const RayCaster& caster, const PinholeIntrinsics& k, const Rig& rig,
                                             std::size_t view, double color_start_dt, const TimingSpec& spec);

}  // namespace synthreg
