#include "synthreg/problems_io.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg {

void set_magnitudes(Problem& p) {
  p.rot_deg = rotation_angle(p.T_init.topLeftCorner<3, 3>()) * 180.0 / std::numbers::pi;
  p.trans_m = p.T_init.topRightCorner<3, 1>().norm();
}

void write_problems_csv(const std::filesystem::path& path, const std::vector<Problem>& problems) {
  std::ostringstream out;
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
  write_file_checked(path, out.str());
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
    set_magnitudes(p);
    out.push_back(p);
  }
  if (!header) throw Error(path.string() + ": no header row");
  return out;
}

}  // namespace synthreg
