#include "synthreg/pose_io.hpp"

#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"

namespace synthreg {

std::string exact_number(double value) {
  char buf[32];
  // Shortest representation that round-trips (std::to_chars), never locale-dependent.
  const auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

namespace {

std::vector<double> numbers_of(const std::string& line, const std::filesystem::path& path, std::size_t line_no) {
  std::vector<double> v;
  const char* p = line.data();
  const char* end = line.data() + line.size();
  while (p < end) {
    while (p < end && (*p == ' ' || *p == '\t' || *p == ',' || *p == '\r')) ++p;
    if (p >= end) break;
    double x = 0.0;
    const auto [next, ec] = std::from_chars(p, end, x);
    if (ec != std::errc()) throw Error(path.string() + ": line " + std::to_string(line_no) + ": not a number");
    if (!std::isfinite(x)) throw Error(path.string() + ": line " + std::to_string(line_no) + ": non-finite value");
    v.push_back(x);
    p = next;
  }
  return v;
}

void check_rotation(const Mat3d& R, const std::filesystem::path& path, std::size_t line_no) {
  if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw Error(path.string() + ": line " + std::to_string(line_no) + ": rotation is not orthonormal");
}

}  // namespace

void write_tum(const std::filesystem::path& path, const std::vector<StampedPose>& poses, const std::string& what) {
  std::ostringstream out;
  out << "# " << what << ", camera-to-world (T_world_camera)\n# timestamp tx ty tz qx qy qz qw\n";
  for (const StampedPose& p : poses) {
    const auto q = rotation_to_quaternion_xyzw(p.T_world_camera);
    out << exact_number(p.stamp);
    for (int k = 0; k < 3; ++k) out << ' ' << exact_number(p.T_world_camera(k, 3));
    for (double c : q) out << ' ' << exact_number(c);
    out << '\n';
  }
  write_file_checked(path, out.str());
}

std::vector<StampedPose> read_tum(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  std::vector<StampedPose> poses;
  std::string line;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const auto v = numbers_of(line, path, line_no);
    if (v.size() != 8)
      throw Error(path.string() + ": line " + std::to_string(line_no) + ": expected 8 values (timestamp tx ty tz qx qy qz qw), got " + std::to_string(v.size()));
    StampedPose p;
    p.stamp = v[0];
    try {
      p.T_world_camera = make_pose(quaternion_xyzw_to_rotation(v[4], v[5], v[6], v[7]), Vec3d(v[1], v[2], v[3]));
    } catch (const Error& e) {
      throw Error(path.string() + ": line " + std::to_string(line_no) + ": " + e.what());
    }
    poses.push_back(p);
  }
  return poses;
}

void write_log(const std::filesystem::path& path, const std::vector<Mat4d>& poses) {
  std::ostringstream out;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    out << i << ' ' << i << ' ' << i + 1 << '\n';
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) out << (c ? " " : "") << exact_number(poses[i](r, c));
      out << '\n';
    }
  }
  write_file_checked(path, out.str());
}

std::vector<Mat4d> read_log(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  std::vector<std::pair<std::size_t, std::string>> lines;
  std::string line;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.emplace_back(line_no, line);
  if (lines.size() % 5 != 0) throw Error(path.string() + ": expected 5 lines per pose (a header and 4 matrix rows), got " + std::to_string(lines.size()) + " lines");
  std::vector<Mat4d> poses;
  for (std::size_t k = 0; k < lines.size(); k += 5) {
    if (numbers_of(lines[k].second, path, lines[k].first).size() != 3)
      throw Error(path.string() + ": line " + std::to_string(lines[k].first) + ": expected a header of 3 integers");
    Mat4d T;
    for (int r = 0; r < 4; ++r) {
      const auto& [no, text] = lines[k + 1 + static_cast<std::size_t>(r)];
      const auto v = numbers_of(text, path, no);
      if (v.size() != 4) throw Error(path.string() + ": line " + std::to_string(no) + ": expected 4 values, got " + std::to_string(v.size()));
      for (int c = 0; c < 4; ++c) T(r, c) = v[static_cast<std::size_t>(c)];
    }
    if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
      throw Error(path.string() + ": line " + std::to_string(lines[k + 4].first) + ": last matrix row must be 0 0 0 1");
    check_rotation(T.topLeftCorner<3, 3>(), path, lines[k + 1].first);
    poses.push_back(T);
  }
  return poses;
}

}  // namespace synthreg
