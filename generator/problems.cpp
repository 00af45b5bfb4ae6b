#include "synthreg/generator/problems.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/pose_io.hpp"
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

void fill_magnitudes(Problem& p) {
  p.rot_deg = rotation_angle(p.T_init.topLeftCorner<3, 3>()) / kDeg;
  p.trans_m = p.T_init.topRightCorner<3, 1>().norm();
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
    fill_magnitudes(p);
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

void write_problems_csv(const std::filesystem::path& path, const std::vector<Problem>& problems) {
  std::ofstream out(path);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << "# registration problems: register source view onto target view\n"
         "# t1..t12: row-major 3x4 misplacement T_init, applied to the source after it is put at its true place in the\n"
         "# target camera frame; a method starts from T_init * T_gt (T_gt = inv(T_world_target) * T_world_source, in pairs.csv)\n"
         "# rot_deg, trans_m: T_init's rotation angle and translation length\n"
         "id,source,target,overlap,t1,t2,t3,t4,t5,t6,t7,t8,t9,t10,t11,t12,rot_deg,trans_m,seed\n";
  for (const Problem& p : problems) {
    std::string row = std::to_string(p.id) + "," + std::to_string(p.source) + "," + std::to_string(p.target) + ",";
    row.append(exact_number(p.overlap));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) row.append(",").append(exact_number(p.T_init(r, c)));
    row.append(",").append(exact_number(p.rot_deg)).append(",").append(exact_number(p.trans_m));
    row.append(",").append(std::to_string(p.seed));
    out << row << '\n';
  }
  if (!out) throw Error(path.string() + ": write failed");
}

std::vector<Problem> read_problems_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  std::vector<Problem> out;
  std::string line;
  bool header = false;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) cells.push_back(cell);
    const std::string where = path.string() + ": line " + std::to_string(line_no);
    if (!header) {
      if (cells.size() < 16 || cells[0] != "id" || cells[1] != "source" || cells[2] != "target" || cells[3] != "overlap")
        throw Error(where + ": expected a header starting id,source,target,overlap,t1..t12");
      header = true;
      continue;
    }
    if (cells.size() < 16) throw Error(where + ": expected at least 16 columns, got " + std::to_string(cells.size()));
    auto number = [&](std::size_t k, const char* field) {
      std::size_t used = 0;
      double v = 0;
      try {
        v = std::stod(cells[k], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != cells[k].size() || !std::isfinite(v)) throw Error(where + ": field " + field + ": '" + cells[k] + "' is not a finite number");
      return v;
    };
    auto index = [&](std::size_t k, const char* field) {
      const double v = number(k, field);
      if (v < 0 || v != std::floor(v) || v > 1e15) throw Error(where + ": field " + field + ": not a non-negative integer");
      return static_cast<std::uint64_t>(v);
    };
    Problem p;
    p.id = index(0, "id");
    p.source = static_cast<std::size_t>(index(1, "source"));
    p.target = static_cast<std::size_t>(index(2, "target"));
    p.overlap = number(3, "overlap");
    for (int k = 0; k < 12; ++k) p.T_init(k / 4, k % 4) = number(4 + static_cast<std::size_t>(k), "t1..t12");
    const Mat3d R = p.T_init.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-6 || R.determinant() < 0)
      throw Error(where + ": t1..t12: the rotation is not orthonormal");
    p.seed = cells.size() > 18 ? index(18, "seed") : 0;
    fill_magnitudes(p);
    out.push_back(p);
  }
  if (!header) throw Error(path.string() + ": no header row");
  return out;
}

}  // namespace synthreg
