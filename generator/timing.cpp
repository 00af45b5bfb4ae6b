#include "synthreg/generator/timing.hpp"

#include <cmath>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/rng.hpp"

namespace synthreg {

namespace {

void require_time(double value, const char* option) {
  if (!std::isfinite(value) || value < 0)
    throw Error(std::string(option) + " must be a finite number >= 0 (seconds), got " + exact_number(value));
}

}  // namespace

bool TimingSpec::active() const {
  return line_delay_s != 0.0 || exposure_s != 0.0 || blur_samples != 1 || color_offset_s != 0.0 || color_jitter_s != 0.0;
}

void TimingSpec::check_values(bool timed_rig) const {
  require_time(line_delay_s, "--line-delay");
  require_time(exposure_s, "--exposure-time");
  require_time(color_jitter_s, "--color-time-jitter");
  if (!std::isfinite(color_offset_s)) throw Error("--color-time-offset must be a finite number (seconds)");
  if (blur_samples < 1) throw Error("--blur-samples must be >= 1 (got " + std::to_string(blur_samples) + ")");
  if (blur_samples > 1 && exposure_s == 0.0)
    throw Error("--blur-samples " + std::to_string(blur_samples) + " needs --exposure-time > 0 (the interval to blur over)");
  if (active() && !timed_rig)
    throw Error("--line-delay, --exposure-time, --blur-samples, --color-time-offset and --color-time-jitter need a timed "
                "rig: --rig path with --fps or --speed, or --rig file with a TUM (.txt) pose file");
}

void TimingSpec::validate(int image_height, double fps) const {
  check_values(fps > 0.0);
  if (!active()) return;
  const double frame = std::max(image_height - 1, 0) * line_delay_s + exposure_s, period = 1.0 / fps;
  if (frame > period)
    throw Error("--line-delay / --exposure-time: " + std::to_string(image_height) + " rows read out at " +
                exact_number(line_delay_s) + " s a row plus a " + exact_number(exposure_s) + " s exposure last " +
                exact_number(frame) + " s, longer than the frame period 1/fps = " + exact_number(period) + " s");
}

nlohmann::json TimingSpec::to_json(double fps) const {
  return {{"fps", fps},
          {"line_delay_s", line_delay_s},
          {"exposure_s", exposure_s},
          {"blur_samples", blur_samples},
          {"color_offset_s", color_offset_s},
          {"color_jitter_s", color_jitter_s},
          {"depth_instant", "view i at t_i (path: i / fps; file: its timestamp); depth and gt/ are the depth camera's at t_i "
                            "(global shutter)"},
          {"color_rows", "row v opens its exposure at color_s + v line_delay_s and is the mean of blur_samples renders at "
                         "color_s + v line_delay_s + (j + 0.5) / blur_samples exposure_s"},
          {"color_jitter", "color_s = t_i + color_offset_s + color_jitter_s (2 U - 1), U from KeyedRng(seed, view, kTime)"}};
}

KeyValues color_params_for_exposure(const TimingSpec& spec, const std::string& camera, KeyValues params) {
  if (camera == "ideal" || spec.exposure_s == 0.0) return params;
  const auto given = [&](const char* key, double wanted) {
    const auto it = params.find(key);
    if (it == params.end()) return;
    char* end = nullptr;
    const double value = std::strtod(it->second.c_str(), &end);
    if (end == it->second.c_str() || *end != '\0' || value != wanted)
      throw Error("--exposure-time " + exact_number(spec.exposure_s) + " fixes the colour camera's exposure; --color-param " +
                  key + "=" + it->second + " contradicts it");
  };
  given("auto_exposure", 0.0);
  given("exposure_s", spec.exposure_s);
  params["auto_exposure"] = exact_number(0.0);  // "0"
  params["exposure_s"] = exact_number(spec.exposure_s);
  return params;
}

double color_start_offset(const TimingSpec& spec, std::uint64_t seed, std::uint32_t view) {
  if (spec.color_jitter_s == 0.0) return spec.color_offset_s;
  const KeyedRng rng(seed, view, RngStream::kTime);
  return spec.color_offset_s + spec.color_jitter_s * (2.0 * rng.uniform(0) - 1.0);
}

void render_color_over_time(const RayCaster& caster, const PinholeIntrinsics& k, const PoseAtTime& T_world_camera_at,
                            const Mat4d& T_camera_color, double color_start_dt, const TimingSpec& spec,
                            const RenderOptions& options, Frame& out, Frame& scratch) {
  const int samples = std::max(spec.blur_samples, 1);
  const bool rolling = spec.line_delay_s != 0.0;
  std::vector<Mat4d> rows(rolling ? static_cast<std::size_t>(k.height) : 1);
  for (int j = 0; j < samples; ++j) {
    const double dt_sample = (j + 0.5) / samples * spec.exposure_s;
    for (std::size_t v = 0; v < rows.size(); ++v)
      rows[v] = T_world_camera_at(color_start_dt + static_cast<double>(v) * spec.line_delay_s + dt_sample) * T_camera_color;
    Frame& target = j == 0 ? out : scratch;
    caster.render_rows(k, rows, options, target);
    if (j == 0) continue;
    for (std::size_t i = 0; i < out.color.size(); ++i) out.color[i] += scratch.color[i];
  }
  if (samples == 1) return;
  const float scale = 1.0f / static_cast<float>(samples);
  for (Vec3f& c : out.color) c *= scale;
}

ColorRender timed_color_render(const RayCaster& caster, const PinholeIntrinsics& k, const Rig& rig, std::size_t view,
                               double color_start_dt, const TimingSpec& spec) {
  if (!rig.timed()) throw Error("timing: the rig has no trajectory in time (--rig path with --fps or --speed, or a TUM file)");
  auto scratch = std::make_shared<Frame>();
  return [&caster, &k, &rig, view, color_start_dt, spec, scratch](const Mat4d& T_camera_color, const RenderOptions& options,
                                                                   Frame& out) {
    const PoseAtTime at = [&rig, view](double dt) { return rig.T_world_camera_at(view, dt); };
    render_color_over_time(caster, k, at, T_camera_color, color_start_dt, spec, options, out, *scratch);
  };
}

}  // namespace synthreg
