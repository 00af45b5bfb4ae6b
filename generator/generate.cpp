#include "synthreg/generator/generate.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/generator/overlap.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/sha256.hpp"

#ifndef SYNTHREG_VERSION
#define SYNTHREG_VERSION "unknown"
#endif

namespace synthreg {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A hidden sibling of `target` for temporary or old copies. (Built with append: GCC 12 warns
// falsely, -Wrestrict, on chained `"." + string + ...`.)
fs::path sibling(const fs::path& target, const char* tag) {
  std::string name = ".";
  name.append(target.filename().string()).append(tag).append(std::to_string(::getpid()));
  return target.parent_path() / name;
}

std::string view_name(std::size_t i) {
  std::ostringstream s;
  s << std::setw(6) << std::setfill('0') << i;
  return s.str();
}

void write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << text;
  if (!out) throw Error(path.string() + ": write failed");
}

struct ViewStats {
  double valid_fraction = 0.0;
  double gt_valid_fraction = 0.0;
  double depth_min = 0.0, depth_max = 0.0;
  std::size_t points = 0;
  std::size_t png_unrepresentable = 0;  // valid, but outside the 16-bit PNG's 1..65535 mm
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
  return s;
}

// One view's image and cloud files. Pure function of the view: safe to run views in parallel.
void write_view_files(const fs::path& dir, std::size_t index, const PinholeIntrinsics& k, const CapturedView& v) {
  const std::string name = view_name(index);
  const int w = k.width, h = k.height;
  const std::size_t n = k.pixel_count();

  std::vector<std::uint8_t> rgb(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) rgb[3 * i + static_cast<std::size_t>(c)] = linear_to_srgb8(v.measured.color[i][c]);
  write_png_u8(dir / "rgb" / (name + ".png"), w, h, 3, rgb);

  std::vector<std::uint16_t> depth_mm(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!v.measured.valid[i]) continue;
    const double mm = std::round(double(v.measured.depth[i]) * kDepthPngScale);
    depth_mm[i] = (mm >= 1.0 && mm <= 65535.0) ? static_cast<std::uint16_t>(mm) : 0;  // beyond 65.535 m: no measurement
  }
  write_png_u16(dir / "depth" / (name + ".png"), w, h, 1, depth_mm);

  write_exr(dir / "gt" / "depth" / (name + ".exr"), w, h, {"Y"}, v.exact.depth);
  write_exr(dir / "gt" / "range" / (name + ".exr"), w, h, {"Y"}, v.exact.range);
  std::vector<float> normals(3 * n);
  for (std::size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) normals[3 * i + static_cast<std::size_t>(c)] = v.exact.normal[i][c];
  write_exr(dir / "gt" / "normal" / (name + ".exr"), w, h, {"R", "G", "B"}, normals);
  write_png_u16(dir / "gt" / "instance" / (name + ".png"), w, h, 1, v.exact.instance);
  write_ply(dir / "cloud" / (name + ".ply"), measurement_cloud(k, v));
}

std::string pose_row(const Mat4d& T) {
  std::string s;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) s.append(",").append(exact_number(T(r, c)));
  return s;
}

// Removes a folder on scope exit unless released: nothing half-written survives an error.
class FolderGuard {
 public:
  explicit FolderGuard(fs::path p) : path_(std::move(p)) {}
  ~FolderGuard() {
    if (!path_.empty()) {
      std::error_code ec;
      fs::remove_all(path_, ec);
    }
  }
  FolderGuard(const FolderGuard&) = delete;
  FolderGuard& operator=(const FolderGuard&) = delete;
  void release() { path_.clear(); }

 private:
  fs::path path_;
};

nlohmann::json intrinsics_json(const PinholeIntrinsics& k) {
  return {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
}

}  // namespace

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
                  const RenderOptions& render, std::uint64_t seed, std::uint32_t view, CapturedView& v) {
  v.T_world_camera = T_world_camera;
  caster.render(k, T_world_camera, render, v.exact);
  const SensorContext context{caster, k, T_world_camera, seed, view, render};
  v.measured = sensor.measure(v.exact, context);
  if (v.measured.depth.size() != v.exact.size() || v.measured.valid.size() != v.exact.size() ||
      v.measured.color.size() != v.exact.size())
    throw Error("sensor '" + sensor.name() + "' returned buffers of the wrong size");
}

PointCloud measurement_cloud(const PinholeIntrinsics& k, const CapturedView& v) {
  PointCloud cloud;
  const auto n = static_cast<std::size_t>(std::count(v.measured.valid.begin(), v.measured.valid.end(), std::uint8_t{1}));
  cloud.points.reserve(n);
  cloud.normals.reserve(n);
  cloud.colors.reserve(n);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width; ++x) {
      const std::size_t i = v.exact.index(x, y);
      if (!v.measured.valid[i]) continue;
      cloud.points.push_back((k.ray_z1(x, y) * double(v.measured.depth[i])).cast<float>());
      cloud.normals.push_back(v.exact.normal[i]);
      const Vec3f& c = v.measured.color[i];
      cloud.colors.push_back({linear_to_srgb8(c.x()), linear_to_srgb8(c.y()), linear_to_srgb8(c.z())});
    }
  return cloud;
}

GenerateSummary generate_dataset(const GenerateOptions& opt) {
  const auto t_start = Clock::now();
  GenerateSummary summary;
  if (opt.output.empty()) throw Error("no output folder given (-o)");
  if (opt.threads < 0) throw Error("--threads must be >= 0");
  opt.intrinsics.validate("intrinsics");
  opt.problems.validate();
  // A given problem list is read first: a broken one fails before any rendering.
  std::vector<Problem> problems;
  if (!opt.problems.from.empty()) problems = read_problems_csv(opt.problems.from);

  const fs::path output = fs::absolute(opt.output).lexically_normal();
  const fs::path target = output.has_filename() ? output : output.parent_path();
  std::error_code ec;
  if (fs::exists(target, ec) && !opt.overwrite)
    throw Error(target.string() + ": output folder exists (use --overwrite to replace it)");
  const fs::path parent = target.parent_path();
  if (!fs::is_directory(parent, ec)) throw Error(target.string() + ": parent folder does not exist");

  // 1. Load the scene and build the BVH (before anything is written, so bad input leaves nothing).
  auto t0 = Clock::now();
  const fs::path scene_path = opt.scene.empty() ? default_scene_path() : opt.scene;
  const Scene scene = load_scene(scene_path, opt.load);
  const std::string scene_sha = sha256_file(scene_path);
  summary.seconds_load = seconds_since(t0);
  summary.scene = scene_path;
  summary.triangles = scene.triangle_count();
  summary.warnings = scene.warnings;

  t0 = Clock::now();
  const RayCaster caster(scene, opt.threads);
  summary.seconds_bvh = seconds_since(t0);

  const auto sensor = make_sensor_model(opt.sensor, opt.sensor_params);
  const Rig rig = make_rig(opt.rig, caster, opt.intrinsics, opt.seed);
  const std::size_t n_views = rig.T_world_camera.size();

  // 2. A temporary sibling folder that becomes the dataset only when everything succeeded.
  const fs::path tmp = sibling(target, ".tmp-");
  fs::remove_all(tmp, ec);
  FolderGuard guard(tmp);
  for (const char* sub : {"rgb", "depth", "gt/depth", "gt/range", "gt/normal", "gt/instance", "cloud"}) {
    fs::create_directories(tmp / sub, ec);
    if (ec) throw Error((tmp / sub).string() + ": cannot create folder: " + ec.message());
  }

  // 3. Views in chunks: each view renders with all threads over its tiles, then a chunk's
  // files are encoded in parallel. Only exact depth is kept for the overlap pass.
  tbb::task_arena arena(opt.threads > 0 ? opt.threads : int{tbb::task_arena::automatic});
  const std::size_t chunk = static_cast<std::size_t>(std::max(2, arena.max_concurrency()));
  std::vector<std::vector<float>> exact_depth(n_views);
  std::vector<ViewStats> stats(n_views);
  std::vector<CapturedView> chunk_views;  // one chunk, its buffers reused by the next
  for (std::size_t first = 0; first < n_views; first += chunk) {
    const std::size_t last = std::min(n_views, first + chunk);
    t0 = Clock::now();
    chunk_views.resize(last - first);
    for (std::size_t i = first; i < last; ++i)
      capture_view(caster, *sensor, opt.intrinsics, rig.T_world_camera[i], opt.render, opt.seed,
                   static_cast<std::uint32_t>(i), chunk_views[i - first]);
    summary.seconds_render += seconds_since(t0);
    t0 = Clock::now();
    arena.execute([&] {
      tbb::parallel_for(std::size_t{0}, chunk_views.size(), [&](std::size_t j) {
        write_view_files(tmp, first + j, opt.intrinsics, chunk_views[j]);
        stats[first + j] = view_stats(chunk_views[j]);
      });
    });
    for (std::size_t j = 0; j < chunk_views.size(); ++j) exact_depth[first + j] = chunk_views[j].exact.depth;
    summary.seconds_write += seconds_since(t0);
    if (opt.progress) opt.progress(static_cast<int>(last), static_cast<int>(n_views));
  }

  // 4. Overlap of every ordered pair, in parallel over pairs, written in a fixed order.
  t0 = Clock::now();
  std::vector<double> overlap(n_views * n_views, 1.0);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, n_views * n_views, [&](std::size_t p) {
      const std::size_t s = p / n_views, t = p % n_views;
      if (s != t)
        overlap[p] = view_overlap(opt.intrinsics, exact_depth[s], rig.T_world_camera[s], exact_depth[t], rig.T_world_camera[t]);
    });
  });
  std::string pairs =
      "# every ordered view pair; overlap = fraction of the source's valid pixels that the target sees\n"
      "# t00..t23: row-major 3x4 of T_gt = inv(T_world_target) * T_world_source, mapping source-camera into target-camera coordinates\n"
      "source,target,overlap,t00,t01,t02,t03,t10,t11,t12,t13,t20,t21,t22,t23\n";
  for (std::size_t s = 0; s < n_views; ++s)
    for (std::size_t t = 0; t < n_views; ++t) {
      if (s == t) continue;
      const Mat4d T_gt = rigid_inverse(rig.T_world_camera[t]) * rig.T_world_camera[s];
      pairs += std::to_string(s) + "," + std::to_string(t) + "," + exact_number(overlap[s * n_views + t]) + pose_row(T_gt) + "\n";
    }
  write_text(tmp / "pairs.csv", pairs);

  // Registration problems over the pairs in the overlap range (or a given list, re-scored).
  std::vector<Vec3d> centroid_target(n_views * n_views, Vec3d::Zero());
  for (std::size_t s = 0; s < n_views; ++s) {
    Vec3d sum = Vec3d::Zero();
    std::size_t count = 0;
    for (int v = 0; v < opt.intrinsics.height; ++v)
      for (int u = 0; u < opt.intrinsics.width; ++u) {
        const float z = exact_depth[s][static_cast<std::size_t>(v) * static_cast<std::size_t>(opt.intrinsics.width) + static_cast<std::size_t>(u)];
        if (z > 0.f) {
          sum += opt.intrinsics.ray_z1(u, v) * double(z);
          ++count;
        }
      }
    const Vec3d c_source = count ? Vec3d(sum / double(count)) : Vec3d::Zero();
    for (std::size_t t = 0; t < n_views; ++t) {
      const Mat4d T_gt = rigid_inverse(rig.T_world_camera[t]) * rig.T_world_camera[s];
      centroid_target[s * n_views + t] = T_gt.topLeftCorner<3, 3>() * c_source + T_gt.topRightCorner<3, 1>();
    }
  }
  if (!opt.problems.from.empty()) {
    for (Problem& p : problems) {
      if (p.source >= n_views || p.target >= n_views || p.source == p.target)
        throw Error(opt.problems.from.string() + ": problem " + std::to_string(p.id) + ": views " + std::to_string(p.source) +
                    " -> " + std::to_string(p.target) + " are not a pair of this dataset's " + std::to_string(n_views) + " views");
      p.overlap = overlap[p.source * n_views + p.target];  // this dataset's overlap, not the file's
    }
  } else {
    problems = make_problems(opt.problems, n_views, overlap, centroid_target, opt.seed);
  }
  write_problems_csv(tmp / "problems.csv", problems);
  summary.problems = problems.size();

  // 5. Trajectories, intrinsics, TUM indexes, manifest.
  std::vector<StampedPose> stamped;
  for (std::size_t i = 0; i < n_views; ++i) stamped.push_back({static_cast<double>(i), rig.T_world_camera[i]});
  write_tum(tmp / "groundtruth.txt", stamped);
  write_log(tmp / "trajectory.log", rig.T_world_camera);
  const PinholeIntrinsics& k = opt.intrinsics;
  const nlohmann::json o3d = {{"width", k.width},
                              {"height", k.height},
                              {"intrinsic_matrix", {k.fx, 0.0, 0.0, 0.0, k.fy, 0.0, k.cx, k.cy, 1.0}}};
  write_text(tmp / "camera_intrinsic.json", o3d.dump(2) + "\n");
  std::string rgb_txt = "# color images\n# timestamp filename\n", depth_txt = "# depth maps\n# timestamp filename\n", assoc;
  for (std::size_t i = 0; i < n_views; ++i) {
    const std::string ts = std::to_string(i), name = view_name(i);
    rgb_txt += ts + " rgb/" + name + ".png\n";
    depth_txt += ts + " depth/" + name + ".png\n";
    assoc += ts + " rgb/" + name + ".png " + ts + " depth/" + name + ".png\n";
  }
  write_text(tmp / "rgb.txt", rgb_txt);
  write_text(tmp / "depth.txt", depth_txt);
  write_text(tmp / "associations.txt", assoc);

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
  manifest["sensor"] = {{"model", sensor->name()}, {"parameters", sensor->parameters()}};
  manifest["seed"] = opt.seed;
  manifest["rig"] = rig.description;
  const ProblemSpec& ps = opt.problems;
  manifest["problems"] = {{"file", "problems.csv"},
                          {"count", problems.size()},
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
  manifest["camera"] = opt.camera;
  manifest["intrinsics"] = intrinsics_json(k);
  const LambertLights& l = opt.render.lights;
  manifest["shading"] = {{"model", to_string(opt.render.shading)},
                         {"ambient", l.ambient},
                         {"key_direction", {l.key_direction.x(), l.key_direction.y(), l.key_direction.z()}},
                         {"key_intensity", l.key_intensity},
                         {"fill_direction", {l.fill_direction.x(), l.fill_direction.y(), l.fill_direction.z()}},
                         {"fill_intensity", l.fill_intensity}};
  manifest["depth_png"] = {{"scale", kDepthPngScale}, {"unit", "1/scale metres"}, {"holds", "z-depth"}, {"invalid", 0}};
  manifest["conventions"] = {{"pose", "camera-to-world T_world_camera, OpenCV camera axes (x right, y down, z forward)"},
                             {"pixel_center", "integer coordinates; ray ((u - cx)/fx, (v - cy)/fy, 1)"},
                             {"world", "scene file frame; glTF +Y up"},
                             {"units", "metres"},
                             {"color", "8-bit sRGB"}};
  nlohmann::json views = nlohmann::json::array();
  double valid_sum = 0.0, lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (std::size_t i = 0; i < n_views; ++i) {
    const std::string name = view_name(i);
    const ViewStats& s = stats[i];
    valid_sum += s.valid_fraction;
    if (s.points) {
      lo = std::min(lo, s.depth_min);
      hi = std::max(hi, s.depth_max);
    }
    std::vector<double> pose;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) pose.push_back(rig.T_world_camera[i](r, c));
    views.push_back({{"index", i},
                     {"rgb", "rgb/" + name + ".png"},
                     {"depth", "depth/" + name + ".png"},
                     {"gt_depth", "gt/depth/" + name + ".exr"},
                     {"gt_range", "gt/range/" + name + ".exr"},
                     {"gt_normal", "gt/normal/" + name + ".exr"},
                     {"gt_instance", "gt/instance/" + name + ".png"},
                     {"cloud", "cloud/" + name + ".ply"},
                     {"T_world_camera", pose},
                     {"valid_fraction", s.valid_fraction},
                     {"gt_valid_fraction", s.gt_valid_fraction},
                     {"depth_min", s.depth_min},
                     {"depth_max", s.depth_max},
                     {"points", s.points},
                     {"depth_png_unrepresentable", s.png_unrepresentable}});
  }
  manifest["views"] = views;
  write_text(tmp / "dataset.json", manifest.dump(2) + "\n");
  summary.seconds_write += seconds_since(t0);

  // 6. Into place: the old dataset (with --overwrite) is only removed once the new one is complete.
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
  guard.release();

  summary.output = target;
  summary.views = static_cast<int>(n_views);
  summary.mean_valid_fraction = n_views ? valid_sum / static_cast<double>(n_views) : 0.0;
  summary.min_depth = std::isfinite(lo) ? lo : 0.0;
  summary.max_depth = hi;
  summary.seconds_total = seconds_since(t_start);
  return summary;
}

}  // namespace synthreg
