// Kinect v1 structured-light model. Formulas and their sources: docs/sensors/kinect_v1.md.
#include "synthreg/noise/kinect_v1.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <span>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include "synthreg/error.hpp"
#include "synthreg/normal_sampler.hpp"
#include "synthreg/params.hpp"
#include "synthreg/sensor_noise.hpp"

namespace synthreg {

namespace {

/// Rec. 709 luminance of a linear RGB albedo: a stand-in for the IR reflectance at 830 nm.
double luminance(const Vec3f& c) { return 0.2126 * c.x() + 0.7152 * c.y() + 0.0722 * c.z(); }

/// Runs body(r) for every row r in [0, count) (image rows or 4-pixel block rows) in `arena`
/// (sized to the caster's thread count). Every row writes only its own pixels, so the result
/// does not depend on the schedule.
template <class Body>
void for_rows(tbb::task_arena& arena, int count, const Body& body) {
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, count), [&](const tbb::blocked_range<int>& rows) {
      for (int v = rows.begin(); v != rows.end(); ++v) body(v);
    });
  });
}

/// Linear sample of row v of a colour image at continuous column x: the bilinear sample at
/// (x, v), whose vertical weight is 0. 0 outside the image, whose pixels cover [-0.5, w - 0.5)
/// (centres at integers); clamped at the border.
Vec3f sample_color_row(const std::vector<Vec3f>& image, int w, int h, double x, int v) {
  if (!(x >= -0.5 && x < w - 0.5) || v < 0 || v >= h) return Vec3f::Zero();
  x = std::clamp(x, 0.0, static_cast<double>(w - 1));
  const int x0 = std::min(static_cast<int>(x), w - 1), x1 = std::min(x0 + 1, w - 1);
  const auto ax = static_cast<float>(x - x0);
  const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
  return (1.f - ax) * image[row + static_cast<std::size_t>(x0)] + ax * image[row + static_cast<std::size_t>(x1)];
}

/// Bilinear sample of a colour image at continuous pixel coordinates (black outside, as sample_color_row).
Vec3f sample_color(const std::vector<Vec3f>& image, int w, int h, const Vec2d& uv) {
  if (!(uv.x() >= -0.5 && uv.x() < w - 0.5 && uv.y() >= -0.5 && uv.y() < h - 0.5)) return Vec3f::Zero();
  const double x = std::clamp(uv.x(), 0.0, static_cast<double>(w - 1)), y = std::clamp(uv.y(), 0.0, static_cast<double>(h - 1));
  const int x0 = std::min(static_cast<int>(x), w - 1), x1 = std::min(x0 + 1, w - 1);
  const int y0 = std::min(static_cast<int>(y), h - 1), y1 = std::min(y0 + 1, h - 1);
  const auto ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const auto at = [&](int xx, int yy) { return image[static_cast<std::size_t>(yy) * static_cast<std::size_t>(w) + static_cast<std::size_t>(xx)]; };
  return (1.f - ay) * ((1.f - ax) * at(x0, y0) + ax * at(x1, y0)) + ay * ((1.f - ax) * at(x0, y1) + ax * at(x1, y1));
}

/// Where pixel (u, v)'s shadow ray goes in the ray array: 4x4 pixel blocks in raster order of
/// blocks, raster order inside a block, so that each 16-ray packet of
/// `RayCaster::occluded_coherent` is one block (coherent: one origin, neighbouring directions).
/// The image is padded to whole blocks; padding slots carry no ray.
struct ShadowSlots {
  int blocks_x = 0, blocks_y = 0;
  ShadowSlots(int w, int h) : blocks_x((w + 3) / 4), blocks_y((h + 3) / 4) {}
  [[nodiscard]] std::size_t size() const { return 16 * static_cast<std::size_t>(blocks_x) * static_cast<std::size_t>(blocks_y); }
  [[nodiscard]] std::size_t operator()(int u, int v) const {  // u, v >= 0
    const auto uu = static_cast<std::size_t>(u), vv = static_cast<std::size_t>(v);
    return 16 * ((vv >> 2) * static_cast<std::size_t>(blocks_x) + (uu >> 2)) + 4 * (vv & 3u) + (uu & 3u);
  }
};

/// Working buffers of one measure() call.
struct Scratch {
  std::vector<float> theta;              ///< incidence angle, radians
  std::vector<double> inv_depth;         ///< 1 / exact depth where measurable (else unspecified)
  std::vector<std::uint8_t> measurable;  ///< step 1a passed (1b is `blocked`, read in place)
  std::vector<WorldRay> rays;            ///< shadow ray of each pixel, in 4x4 block order (ShadowSlots)
  std::vector<std::uint8_t> blocked;     ///< its answer, same order
  Frame rgb;                             ///< the colour camera's render
  std::vector<double> step_depth;        ///< DisparitySteps: s f b / d
  std::vector<double> step_shift;        ///< DisparitySteps: f offset / float(s f b / d)
};

/// The quotients of steps 4 and 5 and of the colour registration for every integer disparity
/// step d whose depth s f b / d can lie in the working range: z_out(d) = s f b / d and the
/// colour camera's shift f rgb_offset_x / z_out (z_out as stored, in float). Looked up instead
/// of divided per pixel; the entries are those very divisions, so the output is the same. Empty
/// (every d divides) when the range has no finite bound in d (min_depth = 0) or is too wide.
struct DisparitySteps {
  std::int64_t first = 0;  ///< d of entry 0
  std::span<const double> depth, shift;

  DisparitySteps(double sfb, double fx_offset, double min_depth, double max_depth, std::vector<double>& depth_buffer,
                 std::vector<double>& shift_buffer) {
    constexpr double kMaxEntries = 1 << 16;
    if (!(min_depth > 0.0) || !(sfb / min_depth - sfb / max_depth < kMaxEntries)) return;
    // One step of margin each way, so that every step whose depth is in the range has an entry;
    // a step without one still divides, so the margin is for speed, not for correctness.
    first = std::max<std::int64_t>(1, static_cast<std::int64_t>(sfb / max_depth) - 1);
    const auto last = static_cast<std::int64_t>(sfb / min_depth) + 2;
    const auto count = static_cast<std::size_t>(last - first + 1);
    depth_buffer.resize(count);
    shift_buffer.resize(count);
    for (std::size_t e = 0; e < count; ++e) {
      depth_buffer[e] = sfb / static_cast<double>(first + static_cast<std::int64_t>(e));
      shift_buffer[e] = fx_offset / static_cast<double>(static_cast<float>(depth_buffer[e]));
    }
    depth = depth_buffer;
    shift = shift_buffer;
  }
  /// Entry of step d, or -1 if d has none.
  [[nodiscard]] std::ptrdiff_t entry(std::int64_t d) const {
    const std::int64_t e = d - first;
    return e >= 0 && e < static_cast<std::int64_t>(depth.size()) ? static_cast<std::ptrdiff_t>(e) : -1;
  }
};

}  // namespace

KinectV1Sensor::KinectV1Sensor(const SensorParams& params) {
  ParamReader reader("sensor 'kinect_v1'", params);
  reader.read("baseline", baseline_);
  reader.read("min_depth", min_depth_);
  reader.read("max_depth", max_depth_);
  reader.read("max_incidence_deg", max_incidence_deg_);
  reader.read("min_albedo", min_albedo_);
  reader.read("subpixel", subpixel_);
  reader.read("lateral_scale", lateral_scale_);
  reader.read("axial_scale", axial_scale_);
  reader.read("edge_threshold", edge_threshold_);
  reader.read("shadow_epsilon", shadow_epsilon_);
  reader.read("rgb_offset_x", rgb_offset_x_);
  reader.read("color_from_ir", color_from_ir_);
  reader.finish();
  const std::string where = "sensor 'kinect_v1': ";
  if (!(baseline_ > 0)) throw Error(where + "baseline must be > 0");
  if (min_depth_ < 0 || max_depth_ <= min_depth_) throw Error(where + "need 0 <= min_depth < max_depth");
  if (!(max_incidence_deg_ > 0 && max_incidence_deg_ < 90)) throw Error(where + "max_incidence_deg must be in (0, 90)");
  if (min_albedo_ < 0) throw Error(where + "min_albedo must be >= 0");
  if (!(subpixel_ > 0)) throw Error(where + "subpixel must be > 0");
  if (lateral_scale_ < 0 || axial_scale_ < 0) throw Error(where + "lateral_scale and axial_scale must be >= 0");
  if (edge_threshold_ < 0) throw Error(where + "edge_threshold must be >= 0");
  if (!(shadow_epsilon_ > 0 && shadow_epsilon_ < 1)) throw Error(where + "shadow_epsilon must be in (0, 1)");
  if (color_from_ir_ != 0 && color_from_ir_ != 1) throw Error(where + "color_from_ir must be 0 or 1");
}

nlohmann::json KinectV1Sensor::parameters() const {
  return {{"baseline", baseline_},
          {"min_depth", min_depth_},
          {"max_depth", max_depth_},
          {"max_incidence_deg", max_incidence_deg_},
          {"min_albedo", min_albedo_},
          {"subpixel", subpixel_},
          {"lateral_scale", lateral_scale_},
          {"axial_scale", axial_scale_},
          {"edge_threshold", edge_threshold_},
          {"shadow_epsilon", shadow_epsilon_},
          {"rgb_offset_x", rgb_offset_x_},
          {"color_from_ir", color_from_ir_},
          {"sigma_axial", "0.0012 + 0.0019*(z-0.4)^2 + 0.0001/sqrt(z)*theta^2/(pi/2-theta)^2 m (Nguyen 2012)"},
          {"sigma_lateral", "0.8 + 0.035*theta/(pi/2-theta) px (Nguyen 2012)"},
          {"quantisation", "z = fx*baseline/(round(subpixel*fx*baseline/z)/subpixel)"}};
}

double KinectV1Sensor::sigma_axial(double z, double theta) { return kinect_v1_sigma_axial(z, theta); }

double KinectV1Sensor::sigma_lateral_px(double theta) { return kinect_v1_sigma_lateral_px(theta); }

Measurement KinectV1Sensor::measure(const Frame& exact, const SensorContext& context) const {
  const PinholeIntrinsics& k = context.intrinsics;
  const int w = exact.width, h = exact.height;
  if (w != k.width || h != k.height || exact.size() != k.pixel_count())
    throw Error("sensor 'kinect_v1': frame size " + std::to_string(w) + "x" + std::to_string(h) +
                " does not match the intrinsics " + std::to_string(k.width) + "x" + std::to_string(k.height));
  const std::size_t n = exact.size();
  const int threads = context.caster.threads();
  tbb::task_arena arena(threads > 0 ? threads : int{tbb::task_arena::automatic});  // one per call, for every pass below
  const double max_theta = max_incidence_deg_ * std::numbers::pi / 180.0;

  // Per-thread scratch buffers, reused across calls so that a view allocates nothing once the
  // image size is known (the generator measures one view after another on the same thread).
  // The lambdas below run on other threads, where the name of a thread_local would mean their
  // own instance: they must see this thread's buffers through the reference. No other
  // measure() can start on this thread while it waits: every wait below is inside a
  // task_arena (ours or the caster's), which runs only that arena's tasks.
  thread_local Scratch scratch_of_this_thread;
  Scratch& scratch = scratch_of_this_thread;
  std::vector<float>& theta = scratch.theta;
  std::vector<double>& inv_depth = scratch.inv_depth;
  std::vector<std::uint8_t>& measurable = scratch.measurable;
  std::vector<WorldRay>& rays = scratch.rays;
  std::vector<std::uint8_t>& blocked = scratch.blocked;
  const ShadowSlots slot(w, h);
  theta.resize(n);
  inv_depth.resize(n);
  measurable.resize(n);
  rays.resize(slot.size());
  blocked.resize(slot.size());

  // Step 1a: what the IR camera can decode from the exact surface alone: a hit, bright
  // enough, not beyond the grazing limit. θ is kept for the noise models.
  // Step 1b, its rays: projector shadow (BlenSor kinect.py, render_kinect): the pattern reaches
  // P only if nothing lies between the projector centre O and P: the ray O + t (P - O),
  // t in [0, 1 - eps]. One ray slot per pixel (and per padding pixel of the last block row and
  // column); a zero direction marks "no ray" (the caster skips it and reports it unblocked).
  const Mat3d R_world_camera = context.T_world_camera.topLeftCorner<3, 3>();
  const Vec3d t_world_camera = context.T_world_camera.topRightCorner<3, 1>();
  const Vec3d projector = R_world_camera * Vec3d(baseline_, 0.0, 0.0) + t_world_camera;
  const double inv_fx = 1.0 / k.fx, inv_fy = 1.0 / k.fy;
  const bool distorted = !k.distortion.is_none();
  const std::shared_ptr<const PixelRays> camera_rays = pixel_rays(k);  // every pixel's ray, once
  // Steps 1a and 1b by batches of kBlockRows block rows (a block row: 4 image rows, one row of
  // 16-ray packets): a batch's shadow rays are cast right after they are built, while they are
  // still in cache (640 packets, 650 kB at 640 px), in the same pass (ray order and answers as one
  // batch over the image). Batches of 4 rather than 1 block row enter the caster's arena 30
  // times a VGA view instead of 120, each entry a point where one thread could wait for the
  // other (with the parallel allocation below, kinect_v1 ≈ 9 % faster on two threads and the
  // same on one: docs/sensors/kinect_v1.md "Cost").
  const auto step_1 = [&] {
    constexpr int kBlockRows = 4;
    for_rows(arena, (slot.blocks_y + kBlockRows - 1) / kBlockRows, [&](int batch) {
      const int block_row = kBlockRows * batch, block_rows = std::min(kBlockRows, slot.blocks_y - block_row);
      for (int v = 4 * block_row; v < 4 * (block_row + block_rows); ++v)
        for (int u = 0; u < 4 * slot.blocks_x; ++u) {
          WorldRay& ray = rays[slot(u, v)];
          ray = WorldRay{projector, Vec3d::Zero(), 0.0, 0.0};
          if (u >= w || v >= h) continue;
          const std::size_t i = exact.index(u, v);
          theta[i] = 0.f;
          measurable[i] = 0;
          if (!(exact.depth[i] > 0.f)) continue;
          // A pinhole's k.ray_z1(u, v) without its divisions (the bits every dataset so far has).
          const Vec3d ray_z1 = distorted ? (*camera_rays)(u, v) : Vec3d((u - k.cx) * inv_fx, (v - k.cy) * inv_fy, 1.0);
          const double cos_theta =
              std::min(1.0, std::abs(ray_z1.dot(exact.normal[i].cast<double>())) / std::sqrt(ray_z1.squaredNorm()));
          theta[i] = std::acos(static_cast<float>(cos_theta));  // θ is kept in float: float acos is enough
          if (theta[i] > max_theta || luminance(exact.albedo[i]) < min_albedo_) continue;
          measurable[i] = 1;
          inv_depth[i] = 1.0 / static_cast<double>(exact.depth[i]);
          const Vec3d p_world = R_world_camera * (static_cast<double>(exact.depth[i]) * ray_z1) + t_world_camera;
          ray = WorldRay{projector, p_world - projector, 0.0, 1.0 - shadow_epsilon_};
        }
      // Step 1b: this batch's shadow rays as coherent packets of one 4x4 block each.
      const std::size_t first = slot(0, 4 * block_row), count = 16 * static_cast<std::size_t>(slot.blocks_x * block_rows);
      context.caster.occluded_coherent(std::span<const WorldRay>(rays).subspan(first, count),
                                       std::span<std::uint8_t>(blocked).subspan(first, count));
    });
  };

  // Decodable = steps 1a and 1b passed. The shadow answers are read where they are rather than
  // merged into `measurable` first: one pass over the image (and one wait for it) less.
  const auto decodable = [&](int u, int v) { return measurable[exact.index(u, v)] != 0 && blocked[slot(u, v)] == 0; };

  // Steps 2-5 per pixel. Three standard normals a pixel (ziggurat, normal_sampler.hpp), keyed by
  // its index: lateral u, lateral v, axial.
  const NormalSampler noise(context.seed, context.view, RngStream::kDepthNoise);
  // Step 4 as z = (s f b) / round(s f b / z) (s = subpixel): one division to the disparity, the
  // way back looked up in `disparity` for every step inside the working range.
  const double sfb = subpixel_ * k.fx * baseline_;
  const double half_pi = std::numbers::pi / 2;
  const double fx_offset = k.fx * rgb_offset_x_;
  const DisparitySteps disparity(sfb, fx_offset, min_depth_, max_depth_, scratch.step_depth, scratch.step_shift);
  Measurement m;

  // Colour camera: same intrinsics and orientation, offset rgb_offset_x along IR +x, rendered
  // first so that the registration below runs in the same pass as the depth steps.
  const bool offset_colour = color_from_ir_ == 0;
  Frame& rgb = scratch.rgb;
  const auto render_colour = [&] {
    Mat4d T_ir_rgb = Mat4d::Identity();
    T_ir_rgb(0, 3) = rgb_offset_x_;
    // The IR frame's shading, so colours agree; only the colour buffer is needed, and as a
    // measurement (Embree's float hit is enough for a simulated colour camera).
    RenderOptions options = context.render;
    options.buffers = RenderBuffers::kColorMeasurement;
    if (context.color_render) (*context.color_render)(T_ir_rgb, options, rgb);  // a colour camera in time
    else context.caster.render(k, context.T_world_camera * T_ir_rgb, options, rgb);
  };
  // The output buffers (allocated and filled: 5.5 MB at 640x480), the colour camera and step 1
  // do not depend on each other, so they run at once: a thread that would wait for the other at
  // the end of one of them works on another one instead.
  const auto allocate_output = [&] {
    m.depth.assign(n, 0.f);
    m.valid.assign(n, 0);
    if (offset_colour) m.color.assign(n, Vec3f::Zero());
    else m.color = exact.color;  // color_from_ir=1: the exact colour of the IR centre
  };
  arena.execute([&] {
    if (offset_colour) tbb::parallel_invoke(render_colour, step_1, allocate_output);
    else tbb::parallel_invoke(step_1, allocate_output);
  });
  for_rows(arena, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = exact.index(u, v);
      std::ptrdiff_t step_entry = -1;  // the DisparitySteps entry of a measured pixel, if it has one
      // Steps 2-5: writes m.depth[i] and m.valid[i] when the pixel is measured.
      [&] {
        if (!decodable(u, v)) return;
        const double th = theta[i];
        const double g = th / (half_pi - th);  // Nguyen's θ/(π/2 − θ), in both σ_L and σ_z
        // Step 2: lateral noise as a jittered lookup of the exact depth image (as Barron & Malik /
        // ICL-NUIM do with σ = 0.5 px; here σ_L(θ) = 0.8 + 0.035 g px from Nguyen 2012).
        const double s_lat = lateral_scale_ * (0.8 + 0.035 * g);
        const std::array<double, 3> normal = noise.three(i);
        const double us = std::clamp(u + s_lat * normal[0], 0.0, static_cast<double>(w - 1));
        const double vs = std::clamp(v + s_lat * normal[1], 0.0, static_cast<double>(h - 1));
        const int u0 = std::min(static_cast<int>(us), w - 1), v0 = std::min(static_cast<int>(vs), h - 1);
        const int u1 = std::min(u0 + 1, w - 1), v1 = std::min(v0 + 1, h - 1);
        const std::size_t q[4] = {exact.index(u0, v0), exact.index(u1, v0), exact.index(u0, v1), exact.index(u1, v1)};
        double z = 0.0, inv = 0.0;
        if (decodable(u0, v0) && decodable(u1, v0) && decodable(u0, v1) && decodable(u1, v1)) {
          const double z_lo = std::min({exact.depth[q[0]], exact.depth[q[1]], exact.depth[q[2]], exact.depth[q[3]]});
          const double z_hi = std::max({exact.depth[q[0]], exact.depth[q[1]], exact.depth[q[2]], exact.depth[q[3]]});
          if (z_hi - z_lo <= edge_threshold_ * z_lo) {
            // Inverse depth is affine in (u, v) on a plane, so this is exact on planar patches.
            const double a = us - u0, b = vs - v0;
            inv = (1 - b) * ((1 - a) * inv_depth[q[0]] + a * inv_depth[q[1]]) +
                  b * ((1 - a) * inv_depth[q[2]] + a * inv_depth[q[3]]);
            z = 1.0 / inv;
          }
        }
        if (z == 0.0) {
          // Across a depth edge or next to an unmeasurable pixel: nearest pixel, never a blend
          // (us, vs >= 0, so adding 0.5 and truncating is std::lround).
          const int uj = static_cast<int>(us + 0.5), vj = static_cast<int>(vs + 0.5);
          if (!decodable(uj, vj)) return;
          const std::size_t j = exact.index(uj, vj);
          z = exact.depth[j];
          inv = inv_depth[j];
        }
        // Step 3: axial noise in depth (Nguyen 2012), with θ of the pixel's own surface.
        z += axial_scale_ * kinect_v1_sigma_axial_parts(z, std::sqrt(inv), g) * normal[2];
        if (!(z > 0.0)) return;
        // Step 4: disparity quantisation (Khoshelham & Oude Elberink 2012: 1/8 px steps), in
        // steps of 1/subpixel px; rounding half away from zero as std::round (steps > 0).
        const double steps = sfb / z;
        double z_out = 0.0;
        if (steps < 0x1p52) {
          const auto d = static_cast<std::int64_t>(steps + 0.5);
          if (d <= 0) return;
          step_entry = disparity.entry(d);
          z_out = step_entry >= 0 ? disparity.depth[static_cast<std::size_t>(step_entry)] : sfb / static_cast<double>(d);
        } else {
          if (!(steps > 0.0)) return;
          z_out = sfb / steps;
        }
        // Step 5: working range.
        if (z_out < min_depth_ || z_out > max_depth_) return;
        m.depth[i] = static_cast<float>(z_out);
        m.valid[i] = 1;
      }();
      if (!offset_colour) continue;
      // Registration as the Kinect driver does it: each depth point is reprojected into the
      // colour camera and takes the colour found there (no visibility test, so a point hidden
      // from the colour camera takes the occluder's colour, as on the device). Pixels without a
      // measurement use the exact surface so that the colour image stays complete.
      // The colour camera differs only by rgb_offset_x along x, so for a pinhole the point
      // z * ray_z1(u, v) projects to (u - fx * rgb_offset_x / z, v): a sample along the row.
      // Through a lens model the point is projected as it is.
      if (distorted) {
        const double z = m.valid[i] ? static_cast<double>(m.depth[i]) : static_cast<double>(exact.depth[i]);
        if (z > 0.0) m.color[i] = sample_color(rgb.color, w, h, k.project(z * (*camera_rays)(u, v) - Vec3d(rgb_offset_x_, 0.0, 0.0)));
        continue;
      }
      if (m.valid[i] && step_entry >= 0) {
        m.color[i] = sample_color_row(rgb.color, w, h, u - disparity.shift[static_cast<std::size_t>(step_entry)], v);
        continue;
      }
      const double z = m.valid[i] ? static_cast<double>(m.depth[i]) : static_cast<double>(exact.depth[i]);
      if (!(z > 0.0)) continue;
      m.color[i] = sample_color_row(rgb.color, w, h, u - fx_offset / z, v);
    }
  });
  return m;
}

}  // namespace synthreg
