#pragma once
// The Embree ray caster. One Embree scene (BVH) per Scene, built once and reused by every view;
// queries are const and thread-safe. Embree stays behind a pImpl.
//
// Primary rays go in 8x8 tiles, each tile as four 16-wide coherent packets over 4x4 pixel
// blocks, tiles in parallel. A single-ray path renders the same images (it is the reference
// the tests compare against). Embree only decides which primitive a ray hits; the hit distance,
// barycentrics and normals are then recomputed in double from the scene's vertices, so both
// paths give identical buffers and depth is exact to float rounding.
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "synthreg/camera.hpp"
#include "synthreg/frame.hpp"
#include "synthreg/scene.hpp"

namespace synthreg {

/// How `Frame::color` is computed from albedo. Albedo and Lambert are view-independent: a
/// surface point has the same colour in every view; they ignore roughness, metalness and the
/// scene's lights.
enum class Shading : std::uint8_t {
  kAlbedo,   ///< colour = albedo
  kLambert,  ///< colour = albedo · (ambient + Σ max(0, n·l) · intensity) under fixed world lights
  /// colour = outgoing radiance of the glTF 2.0 metallic-roughness BRDF under the scene's
  /// KHR_lights_punctual lights (else the Lambert lights as directional lights of the same
  /// brightness), each shadowed by an occlusion ray (synthreg/pbr.hpp for the units).
  kPbr,
};

[[nodiscard]] const char* to_string(Shading shading);
[[nodiscard]] Shading shading_from_string(const std::string& name);

/// Fixed world-frame lights of the Lambert model (directions toward the light, +Y up).
struct LambertLights {
  float ambient = 0.35f;
  Vec3f key_direction{0.3f, 1.0f, 0.2f};
  float key_intensity = 0.55f;
  Vec3f fill_direction{-0.5f, 0.4f, -0.7f};
  float fill_intensity = 0.25f;
};

enum class RayPath : std::uint8_t { kPacket16, kSingle };

/// Which `Frame` buffers a render writes.
enum class RenderBuffers : std::uint8_t {
  kAll,    ///< every buffer
  kColor,  ///< `color` only, bit-identical to kAll's; the other buffers are sized but unspecified
  /// `color` only, for a simulated colour camera (a measurement, never ground truth): shaded at
  /// Embree's float hit (its primitive, barycentrics and geometric normal) without the
  /// double-precision re-intersection. Same primitive as kAll on the same path, so the colour
  /// differs from kAll's only by float rounding of the barycentrics (up to a texel step where a
  /// nearest-filtered texture changes texel). Analytic spheres are shaded as in kColor.
  kColorMeasurement,
};

struct RenderOptions {
  /// Near clipping plane, z in metres: surfaces closer than this are not seen (a camera placed
  /// exactly on a surface would otherwise see it at depth 0).
  double near_clip = 1e-3;
  Shading shading = Shading::kLambert;
  LambertLights lights{};
  RayPath path = RayPath::kPacket16;
  /// kColor: for a caller that needs a colour image only. It skips the camera-frame normals and
  /// the other per-pixel writes, not the hit resolution. kColorMeasurement (an offset colour
  /// camera of a sensor model) also skips the hit resolution.
  RenderBuffers buffers = RenderBuffers::kAll;
};

/// A ray in world coordinates, for sensor models that cast their own rays.
struct WorldRay {
  Vec3d origin = Vec3d::Zero();
  Vec3d direction = Vec3d::UnitZ();  ///< need not be unit; `t` is in units of its length
  double t_near = 0.0;
  double t_far = std::numeric_limits<double>::infinity();
};

struct WorldHit {
  double t = 0.0;                    ///< hit distance along the ray in units of |direction|
  std::uint32_t geometry = kNoHit;   ///< kNoHit: the ray escaped
  std::uint32_t primitive = kNoHit;
  std::uint16_t instance = 0;
  Vec3d normal = Vec3d::Zero();      ///< world frame geometric normal, facing the ray origin
  bool front_face = false;           ///< the triangle's winding (CCW) normal faces the ray origin; spheres: hit from outside
  [[nodiscard]] bool hit() const { return geometry != kNoHit; }
};

class RayCaster {
 public:
  /// Builds the BVH. `threads` bounds the threads of the build and of every query (0 = all).
  /// The scene must outlive the caster. Throws synthreg::Error if Embree fails.
  explicit RayCaster(const Scene& scene, int threads = 0);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  /// Renders every buffer of `Frame` for a camera at `T_world_camera` (camera-to-world, OpenCV axes).
  [[nodiscard]] Frame render(const PinholeIntrinsics& intrinsics, const Mat4d& T_world_camera,
                             const RenderOptions& options = {}) const;
  /// The same into an existing frame, reusing its buffers (no allocation when the size matches).
  /// Every pixel is written.
  void render(const PinholeIntrinsics& intrinsics, const Mat4d& T_world_camera, const RenderOptions& options,
              Frame& frame) const;

  /// The same for a rolling shutter: row v of the image is seen from T_world_camera_rows[v]
  /// (one pose per row, or a single pose for every row, which is `render`). Packets then mix
  /// the rows' origins; the single-ray path gives the same buffers. Throws synthreg::Error for
  /// another number of poses or a non-finite pose.
  void render_rows(const PinholeIntrinsics& intrinsics, std::span<const Mat4d> T_world_camera_rows,
                   const RenderOptions& options, Frame& frame) const;

  /// Depth only, straight from Embree's float hit distance with packets: the throughput ceiling
  /// the full render path is benchmarked against. `depth` is resized to width*height.
  void render_depth_only(const PinholeIntrinsics& intrinsics, const Mat4d& T_world_camera,
                         std::vector<float>& depth) const;

  /// Closest hits of arbitrary rays (single-ray queries in parallel, results in input order).
  void intersect(std::span<const WorldRay> rays, std::span<WorldHit> hits) const;
  /// The same hits as `intersect`, cast as 16-wide coherent packets of consecutive rays (order
  /// the rays so that neighbours are close in origin and direction). Embree picks the primitive
  /// by its packet traversal, which may differ from the single-ray path only for rays that
  /// graze a shared edge; distances and normals are resolved the same way.
  void intersect_coherent(std::span<const WorldRay> rays, std::span<WorldHit> hits) const;
  /// Whether anything lies on each ray between t_near and t_far.
  void occluded(std::span<const WorldRay> rays, std::span<std::uint8_t> blocked) const;
  /// The same answers as `occluded`, cast as 16-wide coherent packets of consecutive rays (order
  /// the rays so that neighbours are close in origin and direction). Rays with a zero or
  /// non-finite direction or origin are inactive lanes and report 0, as in `occluded`.
  void occluded_coherent(std::span<const WorldRay> rays, std::span<std::uint8_t> blocked) const;

  [[nodiscard]] const Scene& scene() const;
  [[nodiscard]] int threads() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace synthreg
