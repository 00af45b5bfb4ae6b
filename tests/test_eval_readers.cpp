// regeval's trajectory readers (TUM, Redwood .log, KITTI) against poses written by hand in each
// format: the same trajectory must read back to the same matrices, and malformed files must
// fail with the file, line and reason.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/eval/readers.hpp"
#include "synthreg/pose_io.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::eval;

namespace {

std::vector<Mat4d> poses() {
  std::vector<Mat4d> out;
  for (int i = 0; i < 5; ++i) {
    Mat4d T = Mat4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.3 * i + 0.1, Vec3d(0.1 * i, 1, 0.2).normalized()).toRotationMatrix();
    T.topRightCorner<3, 1>() = Vec3d(0.5 * i, -0.25 * i, 1.0 + 0.125 * i);
    out.push_back(T);
  }
  return out;
}

// "%.17g" of every matrix entry, so the text holds the double exactly.
std::string row(const Mat4d& T, int r, const char* sep) {
  std::string s;
  char buf[40];
  for (int c = 0; c < 4; ++c) {
    std::snprintf(buf, sizeof buf, "%.17g", T(r, c));
    s += (c ? sep : "") + std::string(buf);
  }
  return s;
}

std::string message_of(const fs::path& f, std::size_t views) {
  try {
    (void)read_trajectory(f, views);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(EvalReaders, KittiLogAndTumReadBackTheSameTrajectory) {
  test::TempDir dir("eval_readers");
  const std::vector<Mat4d> P = poses();
  {
    std::ofstream kitti(dir / "trajectory_kitti.txt");
    for (const Mat4d& T : P) kitti << row(T, 0, " ") << " " << row(T, 1, " ") << " " << row(T, 2, " ") << "\n";
    std::ofstream log(dir / "trajectory.log");  // Redwood: "i i i+1" then the 4x4, tab-separated as Predator writes it
    for (std::size_t i = 0; i < P.size(); ++i) {
      log << i << "\t" << i << "\t" << i + 1 << "\n";
      for (int r = 0; r < 4; ++r) log << row(P[i], r, "\t") << "\n";
    }
  }
  std::vector<StampedPose> stamped;
  for (std::size_t i = 0; i < P.size(); ++i) stamped.push_back({static_cast<double>(i), P[i]});
  write_tum(dir / "trajectory.txt", stamped);
  for (const char* name : {"trajectory_kitti.txt", "trajectory.log", "trajectory.txt"}) {
    const std::vector<std::optional<Mat4d>> got = read_trajectory(dir / name, 7);
    ASSERT_EQ(got.size(), 7u) << name;
    for (std::size_t i = 0; i < P.size(); ++i) {
      ASSERT_TRUE(got[i].has_value()) << name << " view " << i;
      // KITTI and .log hold the matrix itself: exact. TUM goes through a quaternion: 1e-15.
      EXPECT_LE((*got[i] - P[i]).cwiseAbs().maxCoeff(), std::string(name) == "trajectory.txt" ? 1e-15 : 0.0) << name << " view " << i;
    }
    EXPECT_FALSE(got[5].has_value()) << name;  // views without a pose stay empty
    EXPECT_FALSE(got[6].has_value()) << name;
  }
}

TEST(EvalReaders, MalformedTrajectoriesNameTheFileLineAndReason) {
  test::TempDir dir("eval_readers_bad");
  const Mat4d T = poses()[1];
  auto write = [&](const std::string& name, const std::string& text) {
    test::write_text(dir / name, text);
    return dir / name;
  };
  const std::string kitti_line = row(T, 0, " ") + " " + row(T, 1, " ") + " " + row(T, 2, " ") + "\n";
  // More KITTI lines than views.
  EXPECT_NE(message_of(write("a_kitti.txt", kitti_line + kitti_line + kitti_line), 2).find("a_kitti.txt: line 3: view 2 does not exist (2 views)"),
            std::string::npos);
  // Eleven values.
  EXPECT_NE(message_of(write("b_kitti.txt", kitti_line.substr(0, kitti_line.rfind(' ')) + "\n"), 5).find("line 1: expected 8 (TUM) or 12 (KITTI) values, got 11"),
            std::string::npos);
  // A NaN.
  EXPECT_NE(message_of(write("c.txt", "0 nan 0 0 0 0 0 1\n"), 5).find("c.txt: line 1: a value is not finite"), std::string::npos);
  // Text where numbers belong.
  EXPECT_NE(message_of(write("d.txt", "# header\n0 1 2 x 0 0 0 1\n"), 5).find("d.txt: line 2: not a line of numbers"), std::string::npos);
  // A TUM stamp that is not a view index, and a zero quaternion.
  EXPECT_NE(message_of(write("e.txt", "0.5 0 0 0 0 0 0 1\n"), 5).find("is not a view index"), std::string::npos);
  EXPECT_NE(message_of(write("f.txt", "1 0 0 0 0 0 0 0\n"), 5).find("far from unit length"), std::string::npos);
  // A .log item cut short.
  const std::string msg = message_of(write("g.log", "0 0 1\n" + row(T, 0, " ") + "\n" + row(T, 1, " ") + "\n"), 5);
  EXPECT_NE(msg.find("g.log"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("(no error)"), std::string::npos) << msg;
  // A missing file.
  EXPECT_NE(message_of(dir / "absent_kitti.txt", 5).find("absent_kitti.txt: cannot open"), std::string::npos);
}
