#include "synthreg/raycaster.hpp"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/pbr.hpp"
#include "synthreg/texture.hpp"

namespace synthreg {

const char* to_string(Shading shading) {
  switch (shading) {
    case Shading::kAlbedo: return "albedo";
    case Shading::kPbr: return "pbr";
    case Shading::kLambert:
    default: return "lambert";
  }
}

Shading shading_from_string(const std::string& name) {
  if (name == "albedo") return Shading::kAlbedo;
  if (name == "lambert") return Shading::kLambert;
  if (name == "pbr") return Shading::kPbr;
  throw Error("unknown shading model '" + name + "' (known: albedo, lambert, pbr)");
}

namespace {

constexpr int kTile = 8;   // 8x8 pixel tiles, the unit of parallel work
constexpr int kBlock = 4;  // 4x4 pixel blocks, one 16-wide packet each

// Embree calls this from inside its own code: it must not throw. The first error is kept and
// turned into a synthreg::Error by the caller once Embree has returned.
struct ErrorLog {
  std::mutex mutex;
  std::string first;
  bool failed = false;
};

void embree_error(void* user, RTCError code, const char* message) {
  auto* log = static_cast<ErrorLog*>(user);
  std::lock_guard lock(log->mutex);
  if (log->failed) return;
  log->failed = true;
  log->first = "Embree error " + std::to_string(static_cast<int>(code)) + ": " + (message ? message : "");
}

// What a ray hit, resolved in double from the scene data (Embree only picks the primitive).
struct Resolved {
  double t = 0.0;
  bool front_face = true;
  Vec3d normal_world = Vec3d::Zero();   // geometric, facing the ray origin
  Vec3d shading_world = Vec3d::Zero();  // same side as normal_world
  double b1 = 0.0, b2 = 0.0;            // barycentrics of vertices 1 and 2
};

// The Lambert lights' directions, normalised once per render (kColorMeasurement).
struct UnitLights {
  Vec3f key = Vec3f::Zero();
  Vec3f fill = Vec3f::Zero();
};

// The camera-independent part of a pixel: what the surface point is and how it looks.
struct SurfaceShade {
  int material = -1;
  std::uint16_t instance = 0;
  Eigen::Vector2f uv{0.f, 0.f};
  Vec3f albedo = Vec3f::Zero();
  Vec3f color = Vec3f::Zero();
};

// A primary hit for pbr shading: where it is and how it was seen.
struct PbrHit {
  bool hit = false;
  std::uint32_t geom = kNoHit, prim = kNoHit;
  Resolved r;
  Vec3d p = Vec3d::Zero();  // world frame hit point
  Vec3d d = Vec3d::UnitZ(); // world frame ray direction (camera z = 1)
  double dir_len = 1.0;     // |camera-frame direction|, range = t · dir_len
};

struct CameraRays;

}  // namespace

struct RayCaster::Impl {
  const Scene& scene;
  int threads;
  std::uint32_t sphere_geometry = kNoHit;
  ErrorLog log;
  RTCDevice device = nullptr;
  RTCScene rtc = nullptr;
  std::unique_ptr<tbb::task_arena> arena;

  Impl(const Scene& s, int n) : scene(s), threads(n) {}
  ~Impl() {
    if (rtc) rtcReleaseScene(rtc);
    if (device) rtcReleaseDevice(device);
  }

  void check(const char* what) {
    std::lock_guard lock(log.mutex);
    if (log.failed) throw Error(std::string("ray caster: ") + what + ": " + log.first);
  }

  void build();
  [[nodiscard]] Resolved resolve(const Vec3d& o, const Vec3d& d, std::uint32_t geom, std::uint32_t prim, float t_embree) const;
  // kColorMeasurement under pbr: the hit as Embree found it (float barycentrics u, v of vertices
  // 1 and 2, distance t, unnormalised geometric normal ng) on a mesh, without re-intersection.
  [[nodiscard]] Resolved resolve_float(const Vec3d& d, std::uint32_t geom, std::uint32_t prim, float u, float v, float t,
                                       const Vec3f& ng) const;
  [[nodiscard]] SurfaceShade surface_albedo(const Resolved& r, std::uint32_t geom, std::uint32_t prim) const;
  [[nodiscard]] SurfaceShade shade_surface(const Resolved& r, std::uint32_t geom, std::uint32_t prim,
                                           const RenderOptions& options) const;
  void write_geometry(Frame& frame, std::size_t i, const Resolved& r, double dir_len, const Mat3d& R_camera_world,
                      std::uint32_t geom, std::uint32_t prim, const SurfaceShade& surface) const;
  // pbr (view-dependent) shading, with occlusion rays toward each light.
  [[nodiscard]] PbrSurface pbr_surface(const PbrHit& hit, const SurfaceShade& s) const;
  void shade_pixel_pbr(Frame& frame, std::size_t i, const PbrHit& hit, std::uint64_t visible, const Mat3d& R_camera_world,
                       const RenderOptions& options, const PbrLights& lights) const;
  // `hits` is the caller's scratch for one 4x4 block (kept across tiles: no per-block initialisation).
  void render_pbr_tile(Frame& frame, const CameraRays& cam, int tu, int tv, float near_clip, const RenderOptions& options,
                       const PbrLights& lights, RTCIntersectContext& ctx, PbrHit (&hits)[16]) const;
  void shade_pixel(Frame& frame, std::size_t i, const Vec3d& o, const Vec3d& d, double dir_len, const Mat3d& R_camera_world,
                   std::uint32_t geom, std::uint32_t prim, float t_embree, const RenderOptions& options) const;
  // kColorMeasurement on a mesh: the colour at Embree's float hit (barycentrics u, v of
  // vertices 1 and 2, unnormalised geometric normal ng) of a ray with direction `dir`.
  [[nodiscard]] Vec3f measured_color(std::uint32_t geom, std::uint32_t prim, float u, float v, const Vec3f& ng,
                                     const Vec3f& dir, const UnitLights& lights, const RenderOptions& options) const;

  template <class F>
  void run(F&& f) const {
    arena->execute(std::forward<F>(f));
  }
};

void RayCaster::Impl::build() {
  const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
  device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (!device) throw Error("ray caster: cannot create an Embree device (error " + std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  rtcSetDeviceErrorFunction(device, embree_error, &log);
  rtc = rtcNewScene(device);
  // ROBUST: watertight traversal, so exact depth images have no cracks along shared edges.
  rtcSetSceneFlags(rtc, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(rtc, RTC_BUILD_QUALITY_MEDIUM);
  check("creating the scene");

  for (std::size_t m = 0; m < scene.meshes.size(); ++m) {
    const Mesh& mesh = scene.meshes[m];
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    // New (Embree-owned) buffers take care of the padding Embree's 16-byte loads need.
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), std::max<std::size_t>(mesh.positions.size(), 1)));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), mesh.triangle_count()));
    check("allocating geometry buffers");
    if (!v || (!idx && mesh.triangle_count() > 0)) throw Error("ray caster: out of memory for mesh '" + mesh.name + "'");
    for (std::size_t i = 0; i < mesh.positions.size(); ++i)
      for (int k = 0; k < 3; ++k) v[3 * i + static_cast<std::size_t>(k)] = mesh.positions[i][k];
    std::copy(mesh.indices.begin(), mesh.indices.end(), idx);
    rtcCommitGeometry(geom);
    const unsigned id = rtcAttachGeometry(rtc, geom);
    rtcReleaseGeometry(geom);
    if (id != m) throw Error("ray caster: unexpected Embree geometry id");
  }
  if (!scene.spheres.empty()) {
    RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4,
                                                          4 * sizeof(float), scene.spheres.size()));
    check("allocating sphere buffers");
    for (std::size_t i = 0; i < scene.spheres.size(); ++i) {
      const Sphere& s = scene.spheres[i];
      v[4 * i] = s.center.x();
      v[4 * i + 1] = s.center.y();
      v[4 * i + 2] = s.center.z();
      v[4 * i + 3] = s.radius;
    }
    rtcCommitGeometry(geom);
    sphere_geometry = rtcAttachGeometry(rtc, geom);
    rtcReleaseGeometry(geom);
  }
  arena = std::make_unique<tbb::task_arena>(threads > 0 ? threads : int{tbb::task_arena::automatic});
  arena->execute([&] { rtcCommitScene(rtc); });
  check("building the BVH");
}

Resolved RayCaster::Impl::resolve(const Vec3d& o, const Vec3d& d, std::uint32_t geom, std::uint32_t prim, float t_embree) const {
  Resolved r;
  if (geom == sphere_geometry) {
    const Sphere& s = scene.spheres[prim];
    const Vec3d c = s.center.cast<double>();
    const Vec3d oc = o - c;
    const double a = d.squaredNorm(), b = oc.dot(d), cc = oc.squaredNorm() - double(s.radius) * double(s.radius);
    const double disc = std::max(0.0, b * b - a * cc);
    const double sq = std::sqrt(disc);
    r.t = (-b - sq) / a;
    if (r.t <= 0.0) {  // origin inside the sphere
      r.t = (-b + sq) / a;
      r.front_face = false;
    }
    const Vec3d n = (o + r.t * d - c).normalized();
    r.normal_world = n.dot(d) > 0 ? -n : n;
    r.shading_world = r.normal_world;
    return r;
  }
  const Mesh& mesh = scene.meshes[geom];
  const std::uint32_t i0 = mesh.indices[3 * prim], i1 = mesh.indices[3 * prim + 1], i2 = mesh.indices[3 * prim + 2];
  const Vec3d v0 = mesh.positions[i0].cast<double>();
  const Vec3d e1 = mesh.positions[i1].cast<double>() - v0;
  const Vec3d e2 = mesh.positions[i2].cast<double>() - v0;
  // Möller–Trumbore in double: distance and barycentrics of the primitive Embree chose.
  const Vec3d pvec = d.cross(e2);
  const double det = e1.dot(pvec);
  const Vec3d n_raw = e1.cross(e2);
  if (std::abs(det) > 1e-300) {
    const Vec3d tvec = o - v0;
    const Vec3d qvec = tvec.cross(e1);
    r.t = e2.dot(qvec) / det;
    r.b1 = std::clamp(tvec.dot(pvec) / det, 0.0, 1.0);
    r.b2 = std::clamp(d.dot(qvec) / det, 0.0, 1.0 - r.b1);
  } else {
    r.t = t_embree;
  }
  const bool back = n_raw.dot(d) > 0;
  r.front_face = !back;
  const double nn = n_raw.norm();
  r.normal_world = nn > 0 ? Vec3d((back ? -n_raw : n_raw) / nn) : Vec3d(-d.normalized());
  if (!mesh.normals.empty()) {
    const double b0 = 1.0 - r.b1 - r.b2;
    Vec3d s = b0 * mesh.normals[i0].cast<double>() + r.b1 * mesh.normals[i1].cast<double>() +
              r.b2 * mesh.normals[i2].cast<double>();
    const double sn = s.norm();
    if (sn > 1e-12) {
      s /= sn;
      // Keep the shading normal on the side the camera sees, like the geometric one.
      r.shading_world = s.dot(r.normal_world) < 0 ? -s : s;
    } else {
      r.shading_world = r.normal_world;
    }
  } else {
    r.shading_world = r.normal_world;
  }
  return r;
}

Resolved RayCaster::Impl::resolve_float(const Vec3d& d, std::uint32_t geom, std::uint32_t prim, float u, float v, float t,
                                        const Vec3f& ng) const {
  Resolved r;
  r.t = t;
  r.b1 = std::clamp(double(u), 0.0, 1.0);  // clamped as resolve() clamps them
  r.b2 = std::clamp(double(v), 0.0, 1.0 - r.b1);
  const Vec3d n = ng.cast<double>();
  const double nn = n.norm();
  r.front_face = !(n.dot(d) > 0);
  r.normal_world = nn > 0 ? Vec3d((r.front_face ? n : Vec3d(-n)) / nn) : Vec3d(-d.normalized());
  r.shading_world = r.normal_world;
  const Mesh& mesh = scene.meshes[geom];
  if (!mesh.normals.empty()) {
    const std::uint32_t i0 = mesh.indices[3 * prim], i1 = mesh.indices[3 * prim + 1], i2 = mesh.indices[3 * prim + 2];
    const Vec3d s = (1.0 - r.b1 - r.b2) * mesh.normals[i0].cast<double>() + r.b1 * mesh.normals[i1].cast<double>() +
                    r.b2 * mesh.normals[i2].cast<double>();
    const double sn = s.norm();
    if (sn > 1e-12) r.shading_world = s.dot(r.normal_world) < 0 ? Vec3d(-s / sn) : Vec3d(s / sn);
  }
  return r;
}

SurfaceShade RayCaster::Impl::surface_albedo(const Resolved& r, std::uint32_t geom, std::uint32_t prim) const {
  SurfaceShade out;
  Vec4f base(1.f, 1.f, 1.f, 1.f);
  Eigen::Vector2f uv(0.f, 0.f);
  int material = -1;
  if (geom == sphere_geometry) {
    const Sphere& s = scene.spheres[prim];
    out.instance = s.instance_id;
    material = s.material;
  } else {
    const Mesh& mesh = scene.meshes[geom];
    out.instance = mesh.instance_id;
    material = mesh.material;
    const std::uint32_t i0 = mesh.indices[3 * prim], i1 = mesh.indices[3 * prim + 1], i2 = mesh.indices[3 * prim + 2];
    const auto b1 = static_cast<float>(r.b1), b2 = static_cast<float>(r.b2), b0 = 1.f - b1 - b2;
    const int set = material >= 0 ? scene.materials[static_cast<std::size_t>(material)].texcoord : 0;
    const auto& uvs = (set == 1 && !mesh.uv1.empty()) ? mesh.uv1 : mesh.uv0;
    if (!uvs.empty()) uv = b0 * uvs[i0] + b1 * uvs[i1] + b2 * uvs[i2];
    if (!mesh.colors.empty()) base = (b0 * mesh.colors[i0] + b1 * mesh.colors[i1] + b2 * mesh.colors[i2]);
  }
  if (material >= 0) {
    const Material& mat = scene.materials[static_cast<std::size_t>(material)];
    base = base.cwiseProduct(mat.base_color);
    if (mat.base_color_texture >= 0)
      base = base.cwiseProduct(sample_texture(scene.textures[static_cast<std::size_t>(mat.base_color_texture)], uv));
  }
  out.uv = uv;
  out.material = material;
  out.albedo = base.head<3>().cwiseMax(0.f);
  return out;
}

SurfaceShade RayCaster::Impl::shade_surface(const Resolved& r, std::uint32_t geom, std::uint32_t prim,
                                            const RenderOptions& options) const {
  SurfaceShade out = surface_albedo(r, geom, prim);
  const Vec3f albedo = out.albedo;
  if (options.shading == Shading::kAlbedo) {
    out.color = albedo;
  } else {
    const Vec3f n = r.shading_world.cast<float>();
    const LambertLights& l = options.lights;
    const float light = l.ambient + l.key_intensity * std::max(0.f, n.dot(l.key_direction.normalized())) +
                        l.fill_intensity * std::max(0.f, n.dot(l.fill_direction.normalized()));
    out.color = albedo * light;
  }
  return out;
}

void RayCaster::Impl::shade_pixel(Frame& frame, std::size_t i, const Vec3d& o, const Vec3d& d, double dir_len,
                                  const Mat3d& R_camera_world, std::uint32_t geom, std::uint32_t prim, float t_embree,
                                  const RenderOptions& options) const {
  const Resolved r = resolve(o, d, geom, prim, t_embree);
  const bool color_only = options.buffers != RenderBuffers::kAll;
  if (!(r.t > 0.0) || !std::isfinite(r.t)) {  // degenerate hit at the camera centre: no surface
    if (color_only) frame.color[i].setZero();
    else frame.clear_pixel(i);
    return;
  }
  if (color_only) {
    frame.color[i] = shade_surface(r, geom, prim, options).color;
    return;
  }
  write_geometry(frame, i, r, dir_len, R_camera_world, geom, prim, shade_surface(r, geom, prim, options));
}

void RayCaster::Impl::write_geometry(Frame& frame, std::size_t i, const Resolved& r, double dir_len, const Mat3d& R_camera_world,
                                     std::uint32_t geom, std::uint32_t prim, const SurfaceShade& surface) const {
  frame.depth[i] = static_cast<float>(r.t);  // d has camera-frame z = 1, so t is the z-depth
  frame.range[i] = static_cast<float>(r.t * dir_len);
  frame.normal[i] = (R_camera_world * r.normal_world).normalized().cast<float>();
  frame.shading_normal[i] = (R_camera_world * r.shading_world).normalized().cast<float>();
  frame.geometry[i] = geom;
  frame.primitive[i] = prim;
  frame.instance[i] = surface.instance;
  frame.uv[i] = surface.uv;
  frame.albedo[i] = surface.albedo;
  frame.color[i] = surface.color;
}

Vec3f RayCaster::Impl::measured_color(std::uint32_t geom, std::uint32_t prim, float u, float v, const Vec3f& ng,
                                      const Vec3f& dir, const UnitLights& lights, const RenderOptions& options) const {
  // The albedo as in shade_surface, from float barycentrics clamped as resolve() clamps them.
  const Mesh& mesh = scene.meshes[geom];
  const std::uint32_t i0 = mesh.indices[3 * prim], i1 = mesh.indices[3 * prim + 1], i2 = mesh.indices[3 * prim + 2];
  const float b1 = std::clamp(u, 0.f, 1.f), b2 = std::clamp(v, 0.f, 1.f - b1), b0 = 1.f - b1 - b2;
  Vec4f base(1.f, 1.f, 1.f, 1.f);
  if (!mesh.colors.empty()) base = b0 * mesh.colors[i0] + b1 * mesh.colors[i1] + b2 * mesh.colors[i2];
  if (mesh.material >= 0) {
    const Material& mat = scene.materials[static_cast<std::size_t>(mesh.material)];
    base = base.cwiseProduct(mat.base_color);
    if (mat.base_color_texture >= 0) {
      const auto& uvs = (mat.texcoord == 1 && !mesh.uv1.empty()) ? mesh.uv1 : mesh.uv0;
      const Eigen::Vector2f uv = uvs.empty() ? Eigen::Vector2f(0.f, 0.f) : Eigen::Vector2f(b0 * uvs[i0] + b1 * uvs[i1] + b2 * uvs[i2]);
      base = base.cwiseProduct(sample_texture(scene.textures[static_cast<std::size_t>(mat.base_color_texture)], uv));
    }
  }
  const Vec3f albedo = base.head<3>().cwiseMax(0.f);
  if (options.shading == Shading::kAlbedo) return albedo;
  // Shading normal on the side the ray comes from, like the geometric one (resolve()).
  const Vec3f facing = ng.dot(dir) > 0.f ? Vec3f(-ng) : ng;
  Vec3f n = facing;
  if (!mesh.normals.empty()) {
    const Vec3f s = b0 * mesh.normals[i0] + b1 * mesh.normals[i1] + b2 * mesh.normals[i2];
    if (s.squaredNorm() > 1e-24f) n = s.dot(facing) < 0.f ? Vec3f(-s) : s;
  }
  const float n2 = n.squaredNorm();
  n = n2 > 0.f ? Vec3f(n / std::sqrt(n2)) : Vec3f(-dir.normalized());
  const LambertLights& l = options.lights;
  const float light = l.ambient + l.key_intensity * std::max(0.f, n.dot(lights.key)) +
                      l.fill_intensity * std::max(0.f, n.dot(lights.fill));
  return albedo * light;
}

void Frame::resize(int w, int h) {
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  width = w;
  height = h;
  if (depth.size() == n) return;
  depth.resize(n);
  range.resize(n);
  normal.resize(n);
  shading_normal.resize(n);
  instance.resize(n);
  geometry.resize(n);
  primitive.resize(n);
  uv.resize(n);
  albedo.resize(n);
  color.resize(n);
}

void Frame::clear_pixel(std::size_t i) {
  depth[i] = 0.f;
  range[i] = 0.f;
  normal[i].setZero();
  shading_normal[i].setZero();
  instance[i] = 0;
  geometry[i] = kNoHit;
  primitive[i] = kNoHit;
  uv[i].setZero();
  albedo[i].setZero();
  color[i].setZero();
}

RayCaster::RayCaster(const Scene& scene, int threads) : impl_(std::make_unique<Impl>(scene, threads)) {
  if (threads < 0) throw Error("ray caster: thread count must be >= 0");
  impl_->build();
}

RayCaster::~RayCaster() = default;

const Scene& RayCaster::scene() const { return impl_->scene; }
int RayCaster::threads() const { return impl_->threads; }

namespace {

// One row's camera pose: all rows share it for a global shutter, each row has its own for a
// rolling shutter (RayCaster::render_rows).
struct RowPose {
  Vec3d origin;
  Mat3d R_world_camera;
  Mat3d R_camera_world;
};

RowPose row_pose(const Mat4d& T_world_camera) {
  if (!T_world_camera.allFinite()) throw Error("camera pose is not finite");
  const Mat3d R = T_world_camera.topLeftCorner<3, 3>();
  return {T_world_camera.topRightCorner<3, 1>(), R, R.transpose()};
}

struct CameraRays {
  std::vector<RowPose> rows;  ///< one pose (every row), or one per image row
  const PinholeIntrinsics& k;
  std::shared_ptr<const PixelRays> rays;  ///< every pixel's ray, computed once per camera
  /// (Packet lanes past the image's edge carry no ray that is cast; they get the formula's.)
  [[nodiscard]] Vec3d camera_dir(int u, int v) const { return u < k.width && v < k.height ? (*rays)(u, v) : k.ray_z1(u, v); }
  /// Row v's pose (lanes below the image take the last row's; they are not cast).
  [[nodiscard]] const RowPose& row(int v) const {
    return rows.size() == 1 ? rows[0] : rows[static_cast<std::size_t>(std::min(v, k.height - 1))];
  }
};

CameraRays camera_rays(const PinholeIntrinsics& k, std::span<const Mat4d> T_world_camera_rows) {
  k.validate("camera intrinsics");
  CameraRays cam{{}, k, pixel_rays(k)};
  cam.rows.reserve(T_world_camera_rows.size());
  for (const Mat4d& T : T_world_camera_rows) cam.rows.push_back(row_pose(T));
  return cam;
}

CameraRays camera_rays(const PinholeIntrinsics& k, const Mat4d& T_world_camera) {
  return camera_rays(k, std::span<const Mat4d>(&T_world_camera, 1));
}

void fill_packet(RTCRayHit16& rh, int (&valid)[16], const CameraRays& cam, int u0, int v0, float near_clip) {
  for (int j = 0; j < 16; ++j) {
    const int u = u0 + j % kBlock, v = v0 + j / kBlock;
    valid[j] = (u < cam.k.width && v < cam.k.height) ? -1 : 0;
    const RowPose& pose = cam.row(v);
    const Vec3d d = pose.R_world_camera * cam.camera_dir(u, v);
    rh.ray.org_x[j] = static_cast<float>(pose.origin.x());
    rh.ray.org_y[j] = static_cast<float>(pose.origin.y());
    rh.ray.org_z[j] = static_cast<float>(pose.origin.z());
    rh.ray.dir_x[j] = static_cast<float>(d.x());
    rh.ray.dir_y[j] = static_cast<float>(d.y());
    rh.ray.dir_z[j] = static_cast<float>(d.z());
    rh.ray.tnear[j] = near_clip;  // directions have camera z = 1, so t is z
    rh.ray.tfar[j] = std::numeric_limits<float>::infinity();
    rh.ray.time[j] = 0.f;
    rh.ray.mask[j] = 0xFFFFFFFFu;
    rh.ray.id[j] = static_cast<unsigned>(j);
    rh.ray.flags[j] = 0;
    rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID[j] = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
  }
}

RTCRayHit single_ray(const Vec3d& o, const Vec3d& d, double t_near, double t_far) {
  RTCRayHit rh{};
  rh.ray.org_x = static_cast<float>(o.x());
  rh.ray.org_y = static_cast<float>(o.y());
  rh.ray.org_z = static_cast<float>(o.z());
  rh.ray.dir_x = static_cast<float>(d.x());
  rh.ray.dir_y = static_cast<float>(d.y());
  rh.ray.dir_z = static_cast<float>(d.z());
  rh.ray.tnear = static_cast<float>(t_near);
  rh.ray.tfar = std::isfinite(t_far) ? static_cast<float>(t_far) : std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

int tile_count(int size) { return (size + kTile - 1) / kTile; }

// Occlusion rays leave the surface this far (relative to the point's magnitude, at least 1 m)
// along the geometric normal, so that a float ray does not hit its own surface.
constexpr double kShadowOffset = 1e-4;

// The occlusion ray toward a light, the same float ray in both paths. False when the light
// cannot light the point (behind the surface, outside its cone or range): no ray is cast.
bool shadow_ray(const PbrHit& hit, const ShadingLight& light, RTCRay& ray) {
  const Incident in = incident(light, hit.p);
  if (!(in.irradiance.maxCoeff() > 0.f) || !faces_light(hit.r.normal_world, hit.r.shading_world.cast<float>(), in.l))
    return false;
  const double offset = kShadowOffset * std::max(1.0, hit.p.cwiseAbs().maxCoeff());
  const double t_far = std::isfinite(in.distance) ? in.distance - 2.0 * offset : in.distance;
  if (!(t_far > 0.0)) return false;  // the light on the surface: it lights nothing
  const Vec3d o = hit.p + offset * hit.r.normal_world;
  ray.org_x = static_cast<float>(o.x());
  ray.org_y = static_cast<float>(o.y());
  ray.org_z = static_cast<float>(o.z());
  ray.dir_x = static_cast<float>(in.l.x());
  ray.dir_y = static_cast<float>(in.l.y());
  ray.dir_z = static_cast<float>(in.l.z());
  ray.tnear = 0.f;
  ray.tfar = std::isfinite(t_far) ? static_cast<float>(t_far) : std::numeric_limits<float>::infinity();
  return true;
}

// An occlusion ray's fixed fields; shadow_ray() fills in the rest.
RTCRay shadow_ray_template() {
  RTCRay ray{};
  ray.mask = 0xFFFFFFFFu;
  return ray;
}

void set_lane(RTCRay16& packet, int j, const RTCRay& one) {
  packet.org_x[j] = one.org_x;
  packet.org_y[j] = one.org_y;
  packet.org_z[j] = one.org_z;
  packet.dir_x[j] = one.dir_x;
  packet.dir_y[j] = one.dir_y;
  packet.dir_z[j] = one.dir_z;
  packet.tnear[j] = one.tnear;
  packet.tfar[j] = one.tfar;
  packet.time[j] = 0.f;
  packet.mask[j] = one.mask;
  packet.id[j] = static_cast<unsigned>(j);
  packet.flags[j] = 0;
}

}  // namespace

PbrSurface RayCaster::Impl::pbr_surface(const PbrHit& hit, const SurfaceShade& s) const {
  PbrSurface out;
  out.base_color = s.albedo;
  if (s.material < 0) return out;  // the default material: a rough white dielectric
  const Material& mat = scene.materials[static_cast<std::size_t>(s.material)];
  out.metallic = mat.metallic;
  out.roughness = mat.roughness;
  out.specular = mat.specular;
  if (mat.metallic_roughness_texture < 0) return out;
  Eigen::Vector2f uv = s.uv;  // the base colour's set (spheres: (0, 0)); another set is interpolated here
  if (mat.metallic_roughness_texcoord != mat.texcoord && hit.geom != sphere_geometry) {
    const Mesh& mesh = scene.meshes[hit.geom];
    const auto& uvs = (mat.metallic_roughness_texcoord == 1 && !mesh.uv1.empty()) ? mesh.uv1 : mesh.uv0;
    const std::uint32_t i0 = mesh.indices[3 * hit.prim], i1 = mesh.indices[3 * hit.prim + 1], i2 = mesh.indices[3 * hit.prim + 2];
    const auto b1 = static_cast<float>(hit.r.b1), b2 = static_cast<float>(hit.r.b2), b0 = 1.f - b1 - b2;
    uv = uvs.empty() ? Eigen::Vector2f(0.f, 0.f) : Eigen::Vector2f(b0 * uvs[i0] + b1 * uvs[i1] + b2 * uvs[i2]);
  }
  // glTF 2.0 §3.9.2: roughness in G, metalness in B, linear, multiplying the factors.
  const Vec4f texel = sample_texture_linear(scene.textures[static_cast<std::size_t>(mat.metallic_roughness_texture)], uv);
  out.roughness = std::clamp(out.roughness * texel.y(), 0.f, 1.f);
  out.metallic = std::clamp(out.metallic * texel.z(), 0.f, 1.f);
  return out;
}

void RayCaster::Impl::shade_pixel_pbr(Frame& frame, std::size_t i, const PbrHit& hit, std::uint64_t visible,
                                      const Mat3d& R_camera_world, const RenderOptions& options, const PbrLights& lights) const {
  SurfaceShade surface = surface_albedo(hit.r, hit.geom, hit.prim);
  const Vec3f v = (-hit.d).normalized().cast<float>();
  surface.color = pbr_radiance(lights, pbr_surface(hit, surface), hit.p, hit.r.shading_world.cast<float>(), v, visible);
  if (options.buffers != RenderBuffers::kAll) frame.color[i] = surface.color;
  else write_geometry(frame, i, hit.r, hit.dir_len, R_camera_world, hit.geom, hit.prim, surface);
}

// pbr: the primary hits of a tile, then one occlusion ray per (hit, light) that can light it, as
// 16-wide packets over the same 4x4 blocks (rtcOccluded16), or one by one on the single-ray
// path; both cast the same float rays. Hits are resolved in double, except kColorMeasurement's
// mesh hits (Embree's float hit, as the Lambert path shades them).
void RayCaster::Impl::render_pbr_tile(Frame& frame, const CameraRays& cam, int tu, int tv, float near_clip,
                                      const RenderOptions& options, const PbrLights& lights, RTCIntersectContext& ctx,
                                      PbrHit (&hits)[16]) const {
  const PinholeIntrinsics& k = cam.k;
  const bool color_only = options.buffers != RenderBuffers::kAll;
  const auto clear = [&](std::size_t i) {
    if (color_only) frame.color[i].setZero();
    else frame.clear_pixel(i);
  };
  const bool measurement = options.buffers == RenderBuffers::kColorMeasurement;
  // `pose`: the pose of the hit's image row (one for the frame, or one per row: rolling shutter).
  const auto make_hit = [&](const RowPose& pose, const Vec3d& dc, std::uint32_t geom, std::uint32_t prim, float t_embree, float bu,
                            float bv, const Vec3f& ng) {
    PbrHit h;
    h.d = pose.R_world_camera * dc;
    h.dir_len = dc.norm();
    h.geom = geom;
    h.prim = prim;
    h.r = measurement && geom != sphere_geometry ? resolve_float(h.d, geom, prim, bu, bv, t_embree, ng)
                                                 : resolve(pose.origin, h.d, geom, prim, t_embree);
    h.hit = h.r.t > 0.0 && std::isfinite(h.r.t);  // else the camera centre on a surface: nothing seen
    h.p = pose.origin + h.r.t * h.d;
    return h;
  };
  if (options.path == RayPath::kSingle) {
    for (int v = tv; v < std::min(tv + kTile, k.height); ++v)
      for (int u = tu; u < std::min(tu + kTile, k.width); ++u) {
        const std::size_t i = frame.index(u, v);
        const Vec3d dc = cam.camera_dir(u, v);
        const RowPose& pose = cam.row(v);
        RTCRayHit rh = single_ray(pose.origin, pose.R_world_camera * dc, near_clip, std::numeric_limits<double>::infinity());
        rtcIntersect1(rtc, &ctx, &rh);
        const PbrHit hit = rh.hit.geomID == RTC_INVALID_GEOMETRY_ID
                               ? PbrHit{}
                               : make_hit(pose, dc, rh.hit.geomID, rh.hit.primID, rh.ray.tfar, rh.hit.u, rh.hit.v,
                                          Vec3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z));
        if (!hit.hit) {
          clear(i);
          continue;
        }
        std::uint64_t visible = 0;
        for (std::size_t l = 0; l < lights.lights.size(); ++l) {
          RTCRay ray = shadow_ray_template();
          if (!shadow_ray(hit, lights.lights[l], ray)) continue;
          rtcOccluded1(rtc, &ctx, &ray);
          if (ray.tfar >= 0.f) visible |= std::uint64_t{1} << l;  // Embree sets tfar = -inf when blocked
        }
        shade_pixel_pbr(frame, i, hit, visible, pose.R_camera_world, options, lights);
      }
    return;
  }
  const RTCRay inactive = shadow_ray_template();  // a lane that casts nothing
  for (int b = 0; b < 4; ++b) {
    const int u0 = tu + (b % 2) * kBlock, v0 = tv + (b / 2) * kBlock;
    if (u0 >= k.width || v0 >= k.height) continue;
    alignas(64) RTCRayHit16 rh;
    alignas(64) int valid[16];
    fill_packet(rh, valid, cam, u0, v0, near_clip);
    rtcIntersect16(valid, rtc, &ctx, &rh);
    for (int j = 0; j < 16; ++j) {
      hits[j].hit = false;
      if (valid[j] && rh.hit.geomID[j] != RTC_INVALID_GEOMETRY_ID)
        hits[j] = make_hit(cam.row(v0 + j / kBlock), cam.camera_dir(u0 + j % kBlock, v0 + j / kBlock), rh.hit.geomID[j], rh.hit.primID[j], rh.ray.tfar[j],
                           rh.hit.u[j], rh.hit.v[j], Vec3f(rh.hit.Ng_x[j], rh.hit.Ng_y[j], rh.hit.Ng_z[j]));
    }
    std::uint64_t visible[16] = {};
    for (std::size_t l = 0; l < lights.lights.size(); ++l) {
      alignas(64) RTCRay16 shadow;
      alignas(64) int active[16];
      bool any = false;
      for (int j = 0; j < 16; ++j) {
        RTCRay one = inactive;
        const bool cast = hits[j].hit && shadow_ray(hits[j], lights.lights[l], one);
        active[j] = cast ? -1 : 0;
        any = any || cast;
        set_lane(shadow, j, one);
      }
      if (!any) continue;
      rtcOccluded16(active, rtc, &ctx, &shadow);
      for (int j = 0; j < 16; ++j)
        if (active[j] && shadow.tfar[j] >= 0.f) visible[j] |= std::uint64_t{1} << l;
    }
    for (int j = 0; j < 16; ++j) {
      if (!valid[j]) continue;
      const std::size_t i = frame.index(u0 + j % kBlock, v0 + j / kBlock);
      if (hits[j].hit) shade_pixel_pbr(frame, i, hits[j], visible[j], cam.row(v0 + j / kBlock).R_camera_world, options, lights);
      else clear(i);
    }
  }
}

Frame RayCaster::render(const PinholeIntrinsics& k, const Mat4d& T_world_camera, const RenderOptions& options) const {
  Frame frame;
  render(k, T_world_camera, options, frame);
  return frame;
}

void RayCaster::render(const PinholeIntrinsics& k, const Mat4d& T_world_camera, const RenderOptions& options,
                       Frame& frame) const {
  render_rows(k, std::span<const Mat4d>(&T_world_camera, 1), options, frame);
}

void RayCaster::render_rows(const PinholeIntrinsics& k, std::span<const Mat4d> T_world_camera_rows,
                            const RenderOptions& options, Frame& frame) const {
  if (T_world_camera_rows.size() != 1 && T_world_camera_rows.size() != static_cast<std::size_t>(std::max(k.height, 0)))
    throw Error("render: " + std::to_string(T_world_camera_rows.size()) + " row poses for an image of " +
                std::to_string(k.height) + " rows (need 1 or one per row)");
  const CameraRays cam = camera_rays(k, T_world_camera_rows);
  if (!std::isfinite(options.near_clip) || options.near_clip < 0) throw Error("render: near_clip must be finite and >= 0");
  const auto near_clip = static_cast<float>(options.near_clip);
  frame.resize(k.width, k.height);
  const int tiles_x = tile_count(k.width), tiles = tiles_x * tile_count(k.height);
  const Impl& impl = *impl_;
  const auto clear = [&frame, color_only = options.buffers != RenderBuffers::kAll](std::size_t i) {
    if (color_only) frame.color[i].setZero();
    else frame.clear_pixel(i);
  };
  // kColorMeasurement: mesh hits are shaded at Embree's float hit, spheres as in kColor.
  const bool measurement = options.buffers == RenderBuffers::kColorMeasurement;
  const UnitLights lights{options.lights.key_direction.normalized(), options.lights.fill_direction.normalized()};
  const auto shade_measured = [&](std::size_t i, std::uint32_t geom, std::uint32_t prim, float u, float v, const Vec3f& ng,
                                  const Vec3f& dir, float t) {
    if (!(t > 0.f)) frame.color[i].setZero();  // the camera centre on a surface: nothing seen, as in shade_pixel
    else frame.color[i] = impl.measured_color(geom, prim, u, v, ng, dir, lights, options);
  };
  const bool pbr = options.shading == Shading::kPbr;
  const PbrLights pbr_lit = pbr ? pbr_lights(impl.scene, options.lights) : PbrLights{};
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles), [&](const tbb::blocked_range<int>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      PbrHit pbr_hits[16];
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        const int tu = (tile % tiles_x) * kTile, tv = (tile / tiles_x) * kTile;
        if (pbr) {
          impl.render_pbr_tile(frame, cam, tu, tv, near_clip, options, pbr_lit, ctx, pbr_hits);
          continue;
        }
        if (options.path == RayPath::kSingle) {
          for (int v = tv; v < std::min(tv + kTile, k.height); ++v)
            for (int u = tu; u < std::min(tu + kTile, k.width); ++u) {
              const RowPose& pose = cam.row(v);
              const Vec3d dc = cam.camera_dir(u, v);
              const Vec3d d = pose.R_world_camera * dc;
              RTCRayHit rh = single_ray(pose.origin, d, near_clip, std::numeric_limits<double>::infinity());
              rtcIntersect1(impl.rtc, &ctx, &rh);
              if (measurement && rh.hit.geomID != RTC_INVALID_GEOMETRY_ID && rh.hit.geomID != impl.sphere_geometry)
                shade_measured(frame.index(u, v), rh.hit.geomID, rh.hit.primID, rh.hit.u, rh.hit.v,
                               Vec3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z), Vec3f(rh.ray.dir_x, rh.ray.dir_y, rh.ray.dir_z),
                               rh.ray.tfar);
              else if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID)
                impl.shade_pixel(frame, frame.index(u, v), pose.origin, d, dc.norm(), pose.R_camera_world, rh.hit.geomID,
                                 rh.hit.primID, rh.ray.tfar, options);
              else
                clear(frame.index(u, v));
            }
          continue;
        }
        for (int b = 0; b < 4; ++b) {
          const int u0 = tu + (b % 2) * kBlock, v0 = tv + (b / 2) * kBlock;
          if (u0 >= k.width || v0 >= k.height) continue;
          alignas(64) RTCRayHit16 rh;
          alignas(64) int valid[16];
          fill_packet(rh, valid, cam, u0, v0, near_clip);
          rtcIntersect16(valid, impl.rtc, &ctx, &rh);
          for (int j = 0; j < 16; ++j) {
            if (!valid[j]) continue;
            const int u = u0 + j % kBlock, v = v0 + j / kBlock;
            if (rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) {
              clear(frame.index(u, v));
              continue;
            }
            if (measurement && rh.hit.geomID[j] != impl.sphere_geometry) {
              shade_measured(frame.index(u, v), rh.hit.geomID[j], rh.hit.primID[j], rh.hit.u[j], rh.hit.v[j],
                             Vec3f(rh.hit.Ng_x[j], rh.hit.Ng_y[j], rh.hit.Ng_z[j]),
                             Vec3f(rh.ray.dir_x[j], rh.ray.dir_y[j], rh.ray.dir_z[j]), rh.ray.tfar[j]);
              continue;
            }
            const Vec3d dc = cam.camera_dir(u, v);
            const RowPose& pose = cam.row(v);
            impl.shade_pixel(frame, frame.index(u, v), pose.origin, pose.R_world_camera * dc, dc.norm(), pose.R_camera_world,
                             rh.hit.geomID[j], rh.hit.primID[j], rh.ray.tfar[j], options);
          }
        }
      }
    });
  });
  impl_->check("rendering");
}

void RayCaster::render_depth_only(const PinholeIntrinsics& k, const Mat4d& T_world_camera, std::vector<float>& depth) const {
  const CameraRays cam = camera_rays(k, T_world_camera);
  depth.assign(k.pixel_count(), 0.f);
  const int tiles_x = tile_count(k.width), tiles = tiles_x * tile_count(k.height);
  const Impl& impl = *impl_;
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, tiles), [&](const tbb::blocked_range<int>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      for (int tile = range.begin(); tile != range.end(); ++tile) {
        const int tu = (tile % tiles_x) * kTile, tv = (tile / tiles_x) * kTile;
        for (int b = 0; b < 4; ++b) {
          const int u0 = tu + (b % 2) * kBlock, v0 = tv + (b / 2) * kBlock;
          if (u0 >= k.width || v0 >= k.height) continue;
          alignas(64) RTCRayHit16 rh;
          alignas(64) int valid[16];
          fill_packet(rh, valid, cam, u0, v0, static_cast<float>(RenderOptions{}.near_clip));
          rtcIntersect16(valid, impl.rtc, &ctx, &rh);
          for (int j = 0; j < 16; ++j)
            if (valid[j] && rh.hit.geomID[j] != RTC_INVALID_GEOMETRY_ID)
              depth[static_cast<std::size_t>(v0 + j / kBlock) * static_cast<std::size_t>(k.width) +
                    static_cast<std::size_t>(u0 + j % kBlock)] = rh.ray.tfar[j];
        }
      }
    });
  });
  impl_->check("rendering depth");
}

void RayCaster::intersect(std::span<const WorldRay> rays, std::span<WorldHit> hits) const {
  if (hits.size() != rays.size()) throw Error("ray caster: intersect needs one hit slot per ray");
  const Impl& impl = *impl_;
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), 256), [&](const tbb::blocked_range<std::size_t>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        const WorldRay& ray = rays[i];
        WorldHit& hit = hits[i];
        hit = WorldHit{};
        if (!ray.origin.allFinite() || !ray.direction.allFinite() || ray.direction.squaredNorm() == 0.0) continue;
        RTCRayHit rh = single_ray(ray.origin, ray.direction, ray.t_near, ray.t_far);
        rtcIntersect1(impl.rtc, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        const Resolved r = impl.resolve(ray.origin, ray.direction, rh.hit.geomID, rh.hit.primID, rh.ray.tfar);
        hit.t = r.t;
        hit.geometry = rh.hit.geomID;
        hit.primitive = rh.hit.primID;
        hit.normal = r.normal_world;
        hit.front_face = r.front_face;
        hit.instance = rh.hit.geomID == impl.sphere_geometry ? impl.scene.spheres[rh.hit.primID].instance_id
                                                              : impl.scene.meshes[rh.hit.geomID].instance_id;
      }
    });
  });
  impl_->check("intersecting rays");
}

void RayCaster::intersect_coherent(std::span<const WorldRay> rays, std::span<WorldHit> hits) const {
  if (hits.size() != rays.size()) throw Error("ray caster: intersect needs one hit slot per ray");
  const Impl& impl = *impl_;
  const std::size_t packets = (rays.size() + 15) / 16;
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, packets, 16), [&](const tbb::blocked_range<std::size_t>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      for (std::size_t p = range.begin(); p != range.end(); ++p) {
        alignas(64) RTCRayHit16 rh;
        alignas(64) int valid[16];
        for (int j = 0; j < 16; ++j) {
          const std::size_t i = 16 * p + static_cast<std::size_t>(j);
          const bool usable = i < rays.size() && rays[i].origin.allFinite() && rays[i].direction.allFinite() &&
                              rays[i].direction.squaredNorm() != 0.0;
          valid[j] = usable ? -1 : 0;
          const RTCRayHit one = usable ? single_ray(rays[i].origin, rays[i].direction, rays[i].t_near, rays[i].t_far)
                                       : single_ray(Vec3d::Zero(), Vec3d::UnitZ(), 0.0, 0.0);
          rh.ray.org_x[j] = one.ray.org_x;
          rh.ray.org_y[j] = one.ray.org_y;
          rh.ray.org_z[j] = one.ray.org_z;
          rh.ray.dir_x[j] = one.ray.dir_x;
          rh.ray.dir_y[j] = one.ray.dir_y;
          rh.ray.dir_z[j] = one.ray.dir_z;
          rh.ray.tnear[j] = one.ray.tnear;
          rh.ray.tfar[j] = one.ray.tfar;
          rh.ray.time[j] = 0.f;
          rh.ray.mask[j] = 0xFFFFFFFFu;
          rh.ray.id[j] = static_cast<unsigned>(j);
          rh.ray.flags[j] = 0;
          rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.primID[j] = RTC_INVALID_GEOMETRY_ID;
          rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect16(valid, impl.rtc, &ctx, &rh);
        for (int j = 0; j < 16; ++j) {
          const std::size_t i = 16 * p + static_cast<std::size_t>(j);
          if (i >= rays.size()) break;
          WorldHit& hit = hits[i];
          hit = WorldHit{};
          if (!valid[j] || rh.hit.geomID[j] == RTC_INVALID_GEOMETRY_ID) continue;
          const WorldRay& ray = rays[i];
          const Resolved r = impl.resolve(ray.origin, ray.direction, rh.hit.geomID[j], rh.hit.primID[j], rh.ray.tfar[j]);
          hit.t = r.t;
          hit.geometry = rh.hit.geomID[j];
          hit.primitive = rh.hit.primID[j];
          hit.normal = r.normal_world;
          hit.front_face = r.front_face;
          hit.instance = hit.geometry == impl.sphere_geometry ? impl.scene.spheres[hit.primitive].instance_id
                                                              : impl.scene.meshes[hit.geometry].instance_id;
        }
      }
    });
  });
  impl_->check("intersecting ray packets");
}

void RayCaster::occluded(std::span<const WorldRay> rays, std::span<std::uint8_t> blocked) const {
  if (blocked.size() != rays.size()) throw Error("ray caster: occluded needs one slot per ray");
  const Impl& impl = *impl_;
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rays.size(), 256), [&](const tbb::blocked_range<std::size_t>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (std::size_t i = range.begin(); i != range.end(); ++i) {
        const WorldRay& ray = rays[i];
        if (!ray.origin.allFinite() || !ray.direction.allFinite() || ray.direction.squaredNorm() == 0.0) {
          blocked[i] = 0;
          continue;
        }
        RTCRay r = single_ray(ray.origin, ray.direction, ray.t_near, ray.t_far).ray;
        rtcOccluded1(impl.rtc, &ctx, &r);
        blocked[i] = r.tfar < 0.f ? 1 : 0;  // Embree sets tfar = -inf when something is hit
      }
    });
  });
  impl_->check("occlusion rays");
}

void RayCaster::occluded_coherent(std::span<const WorldRay> rays, std::span<std::uint8_t> blocked) const {
  if (blocked.size() != rays.size()) throw Error("ray caster: occluded needs one slot per ray");
  const Impl& impl = *impl_;
  const std::size_t packets = (rays.size() + 15) / 16;
  impl.run([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, packets, 16), [&](const tbb::blocked_range<std::size_t>& range) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
      for (std::size_t p = range.begin(); p != range.end(); ++p) {
        alignas(64) RTCRay16 ray16;
        alignas(64) int valid[16];
        bool any = false;
        for (int j = 0; j < 16; ++j) {
          const std::size_t i = 16 * p + static_cast<std::size_t>(j);
          const bool usable = i < rays.size() && rays[i].origin.allFinite() && rays[i].direction.allFinite() &&
                              rays[i].direction.squaredNorm() != 0.0;
          any = any || usable;
          valid[j] = usable ? -1 : 0;
          // The same float ray as the single-ray path builds.
          const RTCRay one = usable ? single_ray(rays[i].origin, rays[i].direction, rays[i].t_near, rays[i].t_far).ray
                                    : single_ray(Vec3d::Zero(), Vec3d::UnitZ(), 0.0, 0.0).ray;
          set_lane(ray16, j, one);
        }
        if (any) rtcOccluded16(valid, impl.rtc, &ctx, &ray16);
        for (int j = 0; j < 16; ++j) {
          const std::size_t i = 16 * p + static_cast<std::size_t>(j);
          if (i >= rays.size()) break;
          blocked[i] = valid[j] && ray16.tfar[j] < 0.f ? 1 : 0;  // Embree sets tfar = -inf when something is hit
        }
      }
    });
  });
  impl_->check("occlusion ray packets");
}

}  // namespace synthreg
