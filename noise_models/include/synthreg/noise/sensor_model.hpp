#pragma once
// One interface for every sensor model. A model receives the exact frame, the ray caster (it
// may cast its own rays: projector rays, sub-pixel rays) and the keys of the random generator,
// and returns the measurement with a validity mask. A model is a pure function of its inputs:
// the same frame, view and seed give the same measurement on any thread count.
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/frame.hpp"
#include "synthreg/params.hpp"
#include "synthreg/raycaster.hpp"

namespace synthreg {

/// Renders the image of a colour camera placed at T_camera_color in the depth camera's frame,
/// with `options`, into `out` (its colour buffer). Given to a model when the colour camera moves
/// in time (rolling shutter, motion blur, colour-depth offset: generator/timing.hpp); a model
/// with its own colour camera then calls it instead of RayCaster::render.
using ColorRender = std::function<void(const Mat4d& T_camera_color, const RenderOptions& options, Frame& out)>;

struct SensorContext {
  const RayCaster& caster;
  const PinholeIntrinsics& intrinsics;
  Mat4d T_world_camera;
  std::uint64_t seed = 0;
  std::uint32_t view = 0;
  /// How the exact frame was rendered; a model that renders again (an offset colour camera)
  /// uses the same shading so its colours match the frame's.
  RenderOptions render{};
  /// Set when the colour camera moves in time (see ColorRender); nullptr: render it with `caster`.
  const ColorRender* color_render = nullptr;
};

struct Measurement {
  std::vector<float> depth;          ///< z-depth in metres, 0 where invalid
  std::vector<std::uint8_t> valid;   ///< 1 = measured
  std::vector<Vec3f> color;          ///< linear RGB as the colour camera sees it
};

class SensorModel {
 public:
  virtual ~SensorModel() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  /// Every parameter with its value, as written to dataset.json.
  [[nodiscard]] virtual nlohmann::json parameters() const = 0;
  [[nodiscard]] virtual Measurement measure(const Frame& exact, const SensorContext& context) const = 0;
};

using SensorParams = KeyValues;

/// Creates a model by name (`ideal`, `gaussian`) with `key=value` overrides of its preset.
/// Throws synthreg::Error for an unknown model, an unknown key or a bad value.
[[nodiscard]] std::unique_ptr<SensorModel> make_sensor_model(const std::string& name, const SensorParams& params = {});
[[nodiscard]] std::vector<std::string> sensor_model_names();

}  // namespace synthreg
