#include "synthreg/generator/problems.hpp"

#include <cmath>
#include <numbers>

#include "synthreg/error.hpp"
#include "synthreg/rng.hpp"

namespace synthreg {

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Uniform direction on the unit sphere: z = cos θ uniform in [-1, 1], azimuth uniform.
Vec3d uniform_direction(const KeyedRng& rng, std::uint64_t id, std::uint32_t k) {
  const double z = 2.0 * rng.uniform(id, k) - 1.0;
  const double a = 2.0 * std::numbers::pi * rng.uniform(id, k + 1);
  const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {r * std::cos(a), r * std::sin(a), z};
}

Mat4d rotation_about(const Mat3d& R, const Vec3d& pivot, const Vec3d& t) {
  // x -> R (x - pivot) + pivot + t
  return make_pose(R, pivot - R * pivot + t);
}


}  // namespace

void ProblemSpec::apply_protocol_defaults() {
  if (protocol == "fontana") {
    t_lo = 0.0;
    t_hi = 1.0;
    rot_lo_deg = 0.0;
    rot_hi_deg = 30.0;
  }
}

void ProblemSpec::validate() const {
  if (protocol != "thesis" && protocol != "fontana" && protocol != "grid")
    throw Error("unknown problem protocol '" + protocol + "' (known: thesis, fontana, grid)");
  if (!(min_overlap >= 0.0 && min_overlap <= max_overlap && max_overlap <= 1.0))
    throw Error("problems: need 0 <= --min-overlap <= --max-overlap <= 1");
  if (perturbations < 0 || perturbations > 100000) throw Error("problems: --perturbations must be between 0 and 100000");
  if (!(t_lo >= 0.0 && t_lo <= t_hi && std::isfinite(t_hi))) throw Error("problems: need 0 <= translation lo <= hi");
  if (!(rot_lo_deg >= 0.0 && rot_lo_deg <= rot_hi_deg && rot_hi_deg <= 180.0))
    throw Error("problems: need 0 <= rotation lo <= hi <= 180 degrees");
  for (double r : grid_rot_deg)
    if (!(r >= 0.0 && r <= 180.0)) throw Error("problems: grid rotations must be in [0, 180] degrees");
  for (double t : grid_trans_m)
    if (!(t >= 0.0 && std::isfinite(t))) throw Error("problems: grid translations must be finite and >= 0");
}

std::vector<Problem> make_problems(const ProblemSpec& spec, std::size_t n, const std::vector<double>& overlap,
                                   const std::vector<Vec3d>& centroid_target, std::uint64_t seed) {
  spec.validate();
  if (overlap.size() != n * n || centroid_target.size() != n * n) throw Error("problems: overlap matrix does not match the view count");
  const KeyedRng rng(seed, 0, RngStream::kProblems);
  std::vector<Problem> out;
  std::uint64_t id = 0;
  auto emit = [&](std::size_t s, std::size_t t, const Mat4d& T_init) {
    Problem p;
    p.id = id;
    p.source = s;
    p.target = t;
    p.overlap = overlap[s * n + t];
    p.T_init = T_init;
    p.seed = seed;
    set_magnitudes(p);
    out.push_back(p);
  };
  for (std::size_t s = 0; s < n; ++s)
    for (std::size_t t = 0; t < n; ++t) {
      const double ov = overlap[s * n + t];
      if (s == t || ov < spec.min_overlap || ov > spec.max_overlap) continue;
      const Vec3d& c = centroid_target[s * n + t];
      if (spec.protocol == "grid") {
        for (double r : spec.grid_rot_deg)
          for (double tr : spec.grid_trans_m) {
            const Mat3d R = Eigen::AngleAxisd(r * kDeg, uniform_direction(rng, id, 0)).toRotationMatrix();
            emit(s, t, rotation_about(R, c, tr * uniform_direction(rng, id, 2)));
            ++id;
          }
        continue;
      }
      for (int k = 0; k < spec.perturbations; ++k) {
        const double angle = (spec.rot_lo_deg + (spec.rot_hi_deg - spec.rot_lo_deg) * rng.uniform(id, 4)) * kDeg;
        const Mat3d R = Eigen::AngleAxisd(angle, uniform_direction(rng, id, 0)).toRotationMatrix();
        if (spec.protocol == "thesis") {
          Vec3d tr;
          for (int a = 0; a < 3; ++a) tr[a] = spec.t_hi * (2.0 * rng.uniform(id, 5 + static_cast<std::uint32_t>(a)) - 1.0);
          emit(s, t, make_pose(R, tr));
        } else {
          const double length = spec.t_lo + (spec.t_hi - spec.t_lo) * rng.uniform(id, 5);
          emit(s, t, rotation_about(R, c, length * uniform_direction(rng, id, 2)));
        }
        ++id;
      }
    }
  return out;
}

}  // namespace synthreg
