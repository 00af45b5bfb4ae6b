// Spinning multi-beam LiDAR and the beam measurement every scan model shares
// (docs/sensors/lidar.md, with the parameters and their sources).
#include "synthreg/noise/lidar.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "synthreg/error.hpp"
#include "synthreg/rng.hpp"
#include "synthreg/texture.hpp"

namespace synthreg {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void require(bool ok, const std::string& owner, const std::string& key, double value, const char* rule) {
  if (!ok) throw Error(owner + ": parameter " + key + "=" + number(value) + " " + rule);
}

/// Laser-radar reflectance stand-in: the mean of the linear RGB albedo (no 903 nm data in scenes).
double reflectance(const Vec4f& base) {
  return std::clamp((double(base.x()) + double(base.y()) + double(base.z())) / 3.0, 0.0, 1.0);
}

/// Albedo (factor × vertex colour × texture) at a world point on the primitive a ray hit.
/// Barycentrics come from the hit point, so this needs nothing from the caster but the hit.
double hit_reflectance(const Scene& scene, const WorldHit& hit, const Vec3d& p) {
  Vec4f base(1.f, 1.f, 1.f, 1.f);
  int material = -1;
  if (hit.geometry >= scene.meshes.size()) {
    material = scene.spheres[hit.primitive].material;
  } else {
    const Mesh& mesh = scene.meshes[hit.geometry];
    material = mesh.material;
    const std::uint32_t i0 = mesh.indices[3 * hit.primitive], i1 = mesh.indices[3 * hit.primitive + 1],
                        i2 = mesh.indices[3 * hit.primitive + 2];
    const bool textured = material >= 0 && scene.materials[static_cast<std::size_t>(material)].base_color_texture >= 0;
    if (!mesh.colors.empty() || textured) {
      const Vec3d v0 = mesh.positions[i0].cast<double>();
      const Vec3d e1 = mesh.positions[i1].cast<double>() - v0, e2 = mesh.positions[i2].cast<double>() - v0;
      const Vec3d q = p - v0;
      const double d00 = e1.dot(e1), d01 = e1.dot(e2), d11 = e2.dot(e2), d20 = q.dot(e1), d21 = q.dot(e2);
      const double den = d00 * d11 - d01 * d01;
      double b1 = 0.0, b2 = 0.0;
      if (std::abs(den) > 1e-300) {
        b1 = std::clamp((d11 * d20 - d01 * d21) / den, 0.0, 1.0);
        b2 = std::clamp((d00 * d21 - d01 * d20) / den, 0.0, 1.0 - b1);
      }
      const auto f1 = static_cast<float>(b1), f2 = static_cast<float>(b2), f0 = 1.f - f1 - f2;
      if (!mesh.colors.empty()) base = f0 * mesh.colors[i0] + f1 * mesh.colors[i1] + f2 * mesh.colors[i2];
      if (textured) {
        const Material& mat = scene.materials[static_cast<std::size_t>(material)];
        const auto& uvs = (mat.texcoord == 1 && !mesh.uv1.empty()) ? mesh.uv1 : mesh.uv0;
        if (!uvs.empty()) {
          const Eigen::Vector2f uv = f0 * uvs[i0] + f1 * uvs[i1] + f2 * uvs[i2];
          base = base.cwiseProduct(sample_texture(scene.textures[static_cast<std::size_t>(mat.base_color_texture)], uv));
        }
      }
    }
  }
  if (material >= 0) base = base.cwiseProduct(scene.materials[static_cast<std::size_t>(material)].base_color);
  return reflectance(base);
}

/// Sub-ray offsets of a beam (Helios++ beam sample quality Q): the central ray, then rings
/// k = 1..Q-1 at off-axis angle (k/(Q-1))·div/2 with ⌊2πk⌋ rays each (6, 12, ...). Weights follow
/// a Gaussian beam whose 1/e² radius is the divergence half-angle: w = exp(-2 (α/(div/2))²).
struct SubRay {
  double cos_phi = 1.0, sin_phi = 0.0;  // direction of the offset around the beam
  double angle = 0.0;                   // off-axis angle, radians
  double tan_angle = 0.0;
  double weight = 1.0;
};

std::vector<SubRay> sub_rays(const BeamModel& m) {
  std::vector<SubRay> out{SubRay{}};
  const double half = 0.5 * m.divergence_mrad * 1e-3;
  for (int k = 1; k < m.beam_samples; ++k) {
    const double frac = double(k) / double(m.beam_samples - 1);
    const int n = static_cast<int>(std::floor(kTwoPi * k));
    for (int j = 0; j < n; ++j) {
      const double phi = kTwoPi * j / n;
      out.push_back({std::cos(phi), std::sin(phi), frac * half, std::tan(frac * half), std::exp(-2.0 * frac * frac)});
    }
  }
  return out;
}

/// Two unit vectors perpendicular to unit `d`.
void basis(const Vec3d& d, Vec3d& a, Vec3d& b) {
  a = (std::abs(d.z()) < 0.9 ? Vec3d::UnitZ() : Vec3d::UnitX()).cross(d).normalized();
  b = d.cross(a);
}

}  // namespace

const char* to_string(ReturnMode mode) {
  switch (mode) {
    case ReturnMode::kStrongest: return "strongest";
    case ReturnMode::kFirst: return "first";
    case ReturnMode::kLast: return "last";
    case ReturnMode::kMean: return "mean";
  }
  return "strongest";
}

ReturnMode return_mode_from_string(const std::string& name) {
  if (name == "strongest") return ReturnMode::kStrongest;
  if (name == "first") return ReturnMode::kFirst;
  if (name == "last") return ReturnMode::kLast;
  if (name == "mean") return ReturnMode::kMean;
  throw Error("unknown return_mode '" + name + "' (known: strongest, first, last, mean)");
}

void BeamModel::read(ParamReader& reader, const KeyValues& params, const std::string& owner) {
  reader.read("min_range", min_range);
  reader.read("max_range", max_range);
  reader.read("range_sigma", range_sigma);
  reader.read("divergence_mrad", divergence_mrad);
  double samples = beam_samples;
  reader.read("beam_samples", samples);
  require(samples >= 1 && samples <= 8 && samples == std::floor(samples), owner, "beam_samples", samples,
          "must be an integer in [1, 8]");
  beam_samples = static_cast<int>(samples);
  reader.read("min_reflectivity", min_reflectivity);
  reader.read("dropout_probability", dropout_probability);
  // A word, not a number: read it here, and mark it known for the reader.
  if (const auto it = params.find("return_mode"); it != params.end()) {
    try {
      return_mode = return_mode_from_string(it->second);
    } catch (const Error& e) {
      throw Error(owner + ": parameter return_mode: " + e.what());
    }
  }
  validate(owner);
}

void BeamModel::validate(const std::string& owner) const {
  require(min_range >= 0.0, owner, "min_range", min_range, "must be >= 0");
  require(max_range > min_range && max_range <= 1e5, owner, "max_range", max_range, "must be > min_range and <= 1e5");
  require(range_sigma >= 0.0 && range_sigma < 10.0, owner, "range_sigma", range_sigma, "must be in [0, 10) m");
  require(divergence_mrad >= 0.0 && divergence_mrad <= 100.0, owner, "divergence_mrad", divergence_mrad, "must be in [0, 100]");
  require(min_reflectivity >= 0.0 && min_reflectivity <= 1.0, owner, "min_reflectivity", min_reflectivity, "must be in [0, 1]");
  require(dropout_probability >= 0.0 && dropout_probability < 1.0, owner, "dropout_probability", dropout_probability,
          "must be in [0, 1)");
}

nlohmann::json BeamModel::json() const {
  return {{"min_range", min_range},
          {"max_range", max_range},
          {"range_sigma", range_sigma},
          {"divergence_mrad", divergence_mrad},
          {"beam_samples", beam_samples},
          {"sub_rays", sub_rays(*this).size()},
          {"return_mode", to_string(return_mode)},
          {"min_reflectivity", min_reflectivity},
          {"dropout_probability", dropout_probability}};
}

Mat4d interpolate_pose(const Mat4d& a, const Mat4d& b, double u) {
  const Eigen::Quaterniond qa(Mat3d(a.topLeftCorner<3, 3>())), qb(Mat3d(b.topLeftCorner<3, 3>()));
  const Vec3d t = (1.0 - u) * a.topRightCorner<3, 1>() + u * b.topRightCorner<3, 1>();
  return make_pose(qa.slerp(u, qb).toRotationMatrix(), t);
}

Scan fire_beams(const RayCaster& caster, const Mat4d& T_world_sensor, const ScanModel& model, std::uint64_t seed,
                std::uint32_t view, const Mat4d* T_world_sensor_end) {
  if (!T_world_sensor.allFinite()) throw Error("scan: station pose is not finite");
  if (T_world_sensor_end && !T_world_sensor_end->allFinite()) throw Error("scan: end pose of the moving station is not finite");
  const double duration = model.scan_seconds();
  const BeamModel& m = model.beam_model();
  const std::vector<SubRay> subs = sub_rays(m);
  const std::size_t n_sub = subs.size(), n_beams = model.beam_count();
  const Mat3d R = T_world_sensor.topLeftCorner<3, 3>();
  const Vec3d origin = T_world_sensor.topRightCorner<3, 1>();
  const Scene& scene = caster.scene();
  const KeyedRng rng(seed, view, RngStream::kLidar);

  // Per-beam result slots, compacted in beam order at the end of each chunk.
  struct Slot {
    ScanPoint point;
    bool valid = false;
  };
  constexpr std::size_t kChunk = 2048;  // beams per batch: rays and hits stay in cache, no page faults
  std::vector<Beam> beams(std::min(kChunk, n_beams));
  std::vector<WorldRay> rays(beams.size() * n_sub);
  std::vector<WorldHit> hits(rays.size());
  std::vector<Slot> slots(beams.size());
  tbb::task_arena arena(caster.threads() > 0 ? caster.threads() : int{tbb::task_arena::automatic});

  Scan scan;
  scan.beams = n_beams;
  for (std::size_t first = 0; first < n_beams; first += kChunk) {
    const std::size_t count = std::min(kChunk, n_beams - first);
    // Rays sub-ray-major: rays[s * count + b], so consecutive rays are neighbouring beams.
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
          beams[b] = model.beam(first + b);
          Mat3d R_beam = R;
          Vec3d o_beam = origin;
          if (T_world_sensor_end) {
            const Mat4d T = interpolate_pose(T_world_sensor, *T_world_sensor_end, std::clamp(beams[b].time / duration, 0.0, 1.0));
            R_beam = T.topLeftCorner<3, 3>();
            o_beam = T.topRightCorner<3, 1>();
          }
          const Vec3d d = R_beam * beams[b].direction;
          Vec3d e1, e2;
          basis(d, e1, e2);
          for (std::size_t s = 0; s < n_sub; ++s) {
            const SubRay& sr = subs[s];
            const double ta = sr.tan_angle;
            WorldRay& ray = rays[s * count + b];
            ray.origin = o_beam;
            ray.direction = s == 0 ? d : Vec3d((d + ta * (sr.cos_phi * e1 + sr.sin_phi * e2)).normalized());
            ray.t_near = 0.0;
            ray.t_far = m.max_range;
          }
        }
      });
    });
    caster.intersect_coherent(std::span<const WorldRay>(rays.data(), count * n_sub), std::span<WorldHit>(hits.data(), count * n_sub));
    arena.execute([&] {
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 256), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b) {
          Slot& slot = slots[b];
          slot.valid = false;
          const WorldHit& centre = hits[b];
          if (!centre.hit() || !(centre.t > 0.0)) continue;  // no surface on the beam axis: no return
          const std::uint64_t index = first + b;
          // Each sub-ray's return: range, reflectance·cosθ, and strength (Gaussian profile ·
          // ρ cosθ / r², the laser radar equation with a Lambertian target, Carlsson 2000).
          double best_strength = -1.0, chosen_range = 0.0, chosen_refl = 0.0;
          double sum_w = 0.0, sum_wr = 0.0, sum_profile_refl = 0.0, sum_profile = 0.0;
          // A sub-ray on the central ray's triangle takes its albedo: the footprint (mrad) is
          // far below texture detail at scanning ranges, and it saves a texture lookup per sub-ray.
          const double centre_albedo = hit_reflectance(scene, centre, rays[b].origin + centre.t * rays[b].direction);
          for (std::size_t s = 0; s < n_sub; ++s) {
            const WorldHit& h = hits[s * count + b];
            sum_profile += subs[s].weight;
            if (!h.hit() || !(h.t > 0.0)) continue;
            const WorldRay& ray = rays[s * count + b];
            const double cos_theta = std::abs(h.normal.dot(ray.direction));
            const bool same = h.geometry == centre.geometry && h.primitive == centre.primitive;
            const double refl = (same ? centre_albedo : hit_reflectance(scene, h, ray.origin + h.t * ray.direction)) * cos_theta;
            const double strength = subs[s].weight * refl / (h.t * h.t);
            sum_w += strength;
            sum_wr += strength * h.t;
            sum_profile_refl += subs[s].weight * refl;
            bool take = false;
            switch (m.return_mode) {
              case ReturnMode::kStrongest: take = strength > best_strength; break;
              case ReturnMode::kFirst: take = best_strength < 0.0 || h.t < chosen_range; break;
              case ReturnMode::kLast: take = best_strength < 0.0 || h.t > chosen_range; break;
              case ReturnMode::kMean: take = best_strength < 0.0; break;
            }
            if (take) {
              best_strength = std::max(strength, 0.0);
              chosen_range = h.t;
              chosen_refl = refl;
            }
          }
          if (m.return_mode == ReturnMode::kMean) {
            if (!(sum_w > 0.0)) continue;  // every sub-ray hit a black or grazing surface
            chosen_range = sum_wr / sum_w;
            chosen_refl = sum_profile_refl / sum_profile;
          }
          // Detection: the return must be bright enough for its range, then random loss.
          const double needed = m.min_reflectivity * (chosen_range / m.max_range) * (chosen_range / m.max_range);
          if (chosen_refl <= 0.0 || chosen_refl < needed) continue;
          if (m.dropout_probability > 0.0 && rng.uniform(index, 2) < m.dropout_probability) continue;
          const double range = chosen_range + m.range_sigma * rng.normal(index, 0);
          if (chosen_range < m.min_range || range < m.min_range || range > m.max_range) continue;
          const Beam& beam = beams[b];
          slot.point.point = (beam.direction * range).cast<float>();
          slot.point.intensity = static_cast<float>(std::clamp(chosen_refl, 0.0, 1.0));
          slot.point.ring = beam.ring;
          slot.point.azimuth = static_cast<float>(beam.azimuth);
          slot.point.time = static_cast<float>(beam.time);
          slot.point.range_gt = static_cast<float>(centre.t);
          slot.point.range = static_cast<float>(range);
          slot.point.instance = centre.instance;
          slot.valid = true;
        }
      });
    });
    for (std::size_t b = 0; b < count; ++b)
      if (slots[b].valid) scan.points.push_back(slots[b].point);
  }
  return scan;
}

// ---------------------------------------------------------------------------------------------
// Spinning LiDAR presets.

SpinningLidar::SpinningLidar(const std::string& preset, const KeyValues& params) : name_(preset) {
  const std::string owner = "sensor '" + preset + "'";
  if (preset == "vlp16") {
    // VLP-16 manual 63-9243 Rev E p.54 via Helios++ data/scanners_tls.xml: laser id -> elevation.
    elevations_deg_ = {-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15};
    rotation_hz_ = 10.0;
    azimuth_step_deg_ = 0.2;
    firing_interval_us_ = 2.304;  // 16 × 2.304 µs + idle = 55.296 µs per firing cycle
    lasers_per_slot_ = 1;
    model_.min_range = 0.1;
    model_.max_range = 100.0;
    model_.range_sigma = 0.03;   // datasheet "±3 cm typical"; Helios accuracy_m 0.03
    model_.divergence_mrad = 0.7;  // Helios++ vlp16 beamDivergence_rad 0.0007
  } else if (preset == "hdl64") {
    // HDL-64E S2 nominal layout: upper block 32 lasers +2° .. -8.33° at 1/3°, lower block 32
    // lasers -8.83° .. -24.33° at 1/2° (manual; real units ship per-laser calibration). One laser
    // of each block fires at once: 32 slots per cycle.
    for (int i = 0; i < 32; ++i) {
      elevations_deg_.push_back(2.0 - i / 3.0);
      elevations_deg_.push_back(-8.83 - 0.5 * i);
    }
    rotation_hz_ = 10.0;
    azimuth_step_deg_ = 0.18;  // ≈2000 columns per revolution at 10 Hz (as in KITTI's scans)
    firing_interval_us_ = 1.5;
    lasers_per_slot_ = 2;
    model_.min_range = 0.1;
    model_.max_range = 120.0;  // Helios++ velodyne_hdl-64e
    model_.range_sigma = 0.02;
    model_.divergence_mrad = 0.7;
  } else {
    throw Error("unknown spinning LiDAR preset '" + preset + "' (known: vlp16, hdl64)");
  }
  KeyValues numeric = params;  // return_mode is a word, read by BeamModel::read
  numeric.erase("return_mode");
  ParamReader reader(owner, numeric);
  reader.read("rotation_hz", rotation_hz_);
  reader.read("azimuth_step_deg", azimuth_step_deg_);
  reader.read("azimuth_fov_deg", azimuth_fov_deg_);
  reader.read("azimuth_start_deg", azimuth_start_deg_);
  reader.read("firing_interval_us", firing_interval_us_);
  model_.read(reader, params, owner);
  reader.finish();
  require(rotation_hz_ > 0.0 && rotation_hz_ <= 100.0, owner, "rotation_hz", rotation_hz_, "must be in (0, 100]");
  require(azimuth_step_deg_ > 0.0 && azimuth_step_deg_ <= 10.0, owner, "azimuth_step_deg", azimuth_step_deg_, "must be in (0, 10]");
  require(azimuth_fov_deg_ > 0.0 && azimuth_fov_deg_ <= 360.0, owner, "azimuth_fov_deg", azimuth_fov_deg_, "must be in (0, 360]");
  require(firing_interval_us_ >= 0.0, owner, "firing_interval_us", firing_interval_us_, "must be >= 0");
  columns_ = static_cast<std::size_t>(std::llround(azimuth_fov_deg_ / azimuth_step_deg_));
  if (columns_ == 0) columns_ = 1;
  const double cycle_us = 1e6 * azimuth_step_deg_ / (360.0 * rotation_hz_);
  const double slots = std::ceil(double(elevations_deg_.size()) / lasers_per_slot_);
  require(slots * firing_interval_us_ <= cycle_us * (1.0 + 1e-9), owner, "firing_interval_us", firing_interval_us_,
          ("too long: the lasers need " + number(slots * firing_interval_us_) + " us but a firing cycle (azimuth step / rotation) lasts " +
           number(cycle_us) + " us")
              .c_str());
  // ring = rank of the elevation (0 = lowest)
  std::vector<std::size_t> order(elevations_deg_.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return elevations_deg_[a] < elevations_deg_[b]; });
  ring_of_laser_.resize(order.size());
  for (std::size_t r = 0; r < order.size(); ++r) ring_of_laser_[order[r]] = static_cast<std::uint16_t>(r);
  for (double e : elevations_deg_) laser_dir_.emplace_back(std::cos(e * kDeg), std::sin(e * kDeg), 0.0);
}

Beam SpinningLidar::beam(std::size_t index) const {
  const std::size_t n = elevations_deg_.size();
  const std::size_t column = index / n, laser = index % n;
  const double cycle_s = azimuth_step_deg_ / (360.0 * rotation_hz_);
  const double slot = std::floor(double(laser) / lasers_per_slot_);
  Beam b;
  b.time = double(column) * cycle_s + slot * firing_interval_us_ * 1e-6;
  // The head keeps turning while the lasers of a cycle fire: azimuth at the firing time.
  double az = azimuth_start_deg_ * kDeg + kTwoPi * rotation_hz_ * b.time;
  az = std::fmod(az, kTwoPi);
  if (az < 0.0) az += kTwoPi;
  b.azimuth = az;
  const Vec3d& ce = laser_dir_[laser];
  b.direction = Vec3d(ce.x() * std::cos(az), ce.x() * std::sin(az), ce.y());
  b.ring = ring_of_laser_[laser];
  return b;
}

double SpinningLidar::scan_seconds() const { return double(columns_) * azimuth_step_deg_ / (360.0 * rotation_hz_); }

double SpinningLidar::angular_spacing() const {
  std::vector<double> e = elevations_deg_;
  std::sort(e.begin(), e.end());
  double gap = 0.0;
  for (std::size_t i = 1; i < e.size(); ++i) gap = std::max(gap, e[i] - e[i - 1]);
  return std::max(gap, azimuth_step_deg_) * kDeg;
}

nlohmann::json SpinningLidar::parameters() const {
  nlohmann::json j = model_.json();
  j["kind"] = "spinning_lidar";
  j["elevations_deg"] = elevations_deg_;
  j["rotation_hz"] = rotation_hz_;
  j["azimuth_step_deg"] = azimuth_step_deg_;
  j["azimuth_fov_deg"] = azimuth_fov_deg_;
  j["azimuth_start_deg"] = azimuth_start_deg_;
  j["firing_interval_us"] = firing_interval_us_;
  j["lasers_per_slot"] = lasers_per_slot_;
  j["columns"] = columns_;
  j["beams_per_scan"] = beam_count();
  j["frame"] = "sensor: x forward, y left, z up; azimuth counter-clockwise from +x";
  return j;
}

// ---------------------------------------------------------------------------------------------

std::vector<std::string> scan_model_names() { return {"vlp16", "hdl64", "tls"}; }

bool is_scan_model(const std::string& name) {
  const auto names = scan_model_names();
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::unique_ptr<ScanModel> make_scan_model(const std::string& name, const KeyValues& params) {
  if (name == "vlp16" || name == "hdl64") return std::make_unique<SpinningLidar>(name, params);
  if (name == "tls") return std::make_unique<TerrestrialScanner>(params);
  throw Error("unknown scan model '" + name + "' (known: vlp16, hdl64, tls)");
}

Mat4d sensor_pose_from_camera(const Mat4d& T_world_camera) {
  const Vec3d up = Vec3d::UnitY();
  const Mat3d Rc = T_world_camera.topLeftCorner<3, 3>();
  Vec3d forward = Rc.col(2) - Rc.col(2).dot(up) * up;
  if (forward.norm() < 1e-6) forward = -Rc.col(1) - (-Rc.col(1)).dot(up) * up;
  if (forward.norm() < 1e-6) forward = Vec3d::UnitX();
  forward.normalize();
  Mat3d R;
  R.col(0) = forward;
  R.col(1) = up.cross(forward);  // left
  R.col(2) = up;
  return make_pose(R, T_world_camera.topRightCorner<3, 1>());
}

}  // namespace synthreg
