#include "synthreg/generator/generate.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <optional>
#include <utility>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "synthreg/color.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/generator/overlap.hpp"
#include "synthreg/generator/shard.hpp"
#include "synthreg/generator/undistort.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/noise/lidar.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/pbr.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/scan_ply.hpp"
#include "synthreg/sha256.hpp"
#include "synthreg/shard.hpp"

#include "dataset_writer.hpp"

#ifndef SYNTHREG_VERSION
#define SYNTHREG_VERSION "unknown"
#endif

namespace synthreg {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

using detail::FolderGuard;
using detail::sibling;
using detail::view_file;
using detail::view_name;

// Exact scan points of a shard, raw float32 (kShardExactFolder): what the merge's overlap pass reads.
void write_exact_points(const fs::path& path, const std::vector<Vec3f>& points) {
  std::string bytes(points.size() * 3 * sizeof(float), '\0');
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const float v = points[i][c];
      std::memcpy(&bytes[(3 * i + static_cast<std::size_t>(c)) * sizeof(float)], &v, sizeof(float));
    }
  check_interrupted();
  write_file_checked(path, bytes);
}

// --problems-from as read once at the start: the bytes that were checked are the bytes a shard carries.
std::string read_problems_from(const fs::path& from) {
  std::ifstream in(from, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in || in.bad()) throw Error(from.string() + ": cannot read");
  return bytes.str();
}

// The problem list travels with every shard, so merge needs no file outside the shards.
void copy_problems_from(const std::string& bytes, const fs::path& dir, ShardManifest& shard) {
  check_interrupted();
  write_file_checked(dir / kShardProblemsFile, bytes);
  shard.problems_from_sha256 = sha256_text(bytes);
}

struct ScanStats {
  std::size_t points = 0, beams = 0;
  double range_min = 0.0, range_max = 0.0;
  Vec3d centroid_sensor = Vec3d::Zero();
};

// Every file written is also a safe point for an interruption (SIGINT / SIGTERM).
void write_text(const fs::path& path, const std::string& text) {
  check_interrupted();
  write_file_checked(path, text);
}

struct ViewStats {
  std::optional<ColorExposure> color_exposure;  // a colour camera other than ideal
  double valid_fraction = 0.0;
  double gt_valid_fraction = 0.0;
  double depth_min = 0.0, depth_max = 0.0;
  std::size_t points = 0;
  std::size_t png_unrepresentable = 0;  // valid, but outside the 16-bit PNG's 1..65535 mm
  std::optional<std::pair<double, double>> time;  // a timed rig: the depth and colour instants, seconds
};

ViewStats view_stats(const CapturedView& v) {
  ViewStats s;
  std::size_t valid = 0, gt_valid = 0;
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (std::size_t i = 0; i < v.exact.size(); ++i) {
    if (v.exact.depth[i] > 0.f) ++gt_valid;
    if (!v.measured.valid[i]) continue;
    ++valid;
    const double mm = std::round(double(v.measured.depth[i]) * kDepthPngScale);
    if (mm < 1.0 || mm > 65535.0) ++s.png_unrepresentable;
    lo = std::min(lo, double(v.measured.depth[i]));
    hi = std::max(hi, double(v.measured.depth[i]));
  }
  const auto n = static_cast<double>(std::max<std::size_t>(v.exact.size(), 1));
  s.valid_fraction = static_cast<double>(valid) / n;
  s.gt_valid_fraction = static_cast<double>(gt_valid) / n;
  s.depth_min = valid ? lo : 0.0;
  s.depth_max = hi;
  s.points = valid;
  if (!v.exact_color.empty()) s.color_exposure = v.color_camera.exposure;
  return s;
}

// The optional view files (kOptionalViewFiles) a run writes.
std::vector<std::string> optional_view_files(const GenerateOptions& opt) {
  std::vector<std::string> keys;
  if (opt.undistort) keys.insert(keys.end(), {"undistorted_rgb", "undistorted_depth"});
  if (opt.color_camera != "ideal") keys.emplace_back("gt_color");
  if (opt.color_raw) keys.emplace_back("raw");
  return keys;
}

// One view's image and cloud files. Pure function of the view: safe to run views in parallel.
// `undistort` (--undistort) adds the view's rectified colour and depth.
void write_view_files(const fs::path& dir, std::size_t index, const PinholeIntrinsics& k, const CapturedView& v,
                      const UndistortMap* undistort, bool color_raw) {
  check_interrupted();
  const int w = k.width, h = k.height;
  const std::size_t n = k.pixel_count();

  std::vector<std::uint8_t> rgb(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) rgb[3 * i + static_cast<std::size_t>(c)] = linear_to_srgb8(v.measured.color[i][c]);
  write_png_u8(dir / view_file("rgb", index), w, h, 3, rgb);

  std::vector<std::uint16_t> depth_mm(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!v.measured.valid[i]) continue;
    const double mm = std::round(double(v.measured.depth[i]) * kDepthPngScale);
    depth_mm[i] = (mm >= 1.0 && mm <= 65535.0) ? static_cast<std::uint16_t>(mm) : 0;  // beyond 65.535 m: no measurement
  }
  write_png_u16(dir / view_file("depth", index), w, h, 1, depth_mm);
  if (undistort) {
    write_png_u8(dir / view_file("undistorted_rgb", index), w, h, 3, undistort_bilinear(*undistort, rgb, 3));
    write_png_u16(dir / view_file("undistorted_depth", index), w, h, 1, undistort_nearest(*undistort, depth_mm));
  }

  write_exr(dir / view_file("gt_depth", index), w, h, {"Y"}, v.exact.depth);
  write_exr(dir / view_file("gt_range", index), w, h, {"Y"}, v.exact.range);
  std::vector<float> normals(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) normals[3 * i + static_cast<std::size_t>(c)] = v.exact.normal[i][c];
  write_exr(dir / view_file("gt_normal", index), w, h, {"R", "G", "B"}, normals);
  write_png_u16(dir / view_file("gt_instance", index), w, h, 1, v.exact.instance);
  if (!v.exact_color.empty()) {
    std::vector<float> linear(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) linear[3 * i + static_cast<std::size_t>(c)] = v.exact_color[i][c];
    write_exr(dir / view_file("gt_color", index), w, h, {"R", "G", "B"}, linear);
  }
  if (color_raw) write_png_u16(dir / view_file("raw", index), w, h, v.color_camera.raw_channels, v.color_camera.raw);
  write_ply(dir / view_file("cloud", index), measurement_cloud(k, v));
}

std::string pose_row(const Mat4d& T) {
  std::string s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) s.append(",").append(exact_number(T(r, c)));
  return s;
}

using detail::move_into_place;

}  // namespace

// The manifest fields every dataset shares: format, tool, command line and scene.
nlohmann::json manifest_head(const GenerateOptions& opt, const Scene& scene, const fs::path& scene_path,
                             const std::string& scene_sha) {
  nlohmann::json manifest;
  manifest["format"] = "synthreg-dataset";
  manifest["format_version"] = kDatasetFormatVersion;
  manifest["tool"] = "synthgen";
  manifest["tool_version"] = SYNTHREG_VERSION;
  manifest["command_line"] = opt.command_line;
  const Aabb box = scene.bounds();
  manifest["scene"] = {{"path", scene_path.string()},
                       {"sha256", scene_sha},
                       {"triangles", scene.triangle_count()},
                       {"meshes", scene.meshes.size()},
                       {"instances", scene.instance_names},
                       {"bounds_min", {box.lo.x(), box.lo.y(), box.lo.z()}},
                       {"bounds_max", {box.hi.x(), box.hi.y(), box.hi.z()}},
                       {"allow_missing_textures", opt.load.allow_missing_textures},
                       {"warnings", scene.warnings}};
  // Only when lifted, so that every dataset written under the rule keeps its bytes.
  if (opt.load.allow_outside_references) manifest["scene"]["allow_outside_references"] = true;
  return manifest;
}

nlohmann::json problems_json(const ProblemSpec& ps, std::size_t count) {
  return {{"file", "problems.csv"},
                          {"count", count},
                          {"protocol", ps.from.empty() ? ps.protocol : "file"},
                          {"from", ps.from.string()},
                          {"min_overlap", ps.min_overlap},
                          {"max_overlap", ps.max_overlap},
                          {"perturbations", ps.perturbations},
                          {"translation_m", {ps.t_lo, ps.t_hi}},
                          {"rotation_deg", {ps.rot_lo_deg, ps.rot_hi_deg}},
                          {"grid_rotation_deg", ps.grid_rot_deg},
                          {"grid_translation_m", ps.grid_trans_m},
                          {"rng", "KeyedRng(seed, view 0, stream kProblems) at the problem id"}};
}

fs::path default_scene_path() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("SYNTHREG_SCENE_DIR")) candidates.emplace_back(fs::path(env) / "room.gltf");
#ifdef SYNTHREG_BUILD_SCENE_DIR
  candidates.emplace_back(fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf");
#endif
#ifdef SYNTHREG_INSTALL_SCENE_DIR
  candidates.emplace_back(fs::path(SYNTHREG_INSTALL_SCENE_DIR) / "room.gltf");
#endif
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.emplace_back(exe.parent_path().parent_path() / "share" / "synthreg" / "scenes" / "room.gltf");
  std::string tried;
  for (const fs::path& c : candidates) {
    if (fs::is_regular_file(c, ec)) return c;
    tried += (tried.empty() ? "" : ", ") + c.string();
  }
  throw Error("the bundled default scene room.gltf was not found (looked in: " + tried +
              "); build the synthreg_scenes target or set SYNTHREG_SCENE_DIR");
}

CapturedView capture_view(const RayCaster& caster, const SensorModel& sensor, const PinholeIntrinsics& k,
                          const Mat4d& T_world_camera, const RenderOptions& render, std::uint64_t seed, std::uint32_t view) {
  CapturedView v;
  capture_view(caster, sensor, k, T_world_camera, render, seed, view, v);
  return v;
}

void capture_view(const RayCaster& caster, const SensorModel& sensor, const PinholeIntrinsics& k, const Mat4d& T_world_camera,
                  const RenderOptions& render, std::uint64_t seed, std::uint32_t view, CapturedView& v,
                  const ColorCamera* camera, const ColorRender* color_render) {
  v.T_world_camera = T_world_camera;
  caster.render(k, T_world_camera, render, v.exact);
  SensorContext context{caster, k, T_world_camera, seed, view, render};
  bool sensor_rendered_color = false;
  const ColorRender tracked = [&](const Mat4d& T_camera_color, const RenderOptions& options, Frame& out) {
    sensor_rendered_color = true;
    (*color_render)(T_camera_color, options, out);
  };
  if (color_render) context.color_render = &tracked;
  v.measured = sensor.measure(v.exact, context);
  if (color_render && !sensor_rendered_color && v.measured.color.size() == v.exact.size()) {
    RenderOptions options = render;
    options.buffers = RenderBuffers::kColor;  // the exact frame's colour, at the colour camera's instants
    Frame timed;
    (*color_render)(Mat4d::Identity(), options, timed);
    v.measured.color = std::move(timed.color);
  }
  if (v.measured.depth.size() != v.exact.size() || v.measured.valid.size() != v.exact.size() ||
      v.measured.color.size() != v.exact.size())
    throw Error("sensor '" + sensor.name() + "' returned buffers of the wrong size");
  v.exact_color.clear();
  v.color_camera = ColorImage{};
  if (!camera || camera->is_ideal()) return;
  // With the caster's thread count, as the sensor models run.
  tbb::task_arena arena(caster.threads() > 0 ? caster.threads() : int{tbb::task_arena::automatic});
  arena.execute([&] { v.color_camera = camera->capture(v.measured.color, k, seed, view); });
  v.exact_color = std::move(v.measured.color);
  v.measured.color = std::move(v.color_camera.color);
}

PointCloud measurement_cloud(const PinholeIntrinsics& k, const CapturedView& v) {
  PointCloud cloud;
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  const auto n = static_cast<std::size_t>(std::count(v.measured.valid.begin(), v.measured.valid.end(), std::uint8_t{1}));
  cloud.points.reserve(n);
  cloud.normals.reserve(n);
  cloud.colors.reserve(n);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const std::size_t i = v.exact.index(x, y);
      if (!v.measured.valid[i]) continue;
      cloud.points.push_back(((*rays)(x, y) * double(v.measured.depth[i])).cast<float>());
      cloud.normals.push_back(v.exact.normal[i]);
      const Vec3f& c = v.measured.color[i];
      cloud.colors.push_back({linear_to_srgb8(c.x()), linear_to_srgb8(c.y()), linear_to_srgb8(c.z())});
    }
  return cloud;
}

namespace {

// Scan datasets (LiDAR / TLS, docs/dataset_format.md "Scans"): scan/NNNNNN.ply per station
// instead of the image folders; poses are T_world_sensor; overlap by nearest exact points.
GenerateSummary generate_scans(const GenerateOptions& opt, const Scene& scene, const fs::path& scene_path,
                               const std::string& scene_sha, const RayCaster& caster, std::vector<Problem> problems,
                               const std::string& problems_from_bytes, const fs::path& target, GenerateSummary summary,
                               Clock::time_point t_start) {
  if (!is_scan_model(opt.sensor))
    throw Error("--cross-sensor needs a scan --sensor (" + std::string("vlp16, hdl64, tls") + "), not '" + opt.sensor + "'");
  const bool cross = !opt.cross_sensor.empty();
  if (cross && !is_scan_model(opt.cross_sensor))
    throw Error("--cross-sensor '" + opt.cross_sensor + "' is not a scan model (known: vlp16, hdl64, tls)");
  const auto primary = make_scan_model(opt.sensor, opt.sensor_params);
  const auto secondary = cross ? make_scan_model(opt.cross_sensor, opt.cross_sensor_params) : nullptr;
  RigSpec spec = opt.rig;
  if (cross) spec.views = 2 * opt.rig.views;
  // Scanners stand inside the scene, not where a camera would fit it in view: unless given,
  // the ring radius is a quarter of the smaller horizontal box extent, and the stations stand
  // 1.8 m (a vehicle roof / tripod) above the scene's lowest point.
  const Aabb bounds = scene.bounds();
  const bool auto_radius = spec.radius <= 0.0 && spec.kind != "file";
  if (auto_radius) spec.radius = 0.25 * std::min(bounds.hi.x() - bounds.lo.x(), bounds.hi.z() - bounds.lo.z());
  const bool auto_height = !spec.height_given && spec.kind != "file";
  if (auto_height) {
    spec.height = double(bounds.lo.y()) + 1.8 - 0.5 * (double(bounds.lo.y()) + double(bounds.hi.y()));
    spec.height_given = true;
  }
  Rig rig = make_rig(spec, caster, opt.intrinsics, opt.seed);
  if (auto_radius) rig.description["radius_rule"] = "scan default: 0.25 x the smaller horizontal extent of the scene box";
  if (auto_height) rig.description["height_rule"] = "scan default: 1.8 m above the scene box's lowest point";
  const std::size_t stations = rig.T_world_camera.size();
  const std::size_t per_sensor = cross ? stations / 2 : stations;
  const std::size_t n_views = cross ? 2 * per_sensor : stations;
  const bool sharded = opt.shard_count > 0;
  std::vector<std::size_t> mine;  // the views this run scans: all, or a shard's (docs/cluster.md)
  for (std::size_t i = 0; i < n_views; ++i)
    if (!sharded || i % static_cast<std::size_t>(opt.shard_count) == static_cast<std::size_t>(opt.shard_index)) mine.push_back(i);
  // View i: which model, which station. Cross: 0..n-1 the --sensor at even stations, n..2n-1
  // the --cross-sensor at odd ones, so the two sensors never share a station.
  std::vector<const ScanModel*> model_of(n_views);
  std::vector<Mat4d> T_world_sensor(n_views), T_world_sensor_end(n_views);
  if (!(opt.platform_speed >= 0.0 && opt.platform_speed <= 100.0)) throw Error("--platform-speed must be in [0, 100] m/s");
  const bool moving = opt.platform_speed > 0.0;
  for (std::size_t i = 0; i < n_views; ++i) {
    const bool second = cross && i >= per_sensor;
    const std::size_t station = cross ? 2 * (i % per_sensor) + (second ? 1 : 0) : i;
    model_of[i] = second ? secondary.get() : primary.get();
    T_world_sensor[i] = sensor_pose_from_camera(rig.T_world_camera[station]);
    T_world_sensor_end[i] = T_world_sensor[i];
    if (moving) {
      if (dynamic_cast<const SpinningLidar*>(model_of[i]) == nullptr)
        throw Error("--platform-speed needs a spinning LiDAR (vlp16, hdl64), not '" + model_of[i]->name() + "'");
      Mat4d drive = Mat4d::Identity();
      drive(0, 3) = opt.platform_speed * model_of[i]->scan_seconds();
      T_world_sensor_end[i] = T_world_sensor[i] * drive;
    }
  }

  std::error_code ec;
  const fs::path tmp = sibling(target, ".tmp-");
  fs::remove_all(tmp, ec);
  FolderGuard guard(tmp);
  fs::create_directories(tmp / "scan", ec);
  if (ec) throw Error((tmp / "scan").string() + ": cannot create folder: " + ec.message());
  if (sharded) fs::create_directories(tmp / kShardExactFolder, ec);
  if (ec) throw Error((tmp / kShardExactFolder).string() + ": cannot create folder: " + ec.message());

  // Scans one after another, each parallel over its beams; only exact world points are kept.
  std::vector<std::vector<Vec3f>> exact_world(n_views);
  std::vector<ScanStats> stats(n_views);
  for (std::size_t done = 0; done < mine.size(); ++done) {
    const std::size_t i = mine[done];
    check_interrupted();
    auto t0 = Clock::now();
    const ScanModel& model = *model_of[i];
    const auto view = static_cast<std::uint32_t>(i);
    const Scan scan = moving ? model.scan_moving(caster, T_world_sensor[i], T_world_sensor_end[i], opt.seed, view)
                             : model.scan(caster, T_world_sensor[i], opt.seed, view);
    summary.seconds_render += seconds_since(t0);
    t0 = Clock::now();
    write_scan_ply(tmp / view_file("scan", i), scan,
                   {"synthreg scan view " + std::to_string(i) + ", sensor " + model.name(),
                    "frame: sensor, x forward, y left, z up; pose T_world_sensor in groundtruth.txt",
                    "azimuth radians counter-clockwise from +x; time seconds since scan start; ranges metres"});
    ScanStats& st = stats[i];
    st.points = scan.points.size();
    st.beams = scan.beams;
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    Vec3d sum = Vec3d::Zero();
    const Mat4d T_sensor_world = rigid_inverse(T_world_sensor[i]);
    exact_world[i].reserve(scan.points.size());
    for (std::size_t j = 0; j < scan.points.size(); ++j) {
      // Moving: each point is in the sensor frame at its firing time.
      const Mat4d T = moving ? interpolate_pose(T_world_sensor[i], T_world_sensor_end[i],
                                                std::clamp(double(scan.points[j].time) / model.scan_seconds(), 0.0, 1.0))
                             : T_world_sensor[i];
      const Vec3d w = T.topLeftCorner<3, 3>() * scan.exact_point(j) + T.topRightCorner<3, 1>();
      sum += T_sensor_world.topLeftCorner<3, 3>() * w + T_sensor_world.topRightCorner<3, 1>();
      exact_world[i].push_back(w.cast<float>());
      lo = std::min(lo, double(scan.points[j].range));
      hi = std::max(hi, double(scan.points[j].range));
    }
    st.range_min = st.points ? lo : 0.0;
    st.range_max = hi;
    st.centroid_sensor = st.points ? Vec3d(sum / double(st.points)) : Vec3d::Zero();
    if (sharded) write_exact_points(tmp / view_file("exact_points", i), exact_world[i]);
    summary.seconds_write += seconds_since(t0);
    if (opt.progress) opt.progress(static_cast<int>(done + 1), static_cast<int>(mine.size()));
  }

  auto t0 = Clock::now();
  nlohmann::json manifest = manifest_head(opt, scene, scene_path, scene_sha);
  manifest["output"] = "scan";
  manifest["sensor"] = {{"model", primary->name()}, {"parameters", primary->parameters()}};
  if (cross)
    manifest["cross_sensor"] = {{"model", secondary->name()},
                                {"parameters", secondary->parameters()},
                                {"views", {per_sensor, n_views - 1}},
                                {"problems", "only between views of different sensors"}};
  manifest["platform"] = {{"speed_m_s", opt.platform_speed},
                          {"motion", moving ? "T_world_sensor at firing time t = interpolate_pose(T_world_sensor, T_world_sensor_end, "
                                              "t / scan_seconds): slerp + linear; points in the sensor frame at their firing time"
                                            : "static"}};
  manifest["seed"] = opt.seed;
  nlohmann::json rig_json = rig.description;
  rig_json["stations"] = "levelled rig camera poses: origin kept, sensor z = world +Y, sensor x = camera view direction projected";
  if (cross) rig_json["station_assignment"] = "view i < n: station 2i (--sensor); view n + i: station 2i + 1 (--cross-sensor)";
  manifest["rig"] = rig_json;
  manifest["scan_ply"] = {{"format", "binary_little_endian"},
                          {"properties", {"x", "y", "z", "intensity", "ring", "azimuth", "time", "range_gt", "range", "instance"}},
                          {"types", {"float", "float", "float", "float", "ushort", "float", "float", "float", "float", "ushort"}},
                          {"exact_point", "(x, y, z) * range_gt / range"}};
  manifest["conventions"] = {{"pose", "sensor-to-world T_world_sensor; sensor frame x forward, y left, z up (Velodyne)"},
                             {"azimuth", "radians in [0, 2pi), atan2(y, x), counter-clockwise from +x"},
                             {"time", "seconds since the start of the scan (beam firing time)"},
                             {"world", "scene file frame; glTF +Y up"},
                             {"units", "metres"}};
  nlohmann::json views = nlohmann::json::array();
  std::size_t points = 0, beams = 0;
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const std::size_t i : mine) {
    const ScanStats& st = stats[i];
    points += st.points;
    beams += st.beams;
    if (st.points) {
      lo = std::min(lo, st.range_min);
      hi = std::max(hi, st.range_max);
    }
    std::vector<double> pose;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) pose.push_back(T_world_sensor[i](r, c));
    std::vector<double> pose_end;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) pose_end.push_back(T_world_sensor_end[i](r, c));
    views.push_back({{"index", i},
                     {"sensor", model_of[i]->name()},
                     {"scan", view_file("scan", i)},
                     {"T_world_sensor", pose},
                     {"T_world_sensor_end", pose_end},
                     {"points", st.points},
                     {"beams", st.beams},
                     {"return_fraction", st.beams ? double(st.points) / double(st.beams) : 0.0},
                     {"range_min", st.range_min},
                     {"range_max", st.range_max}});
  }

  if (sharded) {
    ShardManifest shard;
    shard.index = static_cast<std::size_t>(opt.shard_index);
    shard.count = static_cast<std::size_t>(opt.shard_count);
    shard.dataset_views = n_views;
    shard.manifest = std::move(manifest);
    shard.problem_spec = detail::problem_spec_to_json(opt.problems);
    shard.views = std::move(views);
    shard.scan = {{"per_sensor", cross ? per_sensor : 0}, {"views", nlohmann::json::array()}};
    for (const std::size_t i : mine)
      shard.scan["views"].push_back({{"index", i},
                                     {"exact_points", view_file("exact_points", i)},
                                     {"angular_spacing", model_of[i]->angular_spacing()},
                                     {"centroid_sensor", {stats[i].centroid_sensor.x(), stats[i].centroid_sensor.y(), stats[i].centroid_sensor.z()}}});
    if (!opt.problems.from.empty()) copy_problems_from(problems_from_bytes, tmp, shard);
    write_shard_manifest(tmp, shard);
  } else {
    detail::ScanDatasetParts parts;
    parts.T_world_sensor = T_world_sensor;
    parts.exact_world = std::move(exact_world);
    for (std::size_t i = 0; i < n_views; ++i) {
      parts.angular_spacing.push_back(model_of[i]->angular_spacing());
      parts.centroid_sensor.push_back(stats[i].centroid_sensor);
    }
    parts.per_sensor = cross ? per_sensor : 0;
    parts.problems = opt.problems;
    parts.problems_from = std::move(problems);
    parts.seed = opt.seed;
    parts.manifest = std::move(manifest);
    parts.views = std::move(views);
    summary.problems = detail::write_scan_dataset_tail(tmp, std::move(parts), opt.threads);
  }
  summary.seconds_write += seconds_since(t0);

  check_interrupted();  // the last safe point: after the rename the dataset is complete
  move_into_place(tmp, target, opt.overwrite);
  guard.release();
  summary.output = target;
  summary.views = static_cast<int>(mine.size());
  summary.shard = sharded;
  summary.scan = true;
  summary.scan_points = points;
  summary.scan_return_fraction = beams ? double(points) / double(beams) : 0.0;
  summary.mean_valid_fraction = summary.scan_return_fraction;
  summary.min_depth = std::isfinite(lo) ? lo : 0.0;
  summary.max_depth = hi;
  summary.seconds_total = seconds_since(t_start);
  return summary;
}

}  // namespace


namespace detail {

void move_into_place(const fs::path& tmp, const fs::path& target, bool overwrite) {
  // Checked again here: a long run may find the folder changed since checked_target.
  check_output_folder(target, OutputFolder::dataset, overwrite);
  std::error_code ec;
  if (fs::exists(target, ec)) {
    const fs::path old = sibling(target, ".old-");
    fs::rename(target, old, ec);
    if (ec) throw Error(target.string() + ": cannot replace existing folder: " + ec.message());
    fs::rename(tmp, target, ec);
    if (ec) {
      fs::rename(old, target);
      throw Error(target.string() + ": cannot move the dataset into place: " + ec.message());
    }
    fs::remove_all(old, ec);
  } else {
    fs::rename(tmp, target, ec);
    if (ec) throw Error(target.string() + ": cannot move the dataset into place: " + ec.message());
  }
}

fs::path target_folder(const fs::path& output_folder) {
  const fs::path output = fs::absolute(output_folder).lexically_normal();
  return output.has_filename() ? output : output.parent_path();
}

fs::path checked_target(const fs::path& output_folder, bool overwrite) {
  const fs::path target = target_folder(output_folder);
  check_output_folder(target, OutputFolder::dataset, overwrite);
  std::error_code ec;
  if (!fs::is_directory(target.parent_path(), ec)) throw Error(target.string() + ": parent folder does not exist");
  return target;
}

void create_image_folders(const fs::path& dir, const std::vector<std::string>& optional) {
  std::error_code ec;
  std::vector<std::string> folders = {"rgb", "depth", "gt/depth", "gt/range", "gt/normal", "gt/instance", "cloud"};
  for (const std::string& key : optional) folders.push_back(fs::path(view_file(key, 0)).parent_path().generic_string());
  for (const std::string& sub : folders) {
    fs::create_directories(dir / sub, ec);
    if (ec) throw Error((dir / sub).string() + ": cannot create folder: " + ec.message());
  }
}

nlohmann::json problem_spec_to_json(const ProblemSpec& ps) {
  return {{"protocol", ps.protocol},
          {"min_overlap", ps.min_overlap},
          {"max_overlap", ps.max_overlap},
          {"perturbations", ps.perturbations},
          {"t_lo", ps.t_lo},
          {"t_hi", ps.t_hi},
          {"rot_lo_deg", ps.rot_lo_deg},
          {"rot_hi_deg", ps.rot_hi_deg},
          {"grid_rot_deg", ps.grid_rot_deg},
          {"grid_trans_m", ps.grid_trans_m},
          {"from", ps.from.string()}};
}

ProblemSpec problem_spec_from_json(const nlohmann::json& j) {
  ProblemSpec ps;
  ps.protocol = j.at("protocol").get<std::string>();
  ps.min_overlap = j.at("min_overlap").get<double>();
  ps.max_overlap = j.at("max_overlap").get<double>();
  ps.perturbations = j.at("perturbations").get<int>();
  ps.t_lo = j.at("t_lo").get<double>();
  ps.t_hi = j.at("t_hi").get<double>();
  ps.rot_lo_deg = j.at("rot_lo_deg").get<double>();
  ps.rot_hi_deg = j.at("rot_hi_deg").get<double>();
  ps.grid_rot_deg = j.at("grid_rot_deg").get<std::vector<double>>();
  ps.grid_trans_m = j.at("grid_trans_m").get<std::vector<double>>();
  ps.from = j.at("from").get<std::string>();
  return ps;
}

std::size_t write_image_dataset_tail(const fs::path& tmp, ImageDatasetParts parts, int threads) {
  const PinholeIntrinsics& k = parts.intrinsics;
  const std::vector<Mat4d>& poses = parts.T_world_camera;
  const std::vector<std::vector<float>>& exact_depth = parts.exact_depth;
  const std::size_t n_views = poses.size();
  if (exact_depth.size() != n_views) throw Error("dataset writer: " + std::to_string(exact_depth.size()) + " depth images for " +
                                                 std::to_string(n_views) + " views");
  tbb::task_arena arena(threads > 0 ? threads : int{tbb::task_arena::automatic});

  // 4. Overlap of every ordered pair, in parallel over pairs, written in a fixed order.
  std::vector<double> overlap(n_views * n_views, 1.0);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, n_views * n_views, [&](std::size_t p) {
      check_interrupted();
      const std::size_t s = p / n_views, t = p % n_views;
      if (s != t) overlap[p] = view_overlap(k, exact_depth[s], poses[s], exact_depth[t], poses[t]);
    });
  });
  std::string pairs =
      "# every ordered view pair; overlap = fraction of the source's valid pixels that the target sees\n"
      "# t00..t23: row-major 3x4 of T_gt = inv(T_world_target) * T_world_source, mapping source-camera into target-camera coordinates\n"
      "source,target,overlap,t00,t01,t02,t03,t10,t11,t12,t13,t20,t21,t22,t23\n";
  for (std::size_t s = 0; s < n_views; ++s)
    for (std::size_t t = 0; t < n_views; ++t) {
      if (s == t) continue;
      const Mat4d T_gt = rigid_inverse(poses[t]) * poses[s];
      pairs += std::to_string(s) + "," + std::to_string(t) + "," + exact_number(overlap[s * n_views + t]) + pose_row(T_gt) + "\n";
    }
  write_text(tmp / "pairs.csv", pairs);

  // Registration problems over the pairs in the overlap range (or a given list, re-scored).
  std::vector<Vec3d> centroid_target(n_views * n_views, Vec3d::Zero());
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);
  for (std::size_t s = 0; s < n_views; ++s) {
    Vec3d sum = Vec3d::Zero();
    std::size_t count = 0;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const float z = exact_depth[s][static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u)];
        if (z > 0.f) {
          sum += (*rays)(u, v) * double(z);
          ++count;
        }
      }
    const Vec3d c_source = count ? Vec3d(sum / double(count)) : Vec3d::Zero();
    for (std::size_t t = 0; t < n_views; ++t) {
      const Mat4d T_gt = rigid_inverse(poses[t]) * poses[s];
      centroid_target[s * n_views + t] = T_gt.topLeftCorner<3, 3>() * c_source + T_gt.topRightCorner<3, 1>();
    }
  }
  const ProblemSpec& ps = parts.problems;
  std::vector<Problem> problems = std::move(parts.problems_from);
  if (!ps.from.empty()) {
    for (Problem& p : problems) {
      if (p.source >= n_views || p.target >= n_views || p.source == p.target)
        throw Error(ps.from.string() + ": problem " + std::to_string(p.id) + ": views " + std::to_string(p.source) + " -> " +
                    std::to_string(p.target) + " are not a pair of this dataset's " + std::to_string(n_views) + " views");
      p.overlap = overlap[p.source * n_views + p.target];  // this dataset's overlap, not the file's
    }
  } else {
    problems = make_problems(ps, n_views, overlap, centroid_target, parts.seed);
  }
  check_interrupted();
  write_problems_csv(tmp / "problems.csv", problems);

  // 5. Trajectories, intrinsics, TUM indexes, manifest.
  // Timestamps: the view index, or with a timed rig the depth and colour instants its views carry.
  std::vector<std::string> depth_stamp(n_views), color_stamp(n_views);
  std::vector<StampedPose> stamped;
  for (std::size_t i = 0; i < n_views; ++i) {
    const nlohmann::json* time = parts.views.size() == n_views && parts.views[i].contains("time") ? &parts.views[i]["time"] : nullptr;
    const double t_depth = time ? (*time)["depth_s"].get<double>() : static_cast<double>(i);
    depth_stamp[i] = time ? exact_number(t_depth) : std::to_string(i);
    color_stamp[i] = time ? exact_number((*time)["color_s"].get<double>()) : std::to_string(i);
    stamped.push_back({t_depth, poses[i]});
  }
  check_interrupted();
  write_tum(tmp / "groundtruth.txt", stamped);
  write_log(tmp / "trajectory.log", poses);
  const nlohmann::json o3d = {{"width", k.width},
                              {"height", k.height},
                              {"intrinsic_matrix", {k.fx, 0.0, 0.0, 0.0, k.fy, 0.0, k.cx, k.cy, 1.0}}};
  write_text(tmp / "camera_intrinsic.json", o3d.dump(2) + "\n");
  std::string rgb_txt = "# color images\n# timestamp filename\n", depth_txt = "# depth maps\n# timestamp filename\n", assoc;
  // With --undistort the TUM indexes name the rectified images, which camera_intrinsic.json (a
  // pinhole) describes; the distorted ones need the lens (dataset.json) and are named there.
  const std::string rectified = parts.manifest.contains("undistorted") ? "undistorted/" : "";
  for (std::size_t i = 0; i < n_views; ++i) {
    const std::string name = view_name(i);
    rgb_txt += color_stamp[i] + " " + rectified + "rgb/" + name + ".png\n";
    depth_txt += depth_stamp[i] + " " + rectified + "depth/" + name + ".png\n";
    assoc += color_stamp[i] + " " + rectified + "rgb/" + name + ".png " + depth_stamp[i] + " " + rectified + "depth/" + name +
             ".png\n";
  }
  write_text(tmp / "rgb.txt", rgb_txt);
  write_text(tmp / "depth.txt", depth_txt);
  write_text(tmp / "associations.txt", assoc);

  nlohmann::json manifest = std::move(parts.manifest);
  manifest["problems"] = problems_json(ps, problems.size());
  manifest["views"] = std::move(parts.views);
  write_text(tmp / "dataset.json", manifest.dump(2) + "\n");
  return problems.size();
}

std::size_t write_scan_dataset_tail(const fs::path& tmp, ScanDatasetParts parts, int threads) {
  const std::vector<Mat4d>& T_world_sensor = parts.T_world_sensor;
  const std::vector<std::vector<Vec3f>>& exact_world = parts.exact_world;
  const std::size_t n_views = T_world_sensor.size();
  if (exact_world.size() != n_views || parts.angular_spacing.size() != n_views || parts.centroid_sensor.size() != n_views)
    throw Error("dataset writer: scan data for " + std::to_string(exact_world.size()) + " of " + std::to_string(n_views) + " views");
  const bool cross = parts.per_sensor > 0;
  const std::size_t per_sensor = parts.per_sensor;
  // Overlap of every ordered pair (ScanOverlapTarget::covers), parallel over pairs.
  tbb::task_arena arena(threads > 0 ? threads : int{tbb::task_arena::automatic});
  std::vector<std::unique_ptr<ScanOverlapTarget>> targets(n_views);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, n_views, [&](std::size_t i) {
      check_interrupted();
      targets[i] = std::make_unique<ScanOverlapTarget>(exact_world[i], T_world_sensor[i].topRightCorner<3, 1>(),
                                                       parts.angular_spacing[i]);
    });
  });
  std::vector<double> overlap(n_views * n_views, 1.0);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, n_views * n_views, [&](std::size_t p) {
      const std::size_t s = p / n_views, t = p % n_views;
      check_interrupted();
      if (s != t) overlap[p] = scan_overlap(exact_world[s], *targets[t]);
    });
  });
  targets.clear();
  std::string pairs =
      "# every ordered view pair; overlap = fraction of the source scan's exact points with a target exact point within\n"
      "# max(1 cm, 3 x the target scanner's angular spacing x distance to the target station) (docs/dataset_format.md)\n"
      "# t00..t23: row-major 3x4 of T_gt = inv(T_world_target) * T_world_source, mapping source-sensor into target-sensor coordinates\n"
      "source,target,overlap,t00,t01,t02,t03,t10,t11,t12,t13,t20,t21,t22,t23\n";
  for (std::size_t s = 0; s < n_views; ++s)
    for (std::size_t t = 0; t < n_views; ++t) {
      if (s == t) continue;
      const Mat4d T_gt = rigid_inverse(T_world_sensor[t]) * T_world_sensor[s];
      pairs += std::to_string(s) + "," + std::to_string(t) + "," + exact_number(overlap[s * n_views + t]) + pose_row(T_gt) + "\n";
    }
  write_text(tmp / "pairs.csv", pairs);

  // Problems: same protocols; cross-source datasets pair only views of different sensors.
  std::vector<Vec3d> centroid_target(n_views * n_views, Vec3d::Zero());
  std::vector<double> eligible = overlap;
  for (std::size_t s = 0; s < n_views; ++s)
    for (std::size_t t = 0; t < n_views; ++t) {
      const Mat4d T_gt = rigid_inverse(T_world_sensor[t]) * T_world_sensor[s];
      centroid_target[s * n_views + t] = T_gt.topLeftCorner<3, 3>() * parts.centroid_sensor[s] + T_gt.topRightCorner<3, 1>();
      if (cross && (s < per_sensor) == (t < per_sensor)) eligible[s * n_views + t] = -1.0;  // below any --min-overlap
    }
  const ProblemSpec& ps = parts.problems;
  std::vector<Problem> problems = std::move(parts.problems_from);
  if (!ps.from.empty()) {
    for (Problem& p : problems) {
      if (p.source >= n_views || p.target >= n_views || p.source == p.target)
        throw Error(ps.from.string() + ": problem " + std::to_string(p.id) + ": views " + std::to_string(p.source) +
                    " -> " + std::to_string(p.target) + " are not a pair of this dataset's " + std::to_string(n_views) + " views");
      p.overlap = overlap[p.source * n_views + p.target];
    }
  } else {
    problems = make_problems(ps, n_views, eligible, centroid_target, parts.seed);
  }
  check_interrupted();
  write_problems_csv(tmp / "problems.csv", problems);

  std::vector<StampedPose> stamped;
  for (std::size_t i = 0; i < n_views; ++i) stamped.push_back({static_cast<double>(i), T_world_sensor[i]});
  check_interrupted();
  write_tum(tmp / "groundtruth.txt", stamped);
  write_log(tmp / "trajectory.log", T_world_sensor);

  nlohmann::json manifest = std::move(parts.manifest);
  manifest["problems"] = problems_json(ps, problems.size());
  manifest["problems"]["centroid"] = "mean of the source scan's exact points";
  manifest["views"] = std::move(parts.views);
  write_text(tmp / "dataset.json", manifest.dump(2) + "\n");
  return problems.size();
}

}  // namespace detail

namespace {

// What `--shading pbr` lit the scene with (synthreg/pbr.hpp; docs/dataset_format.md).
nlohmann::json pbr_shading_json(const Scene& scene, const LambertLights& defaults) {
  const PbrLights lit = pbr_lights(scene, defaults);
  const auto vec = [](const auto& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); };
  nlohmann::json lights = nlohmann::json::array();
  for (std::size_t i = 0; i < lit.lights.size(); ++i) {
    const ShadingLight& s = lit.lights[i];
    nlohmann::json j;
    if (lit.from_scene) {
      const Light& l = scene.lights[i];
      const char* type = l.type == LightType::kDirectional ? "directional" : l.type == LightType::kPoint ? "point" : "spot";
      j = {{"name", l.name}, {"type", type}, {"color", vec(l.color)}, {"intensity", l.intensity}};
      if (l.type != LightType::kDirectional) j["position"] = vec(l.position);
      if (l.type != LightType::kPoint) j["direction"] = vec(l.direction);
      if (l.range > 0.f) j["range"] = l.range;
      if (l.type == LightType::kSpot) {
        j["inner_cone_angle"] = l.inner_cone;
        j["outer_cone_angle"] = l.outer_cone;
      }
    } else {
      j = {{"name", i == 0 ? "key" : "fill"}, {"type", "directional"}, {"color", {1, 1, 1}},
           {"intensity", s.intensity.x()}, {"direction", vec(-s.to_light)}};
    }
    lights.push_back(std::move(j));
  }
  return {{"brdf", "glTF 2.0 Appendix B metallic-roughness: GGX D, height-correlated Smith V, Schlick F, Lambert diffuse"},
          {"shadows", "one occlusion ray per light and pixel"},
          {"lights_from", lit.from_scene ? "scene (KHR_lights_punctual)" : "default (the Lambert lights, illuminance pi * intensity)"},
          {"ambient", lit.ambient},
          {"unit", "colour = outgoing radiance, cd/m^2 per lux or candela of the lights"},
          {"lights", std::move(lights)}};
}

// dataset.json of an image dataset, without "problems" and "views" (write_image_dataset_tail adds them).
nlohmann::json image_manifest(const GenerateOptions& opt, const ColorCamera& color_camera, const Scene& scene,
                              const fs::path& scene_path, const std::string& scene_sha,
                              const SensorModel& sensor, const Rig& rig) {
  nlohmann::json manifest = manifest_head(opt, scene, scene_path, scene_sha);
  manifest["sensor"] = {{"model", sensor.name()}, {"parameters", sensor.parameters()}};
  manifest["seed"] = opt.seed;
  manifest["rig"] = rig.description;
  manifest["camera"] = opt.camera;
  manifest["intrinsics"] = intrinsics_to_json(opt.intrinsics);
  // A distorted camera is format 2: a reader of v1 would take its images for a pinhole's.
  if (!opt.intrinsics.distortion.is_none()) manifest["format_version"] = 2;
  if (opt.color_camera != "ideal")
    manifest["color_camera"] = {{"model", color_camera.name()}, {"parameters", color_camera.parameters()}};
  if (rig.timed()) manifest["time"] = opt.timing.to_json(rig.fps);
  if (opt.undistort)
    manifest["undistorted"] = {{"intrinsics", intrinsics_to_json(PinholeIntrinsics{opt.intrinsics.width, opt.intrinsics.height,
                                                                                     opt.intrinsics.fx, opt.intrinsics.fy,
                                                                                     opt.intrinsics.cx, opt.intrinsics.cy})},
                               {"rgb", "bilinear (OpenCV remap INTER_LINEAR, 0 outside)"},
                               {"depth", "nearest pixel (OpenCV remap INTER_NEAREST, 0 outside)"}};
  const LambertLights& l = opt.render.lights;
  manifest["shading"] = {{"model", to_string(opt.render.shading)},
                         {"ambient", l.ambient},
                         {"key_direction", {l.key_direction.x(), l.key_direction.y(), l.key_direction.z()}},
                         {"key_intensity", l.key_intensity},
                         {"fill_direction", {l.fill_direction.x(), l.fill_direction.y(), l.fill_direction.z()}},
                         {"fill_intensity", l.fill_intensity}};
  if (opt.render.shading == Shading::kPbr) manifest["shading"]["pbr"] = pbr_shading_json(scene, l);
  manifest["depth_png"] = {{"scale", kDepthPngScale}, {"unit", "1/scale metres"}, {"holds", "z-depth"}, {"invalid", 0}};
  manifest["conventions"] = {{"pose", "camera-to-world T_world_camera, OpenCV camera axes (x right, y down, z forward)"},
                             {"pixel_center", opt.intrinsics.distortion.is_none()
                                                  ? "integer coordinates; ray ((u - cx)/fx, (v - cy)/fy, 1)"
                                                  : "integer coordinates; ray (x, y, 1), (x, y) = the undistorted point of "
                                                    "((u - cx)/fx, (v - cy)/fy) (intrinsics.distortion, OpenCV)"},
                             {"world", "scene file frame; glTF +Y up"},
                             {"units", "metres"},
                             {"color", "8-bit sRGB"}};
  return manifest;
}

nlohmann::json image_view_entry(std::size_t i, const Mat4d& T_world_camera, const ViewStats& s,
                                const std::vector<std::string>& optional_files) {
  std::vector<double> pose;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) pose.push_back(T_world_camera(r, c));
  nlohmann::json entry = {{"index", i},
          {"rgb", view_file("rgb", i)},
          {"depth", view_file("depth", i)},
          {"gt_depth", view_file("gt_depth", i)},
          {"gt_range", view_file("gt_range", i)},
          {"gt_normal", view_file("gt_normal", i)},
          {"gt_instance", view_file("gt_instance", i)},
          {"cloud", view_file("cloud", i)},
          {"T_world_camera", pose},
          {"valid_fraction", s.valid_fraction},
          {"gt_valid_fraction", s.gt_valid_fraction},
          {"depth_min", s.depth_min},
          {"depth_max", s.depth_max},
          {"points", s.points},
          {"depth_png_unrepresentable", s.png_unrepresentable}};
  for (const std::string& key : optional_files) entry[key] = view_file(key, i);
  if (s.time) entry["time"] = {{"depth_s", s.time->first}, {"color_s", s.time->second}};
  if (s.color_exposure) {
    const ColorExposure& e = *s.color_exposure;
    entry["color_camera"] = {{"exposure_s", e.exposure_s},
                             {"analog_gain", e.analog_gain},
                             {"wb_gains", e.wb_gains},
                             {"wb_gains_true", e.wb_gains_true},
                             {"mean_green_dn", e.mean_green_dn}};
  }
  return entry;
}

}  // namespace

GenerateSummary generate_dataset(const GenerateOptions& opt) {
  const auto t_start = Clock::now();
  GenerateSummary summary;
  if (opt.output.empty()) throw Error("no output folder given (-o)");
  if (opt.threads < 0) throw Error("--threads must be >= 0");
  const bool sharded = opt.shard_count > 0;
  if (opt.shard_count < 0 || opt.shard_index < 0 || (!sharded && opt.shard_index != 0) ||
      (sharded && opt.shard_index >= opt.shard_count))
    throw Error("--shard: index " + std::to_string(opt.shard_index) + " of count " + std::to_string(opt.shard_count) +
                " is not a shard (need 0 <= index < count)");
  opt.intrinsics.validate("intrinsics");
  if (opt.undistort && opt.intrinsics.distortion.is_none())
    throw Error("--undistort needs a camera with distortion (--distortion, --fisheye or a preset that has it)");
  // Bad parameters fail before any work; --exposure-time fixes a camera's exposure (generator/timing.hpp).
  const ColorCamera color_camera(opt.color_camera, color_params_for_exposure(opt.timing, opt.color_camera, opt.color_params));
  if (opt.color_raw && color_camera.is_ideal()) throw Error("--color-raw needs a colour camera other than ideal (--color-camera cmos)");
  opt.problems.validate();
  RigSpec rig_spec = opt.rig;
  rig_spec.file_times = opt.timing.active() && opt.rig.kind == "file";  // a TUM file's own timestamps
  check_rig_time(rig_spec);
  opt.timing.check_values(rig_has_time(rig_spec));
  // A given problem list is read first: a broken one fails before any rendering. Its bytes are
  // read once; a shard carries those bytes (not a later re-read of a file that may have changed).
  std::vector<Problem> problems;
  std::string problems_from_bytes;
  if (!opt.problems.from.empty()) {
    problems_from_bytes = read_problems_from(opt.problems.from);
    problems = read_problems_csv(opt.problems.from);
    if (sha256_file(opt.problems.from) != sha256_text(problems_from_bytes))
      throw Error(opt.problems.from.string() + ": changed while synthgen was reading it");
  }

  const fs::path target = detail::checked_target(opt.output, opt.overwrite);

  // Scan models and their parameters are checked before the scene is loaded: bad input fails fast.
  if (is_scan_model(opt.sensor) || !opt.cross_sensor.empty()) {
    if (!opt.intrinsics.distortion.is_none() || opt.undistort || opt.color_camera != "ideal" || opt.color_raw ||
        opt.timing.active())
      throw Error("--sensor " + opt.sensor + " scans: a lens (--distortion, --fisheye, a preset with one), --undistort, "
                  "--color-camera, --color-raw and the colour camera's time options are for image sensors");
    if (!is_scan_model(opt.sensor))
      throw Error("--cross-sensor needs a scan --sensor (vlp16, hdl64, tls), not '" + opt.sensor + "'");
    if (!opt.cross_sensor.empty() && !is_scan_model(opt.cross_sensor))
      throw Error("--cross-sensor '" + opt.cross_sensor + "' is not a scan model (known: vlp16, hdl64, tls)");
    (void)make_scan_model(opt.sensor, opt.sensor_params);
    if (!opt.cross_sensor.empty()) (void)make_scan_model(opt.cross_sensor, opt.cross_sensor_params);
  }

  // 1. Load the scene and build the BVH (before anything is written, so bad input leaves nothing).
  auto t0 = Clock::now();
  const fs::path scene_path = opt.scene.empty() ? default_scene_path() : opt.scene;
  const Scene scene = load_scene(scene_path, opt.load);
  check_interrupted();
  const std::string scene_sha = sha256_file(scene_path);
  summary.seconds_load = seconds_since(t0);
  summary.scene = scene_path;
  summary.triangles = scene.triangle_count();
  summary.warnings = scene.warnings;

  t0 = Clock::now();
  const RayCaster caster(scene, opt.threads);
  summary.seconds_bvh = seconds_since(t0);
  check_interrupted();
  if (is_scan_model(opt.sensor) || !opt.cross_sensor.empty())
    return generate_scans(opt, scene, scene_path, scene_sha, caster, std::move(problems), problems_from_bytes, target,
                          std::move(summary), t_start);

  const auto sensor = make_sensor_model(opt.sensor, opt.sensor_params);
  const Rig rig = make_rig(rig_spec, caster, opt.intrinsics, opt.seed);
  opt.timing.validate(opt.intrinsics.height, rig.fps);
  const std::size_t n_views = rig.T_world_camera.size();
  // The views this run renders: all, or a shard's (docs/cluster.md). Each view is a pure function
  // of (scene, pose, sensor, seed, view index), so a shard renders it exactly as a whole run does.
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < n_views; ++i)
    if (!sharded || i % static_cast<std::size_t>(opt.shard_count) == static_cast<std::size_t>(opt.shard_index)) mine.push_back(i);

  // 2. A temporary sibling folder that becomes the dataset only when everything succeeded.
  const fs::path tmp = sibling(target, ".tmp-");
  std::error_code ec;
  fs::remove_all(tmp, ec);
  FolderGuard guard(tmp);
  detail::create_image_folders(tmp, optional_view_files(opt));

  // 3. Views in chunks: each view renders with all threads over its tiles, then a chunk's
  // files are encoded in parallel. Only exact depth is kept for the overlap pass.
  const UndistortMap undistort_map = opt.undistort ? make_undistort_map(opt.intrinsics) : UndistortMap{};
  tbb::task_arena arena(opt.threads > 0 ? opt.threads : int{tbb::task_arena::automatic});
  const std::size_t chunk = static_cast<std::size_t>(std::max(2, arena.max_concurrency()));
  std::vector<std::vector<float>> exact_depth(n_views);
  std::vector<ViewStats> stats(n_views);
  std::vector<std::optional<std::pair<double, double>>> view_times(n_views);  // (depth, colour) instants of a timed rig
  std::vector<CapturedView> chunk_views;  // one chunk, its buffers reused by the next
  for (std::size_t first = 0; first < mine.size(); first += chunk) {
    const std::size_t last = std::min(mine.size(), first + chunk);
    t0 = Clock::now();
    chunk_views.resize(last - first);
    for (std::size_t j = first; j < last; ++j) {
      check_interrupted();
      const auto view = static_cast<std::uint32_t>(mine[j]);
      const double dt_color = color_start_offset(opt.timing, opt.seed, view);
      const ColorRender timed = opt.timing.active()
                                    ? timed_color_render(caster, opt.intrinsics, rig, mine[j], dt_color, opt.timing)
                                    : ColorRender{};
      capture_view(caster, *sensor, opt.intrinsics, rig.T_world_camera[mine[j]], opt.render, opt.seed, view,
                   chunk_views[j - first], &color_camera, timed ? &timed : nullptr);
      if (rig.timed()) view_times[mine[j]] = {rig.t_view[mine[j]], rig.t_view[mine[j]] + dt_color};
    }
    summary.seconds_render += seconds_since(t0);
    t0 = Clock::now();
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, chunk_views.size(), [&](std::size_t j) {
        write_view_files(tmp, mine[first + j], opt.intrinsics, chunk_views[j], opt.undistort ? &undistort_map : nullptr,
                         opt.color_raw);
        stats[mine[first + j]] = view_stats(chunk_views[j]);
        stats[mine[first + j]].time = view_times[mine[first + j]];
      });
    });
    for (std::size_t j = 0; j < chunk_views.size(); ++j) exact_depth[mine[first + j]] = chunk_views[j].exact.depth;
    summary.seconds_write += seconds_since(t0);
    if (opt.progress) opt.progress(static_cast<int>(last), static_cast<int>(mine.size()));
  }

  t0 = Clock::now();
  nlohmann::json manifest = image_manifest(opt, color_camera, scene, scene_path, scene_sha, *sensor, rig);
  nlohmann::json views = nlohmann::json::array();
  for (const std::size_t i : mine) views.push_back(image_view_entry(i, rig.T_world_camera[i], stats[i], optional_view_files(opt)));
  if (sharded) {
    ShardManifest shard;
    shard.index = static_cast<std::size_t>(opt.shard_index);
    shard.count = static_cast<std::size_t>(opt.shard_count);
    shard.dataset_views = n_views;
    shard.manifest = std::move(manifest);
    shard.problem_spec = detail::problem_spec_to_json(opt.problems);
    shard.views = std::move(views);
    if (!opt.problems.from.empty()) copy_problems_from(problems_from_bytes, tmp, shard);
    write_shard_manifest(tmp, shard);
  } else {
    detail::ImageDatasetParts parts;
    parts.intrinsics = opt.intrinsics;
    parts.T_world_camera = rig.T_world_camera;
    parts.exact_depth = std::move(exact_depth);
    parts.problems = opt.problems;
    parts.problems_from = std::move(problems);
    parts.seed = opt.seed;
    parts.manifest = std::move(manifest);
    parts.views = std::move(views);
    summary.problems = detail::write_image_dataset_tail(tmp, std::move(parts), opt.threads);
  }
  summary.seconds_write += seconds_since(t0);

  // 6. Into place.
  check_interrupted();  // the last safe point: after the rename the dataset is complete
  move_into_place(tmp, target, opt.overwrite);
  guard.release();

  double valid_sum = 0.0, lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (const std::size_t i : mine) {
    valid_sum += stats[i].valid_fraction;
    if (stats[i].points) {
      lo = std::min(lo, stats[i].depth_min);
      hi = std::max(hi, stats[i].depth_max);
    }
  }
  summary.output = target;
  summary.views = static_cast<int>(mine.size());
  summary.shard = sharded;
  summary.mean_valid_fraction = mine.empty() ? 0.0 : valid_sum / static_cast<double>(mine.size());
  summary.min_depth = std::isfinite(lo) ? lo : 0.0;
  summary.max_depth = hi;
  summary.seconds_total = seconds_since(t_start);
  return summary;
}

}  // namespace synthreg
