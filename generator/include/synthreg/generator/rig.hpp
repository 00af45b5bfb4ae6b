#pragma once
// Camera rigs: where the views are. Every pose is camera-to-world (T_world_camera), OpenCV
// camera axes, world +Y up (the glTF convention).
#include <cstdint>
#include <filesystem>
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
};

struct Rig {
  std::vector<Mat4d> T_world_camera;
  nlohmann::json description;  ///< kind and the resolved parameters, for dataset.json
};

/// Resolves a rig against a scene. Automatic radius: the distance at which the scene's bounding
/// sphere fills the smaller field of view; when at least 3/4 of the rays from the box centre
/// toward the cameras hit the front faces of an enclosing surface (a room whose walls face
/// inward) closer than that, the cameras move inside, to 60 % of the nearest such distance. Throws synthreg::Error on bad parameters or an unreadable pose file.
[[nodiscard]] Rig make_rig(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& intrinsics,
                           std::uint64_t seed);

}  // namespace synthreg
