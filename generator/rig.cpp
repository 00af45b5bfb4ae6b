#include "synthreg/generator/rig.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/rng.hpp"

namespace synthreg {

namespace {

constexpr double kPi = std::numbers::pi;
const Vec3d kUp(0.0, 1.0, 0.0);

struct Frame3 {
  Vec3d center;
  double bounding_radius;
};

Frame3 scene_frame(const Scene& scene) {
  const Aabb box = scene.bounds();
  if (box.empty()) throw Error("rig: the scene is empty");
  return {box.center(), std::max(0.5 * box.extent().norm(), 1e-3)};
}

double fit_distance(double bounding_radius, const PinholeIntrinsics& k) {
  const double half_fov = std::min(std::atan2(0.5 * k.width, k.fx), std::atan2(0.5 * k.height, k.fy));
  return bounding_radius / std::sin(half_fov);
}

// Shrinks `radius` so that every camera direction (unit vectors from the centre) stays inside
// whatever encloses the centre: 60 % of the nearest enclosing hit.
double enclosure_radius(const RayCaster& caster, const Vec3d& center, const std::vector<Vec3d>& directions, double radius) {
  std::vector<WorldRay> rays;
  for (const Vec3d& d : directions) rays.push_back({center, d, 0.0, radius});
  std::vector<WorldHit> hits(rays.size());
  caster.intersect(rays, hits);
  double nearest = radius;
  int enclosed = 0;
  // An enclosure shows its front faces to the centre (a room's walls face inward); the inside
  // of a closed object shows back faces, and then the cameras stay outside.
  for (const WorldHit& h : hits)
    if (h.hit() && h.front_face) {
      ++enclosed;
      nearest = std::min(nearest, h.t);
    }
  // Only an enclosure if most directions are blocked; a single object in the way is not one.
  if (enclosed * 4 < static_cast<int>(hits.size()) * 3) return radius;
  return std::max(0.6 * nearest, 0.05);
}

std::vector<Mat4d> ring(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& k, nlohmann::json& desc) {
  const Frame3 f = scene_frame(caster.scene());
  const double extent_y = caster.scene().bounds().extent().y();
  const double height = spec.height_given ? spec.height : 0.25 * extent_y;
  std::vector<Vec3d> dirs;
  for (int i = 0; i < spec.views; ++i) {
    const double a = 2.0 * kPi * i / spec.views;
    dirs.emplace_back(std::cos(a), 0.0, std::sin(a));
  }
  double radius = spec.radius;
  bool inside = false;
  if (radius <= 0.0) {
    radius = fit_distance(f.bounding_radius, k);
    const double r = enclosure_radius(caster, f.center + Vec3d(0, height, 0), dirs, radius);
    inside = r < radius;
    radius = r;
  }
  std::vector<Mat4d> poses;
  for (const Vec3d& d : dirs) {
    const Vec3d eye = f.center + radius * d + Vec3d(0, height, 0);
    poses.push_back(look_at(eye, f.center, kUp));
  }
  desc["radius"] = radius;
  desc["height"] = height;
  desc["center"] = {f.center.x(), f.center.y(), f.center.z()};
  desc["inside_enclosure"] = inside;
  return poses;
}

std::vector<Mat4d> sphere(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& k, nlohmann::json& desc) {
  const Frame3 f = scene_frame(caster.scene());
  // Fibonacci lattice (González 2010): near-uniform directions for any count.
  std::vector<Vec3d> dirs;
  const double golden = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < spec.views; ++i) {
    const double y = 1.0 - 2.0 * (i + 0.5) / spec.views;
    const double r = std::sqrt(std::max(0.0, 1.0 - y * y));
    dirs.emplace_back(r * std::cos(golden * i), y, r * std::sin(golden * i));
  }
  double radius = spec.radius;
  if (radius <= 0.0) radius = enclosure_radius(caster, f.center, dirs, fit_distance(f.bounding_radius, k));
  std::vector<Mat4d> poses;
  for (const Vec3d& d : dirs) poses.push_back(look_at(f.center + radius * d, f.center, kUp));
  desc["radius"] = radius;
  desc["center"] = {f.center.x(), f.center.y(), f.center.z()};
  return poses;
}

// A hand-held-like path: an arc around the scene with low-frequency wobble in radius, height
// and gaze, seeded so that it is reproducible. The wobble is a sum of three sines per channel
// with seeded phases, so position and orientation are smooth in the frame time tau (view i at
// tau = i): the views and every instant between them come from this one function.
std::function<Mat4d(double)> path_trajectory(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& k,
                                             std::uint64_t seed, nlohmann::json& desc) {
  RigSpec ring_spec = spec;
  nlohmann::json ring_desc;
  ring_spec.views = 16;
  (void)ring(ring_spec, caster, k, ring_desc);
  const double radius = ring_desc["radius"].get<double>();
  const double height = ring_desc["height"].get<double>();
  const Frame3 f = scene_frame(caster.scene());
  const KeyedRng rng(seed, 0, RngStream::kRig);
  const auto wobble = [rng](int channel, double s) {
    double w = 0.0;
    for (int h = 1; h <= 3; ++h)
      w += std::sin(2.0 * kPi * (h * s + rng.uniform(static_cast<std::uint64_t>(channel), static_cast<std::uint32_t>(h)))) / h;
    return w / 1.8333;  // normalised so |w| <= 1
  };
  desc["radius"] = radius;
  desc["height"] = height;
  desc["arc_deg"] = spec.arc_deg;
  const double arc = spec.arc_deg * kPi / 180.0;
  const int views = spec.views;
  return [=](double tau) {
    const double s = views > 1 ? tau / (views - 1) : 0.0;
    const double a = arc * s;
    const double r = radius * (1.0 + 0.1 * wobble(0, s));
    const Vec3d eye = f.center + Vec3d(r * std::cos(a), height + 0.05 * f.bounding_radius * wobble(1, s), r * std::sin(a));
    const Vec3d gaze = f.center + 0.1 * f.bounding_radius * Vec3d(wobble(2, s), wobble(3, s), wobble(4, s));
    return look_at(eye, gaze, kUp);
  };
}

// --fps or --speed (RigSpec) as views per second: speed over the nominal arc length radius · arc.
double path_fps(const RigSpec& spec, const nlohmann::json& desc) {
  if (spec.speed == 0.0) return spec.fps;
  const double length = desc["radius"].get<double>() * std::abs(spec.arc_deg) * kPi / 180.0;
  if (spec.views < 2 || !(length > 0.0))
    throw Error("rig: --speed needs a path of at least 2 views along a non-zero arc (--views, --arc)");
  return spec.speed * (spec.views - 1) / length;
}

std::vector<Mat4d> from_file(const RigSpec& spec, Rig& rig) {
  if (spec.file.empty()) throw Error("rig 'file' needs a pose file (--poses)");
  rig.description["file"] = spec.file.string();
  if (spec.file.extension() == ".log") return read_log(spec.file);
  std::vector<Mat4d> poses;
  std::vector<double> stamps;
  for (const StampedPose& p : read_tum(spec.file)) {
    poses.push_back(p.T_world_camera);
    stamps.push_back(p.stamp);
  }
  if (!spec.file_times) return poses;
  rig.T_world_camera_after = interpolate_poses(stamps, poses, spec.file.string());
  double spacing = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < stamps.size(); ++i) spacing = std::min(spacing, stamps[i] - stamps[i - 1]);
  rig.fps = 1.0 / spacing;
  rig.t_view = std::move(stamps);
  rig.description["fps"] = rig.fps;
  rig.description["time"] = "view i at the file's timestamp; between them interpolated (slerp), held outside; fps = 1 / the "
                            "shortest spacing";
  return poses;
}

// The path rig in time: view i at t_i = i / fps, the pose at any instant from the same function.
void time_path(const RigSpec& spec, std::function<Mat4d(double)> at_frame, Rig& rig) {
  const double fps = path_fps(spec, rig.description);
  rig.fps = fps;
  for (int i = 0; i < spec.views; ++i) rig.t_view.push_back(static_cast<double>(i) / fps);
  rig.T_world_camera_after = [at_frame = std::move(at_frame), fps](std::size_t view, double dt) {
    return at_frame(static_cast<double>(view) + dt * fps);
  };
  rig.description["fps"] = fps;
  rig.description["time"] = "view i at t_i = i / fps s; the pose at any t is the same function at tau = t fps";
  if (spec.speed > 0) rig.description["speed_m_s"] = spec.speed;
}

}  // namespace

void check_rig_time(const RigSpec& spec) {
  if (!std::isfinite(spec.fps) || spec.fps < 0) throw Error("rig: --fps must be a finite number > 0 (views per second)");
  if (!std::isfinite(spec.speed) || spec.speed < 0) throw Error("rig: --speed must be a finite number > 0 (m/s)");
  if (spec.fps > 0 && spec.speed > 0) throw Error("rig: give --fps or --speed, not both");
  if ((spec.fps > 0 || spec.speed > 0) && spec.kind != "path")
    throw Error("rig: --fps and --speed need --rig path (a continuous trajectory); the " + spec.kind + " rig has none" +
                (spec.kind == "file" ? " (a TUM file's own timestamps are used for the colour camera's time options)" : ""));
  if (spec.file_times && (spec.kind != "file" || spec.file.extension() == ".log"))
    throw Error("rig: time from a pose file needs --rig file with a TUM (.txt) file; a .log has no timestamps");
}

bool rig_has_time(const RigSpec& spec) {
  return spec.fps > 0 || spec.speed > 0 || (spec.file_times && spec.kind == "file" && spec.file.extension() != ".log");
}

PoseAfterView interpolate_poses(std::vector<double> t_view, std::vector<Mat4d> T_world_camera, const std::string& where) {
  if (t_view.size() != T_world_camera.size() || t_view.size() < 2)
    throw Error(where + ": time between poses needs at least 2 stamped poses");
  for (std::size_t i = 1; i < t_view.size(); ++i)
    if (!(t_view[i] > t_view[i - 1]))
      throw Error(where + ": line of pose " + std::to_string(i) + ": timestamps must increase to interpolate between poses");
  return [t = std::move(t_view), T = std::move(T_world_camera)](std::size_t view, double dt) {
    if (dt == 0.0) return T[view];
    const double at = t[view] + dt;
    if (at <= t.front()) return T.front();
    if (at >= t.back()) return T.back();
    const auto k = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), at) - t.begin()) - 1;
    const double alpha = (at - t[k]) / (t[k + 1] - t[k]);
    const Eigen::Quaterniond q0(Mat3d(T[k].topLeftCorner<3, 3>())), q1(Mat3d(T[k + 1].topLeftCorner<3, 3>()));
    const Vec3d p = (1.0 - alpha) * T[k].topRightCorner<3, 1>() + alpha * T[k + 1].topRightCorner<3, 1>();
    return make_pose(q0.slerp(alpha, q1).toRotationMatrix(), p);
  };
}


Rig make_rig(const RigSpec& spec, const RayCaster& caster, const PinholeIntrinsics& k, std::uint64_t seed) {
  if (spec.kind != "file" && (spec.views < 1 || spec.views > 100000))
    throw Error("rig: --views must be between 1 and 100000 (got " + std::to_string(spec.views) + ")");
  if (!std::isfinite(spec.radius) || spec.radius < 0) throw Error("rig: --rig-radius must be a finite number >= 0");
  if (!std::isfinite(spec.height)) throw Error("rig: --rig-height must be finite");
  check_rig_time(spec);
  Rig rig;
  rig.description["kind"] = spec.kind;
  if (spec.kind == "ring")
    rig.T_world_camera = ring(spec, caster, k, rig.description);
  else if (spec.kind == "sphere")
    rig.T_world_camera = sphere(spec, caster, k, rig.description);
  else if (spec.kind == "path") {
    const auto at_frame = path_trajectory(spec, caster, k, seed, rig.description);
    for (int i = 0; i < spec.views; ++i) rig.T_world_camera.push_back(at_frame(static_cast<double>(i)));
    if (spec.fps > 0 || spec.speed > 0) time_path(spec, at_frame, rig);
  } else if (spec.kind == "file")
    rig.T_world_camera = from_file(spec, rig);
  else
    throw Error("unknown rig '" + spec.kind + "' (known: ring, sphere, path, file)");
  if (rig.T_world_camera.empty()) throw Error("rig: no poses");
  rig.description["views"] = rig.T_world_camera.size();
  return rig;
}

}  // namespace synthreg
