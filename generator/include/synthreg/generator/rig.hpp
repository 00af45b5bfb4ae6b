#pragma once
// Camera rigs: where the views are. Every pose is camera-to-world (T_world_camera), OpenCV
// camera axes, world +Y up (the glTF convention).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/camera.hpp"
#include "synthreg/raycaster.hpp"

namespace synthreg {

struct RigSpec {
  std::string kind = "ring";     ///< ring | sphere | path | file
  int views = 8;
  double radius = 0.0;           ///< 0 = chosen so the scene fills the view (and cameras stay inside an enclosure)
  double height = 0.0;           ///< ring/path camera height above the box centre; NaN-free, 0 = automatic
  bool height_given = false;
  double arc_deg = 360.0;        ///< path: the arc of the circle the trajectory follows
  std::filesystem::path file;    ///< file: TUM (.txt) or Redwood (.log) camera-to-world poses
  /// path: views per second (--fps); view i is at t_i = i / fps. 0 = no time (timestamps are
  /// the view index). At most one of fps and speed.
  double fps = 0.0;
  /// path: mean speed along the nominal arc, m/s (--speed): fps = speed (views - 1) / (radius arc).
  double speed = 0.0;
};

struct Rig {
  std::vector<Mat4d> T_world_camera;
  nlohmann::json description;  ///< kind and the resolved parameters, for dataset.json
  /// A continuous trajectory (the path rig with --fps or --speed; else 0 and empty): the camera
  /// pose at frame time tau = t · fps, the same function the views are taken from, so
  /// T_world_camera_at_frame(i) == T_world_camera[i] exactly.
  double fps = 0.0;
  std::function<Mat4d(double tau)> T_world_camera_at_frame;

  [[nodiscard]] bool timed() const { return fps > 0.0 && static_cast<bool>(T_world_camera_at_frame); }
  /// The pose dt seconds after view i's instant (dt may be negative). Needs timed().
  [[nodiscard]] Mat4d T_world_camera_at(std::size_t view, double dt) const {
    return T_world_camera_at_frame(static_cast<double>(view) + dt * fps);
  }
};

/// --fps and --speed: finite, >= 0, not both, and only for the path rig; else synthreg::Error.
void check_rig_time(const RigSpec& spec);

/// Resolves a rig against a scene. Automatic radius: the distance at which the scene's bounding
/// sphere fills the smaller field of view; when at least 3/4 of the rays from the box centre
/// toward the cameras hit the front faces of an enclosing surface (a room whose walls face
/// inward) closer than that, the cameras move inside, to 60 % of the nearest such distance.
/// The path rig with fps or speed is timed (Rig::timed); fps or speed on another rig is an
/// error. Throws synthreg::Error on bad parameters or an unreadable pose file.
[[nodiscard]] Rig make_rig(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& intrinsics,
                           std::uint64_t seed);

}  // namespace synthreg
