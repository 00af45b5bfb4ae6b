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
  /// file: a TUM file's timestamps are the views' instants (seconds) and the pose between them is
  /// interpolated (interpolate_poses). synthgen sets it when a colour time option is given.
  bool file_times = false;
};

/// The pose of view `view`'s camera dt seconds after the view's instant (dt may be negative).
using PoseAfterView = std::function<Mat4d(std::size_t view, double dt)>;

struct Rig {
  std::vector<Mat4d> T_world_camera;
  nlohmann::json description;  ///< kind and the resolved parameters, for dataset.json
  /// A trajectory in time (the path rig with --fps or --speed, a TUM file rig with file_times;
  /// else empty): each view's instant in seconds, the views per second (a file: 1 / its
  /// shortest spacing), and the pose at any instant. T_world_camera_at(i, 0) == T_world_camera[i]
  /// exactly: the path's views and instants come from one function of the frame time t · fps.
  std::vector<double> t_view;
  double fps = 0.0;
  PoseAfterView T_world_camera_after;

  [[nodiscard]] bool timed() const { return !t_view.empty() && static_cast<bool>(T_world_camera_after); }
  /// The pose dt seconds after view i's instant. Needs timed().
  [[nodiscard]] Mat4d T_world_camera_at(std::size_t view, double dt) const { return T_world_camera_after(view, dt); }
};

/// --fps and --speed: finite, >= 0, not both, and only for the path rig; file_times only for a
/// TUM (.txt) file rig; else synthreg::Error.
void check_rig_time(const RigSpec& spec);
/// Whether the rig will be timed (Rig::timed): path with fps or speed, a TUM file with file_times.
[[nodiscard]] bool rig_has_time(const RigSpec& spec);

/// Poses between stamped views: linear in position and spherical-linear in rotation (Shoemake
/// 1985, "Animating rotation with quaternion curves", SIGGRAPH) between the two views around
/// t_view[i] + dt, held at the first and last pose outside them; dt = 0 gives the view's pose
/// exactly. Needs >= 2 strictly increasing stamps (synthreg::Error naming `where`).
[[nodiscard]] PoseAfterView interpolate_poses(std::vector<double> t_view, std::vector<Mat4d> T_world_camera,
                                              const std::string& where);

/// Resolves a rig against a scene. Automatic radius: the distance at which the scene's bounding
/// sphere fills the smaller field of view; when at least 3/4 of the rays from the box centre
/// toward the cameras hit the front faces of an enclosing surface (a room whose walls face
/// inward) closer than that, the cameras move inside, to 60 % of the nearest such distance.
/// The path rig with fps or speed is timed (Rig::timed), and a TUM file rig with file_times;
/// fps or speed on another rig is an error. Throws synthreg::Error on bad parameters or an unreadable pose file.
[[nodiscard]] Rig make_rig(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& intrinsics,
                           std::uint64_t seed);

}  // namespace synthreg
