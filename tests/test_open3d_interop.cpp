// Open3D reads our datasets as they are: examples/read_with_open3d.py --check back-projects
// every depth PNG with Open3D and must land on our PLY clouds (< 1 mm, pixel by pixel), with
// trajectory.log, groundtruth.txt and dataset.json agreeing on every pose. Skipped when
// /usr/bin/python3 has no open3d (scripts/install-deps installs python3-open3d, so CI runs it).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "synthreg/pose_io.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;

namespace {

const std::string kPython = "/usr/bin/python3";
const fs::path kExample = fs::path(SYNTHREG_SOURCE_DIR) / "examples" / "read_with_open3d.py";
const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";
constexpr int kViews = 3;

struct Outcome {
  int code = -1;
  std::string out;
};

Outcome run(const std::string& cmd, const fs::path& log) {
  const int status = std::system((cmd + " > " + log.string() + " 2>&1").c_str());
  std::ifstream in(log);
  Outcome r;
  r.out.assign(std::istreambuf_iterator<char>(in), {});
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string view_name(int i) { return "view 00000" + std::to_string(i); }

// One ideal and one noisy dataset of the bundled room, 640x480 (kinect_v1), shared by the tests.
class Open3dInterop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>("o3d");
    have_open3d_ = run(kPython + " -c 'import numpy, open3d'", dir_->path() / "import.txt").code == 0;
    if (!have_open3d_) return;
    for (const char* sensor : {"ideal", "gaussian"}) {
      const std::string args = " --views " + std::to_string(kViews) + " --sensor " + sensor + " --seed 3 -q -o ";
      const Outcome r = run(std::string(SYNTHREG_SYNTHGEN) + " " + kRoom.string() + args + (dir_->path() / sensor).string(),
                            dir_->path() / "synthgen.txt");
      if (r.code != 0) {
        setup_error_ = "synthgen --sensor " + std::string(sensor) + " exited " + std::to_string(r.code) + ":\n" + r.out;
        return;
      }
    }
  }
  static void TearDownTestSuite() { dir_.reset(); }

  void SetUp() override {
    if (!have_open3d_) GTEST_SKIP() << kPython << " cannot import open3d (apt install python3-open3d)";
    ASSERT_TRUE(setup_error_.empty()) << setup_error_;
  }

  static Outcome check(const fs::path& dataset) {
    return run(kPython + " " + kExample.string() + " " + dataset.string() + " --check", dir_->path() / "check.txt");
  }

  static inline std::unique_ptr<test::TempDir> dir_;
  static inline bool have_open3d_ = false;
  static inline std::string setup_error_;
};

}  // namespace

TEST_F(Open3dInterop, DepthBackProjectedByOpen3dLandsOnOurCloudsInEveryView) {
  for (const char* sensor : {"ideal", "gaussian"}) {
    const Outcome r = check(dir_->path() / sensor);
    EXPECT_EQ(r.code, 0) << sensor << "\n" << r.out;
    for (int i = 0; i < kViews; ++i) {
      const auto at = r.out.find(view_name(i));
      ASSERT_NE(at, std::string::npos) << sensor << ": no line for " << view_name(i) << "\n" << r.out;
      const auto eol = r.out.find('\n', at);
      EXPECT_EQ(r.out.substr(eol - 2, 2), "OK") << sensor << ": " << r.out.substr(at, eol - at);
    }
    EXPECT_NE(r.out.find("all " + std::to_string(kViews) + " views agree"), std::string::npos) << r.out;
  }
}

// The check is not vacuous: a .log holding world-to-camera matrices (the classic mistake) fails.
TEST_F(Open3dInterop, CheckFailsWhenTrajectoryLogHoldsWorldToCamera) {
  const fs::path flipped = dir_->path() / "flipped";
  fs::copy(dir_->path() / "ideal", flipped, fs::copy_options::recursive);
  std::vector<Mat4d> T_camera_world;
  for (const Mat4d& T_world_camera : read_log(flipped / "trajectory.log")) T_camera_world.push_back(rigid_inverse(T_world_camera));
  write_log(flipped / "trajectory.log", T_camera_world);
  const Outcome r = check(flipped);
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("trajectory.log disagrees with dataset.json"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("FAILED"), std::string::npos) << r.out;
}

// docs/outside_methods.md's worked example: examples/outside_method.py runs an outside method
// (Open3D's Python FPFH + RANSAC, standing in for DGR / FMR) on a dataset's problems and writes
// estimates.csv + method.json, and the same transforms as a 3DMatch .log; regeval scores both.
// On the ideal room with overlap >= 0.5 the global method must solve (10° / 0.6 m) at least 7 of
// the 8 problems through the estimates.csv form — a transposed or inverted conversion would
// fail them all — and the .log form must give the very same errors, problem by problem.
namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out(1);
  for (const char c : line) {
    if (c == ',')
      out.emplace_back();
    else
      out.back().push_back(c);
  }
  return out;
}

}  // namespace

TEST_F(Open3dInterop, OutsideMethodExampleIsScoredByRegevalInBothForms) {
  const fs::path ds = dir_->path() / "outside_ds", results = dir_->path() / "outside_results";
  const std::string gen = std::string(SYNTHREG_SYNTHGEN) + " " + kRoom.string() +
                          " --views 8 --width 160 --height 120 --sensor ideal --protocol thesis --min-overlap 0.5"
                          " --perturbations 1 --seed 5 -q -o " + ds.string();
  Outcome r = run(gen, dir_->path() / "outside_gen.txt");
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path example = fs::path(SYNTHREG_SOURCE_DIR) / "examples" / "outside_method.py";
  r = run(kPython + " " + example.string() + " " + ds.string() + " " + results.string() + " --log",
          dir_->path() / "outside_run.txt");
  ASSERT_EQ(r.code, 0) << r.out;
  r = run(std::string(SYNTHREG_REGEVAL) + " " + results.string() + " -q -o " + (dir_->path() / "outside_report").string(),
          dir_->path() / "outside_eval.txt");
  ASSERT_EQ(r.code, 0) << r.out;

  std::ifstream in(dir_->path() / "outside_report" / "per_problem.csv");
  std::string line;
  std::vector<std::string> header;
  std::map<std::string, std::map<std::string, std::vector<std::string>>> rows;  // method -> id -> row
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      header = split_csv(line);
      continue;
    }
    const auto row = split_csv(line);
    rows[row[0]][row[4]] = row;
  }
  auto col = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t status = col("status"), format = col("format"), rre = col("rre_deg"), rte = col("rte_m"),
                    success = col("success");
  ASSERT_EQ(rows["outside_ransac"].size(), 8u);
  ASSERT_EQ(rows["outside_ransac_log"].size(), 8u);
  int solved = 0;
  for (const auto& [id, row] : rows["outside_ransac"]) {
    EXPECT_EQ(row[status], "ok") << id;
    EXPECT_EQ(row[format], "estimates.csv") << id;
    solved += row[success] == "1";
    const auto& log_row = rows["outside_ransac_log"][id];
    EXPECT_EQ(log_row[format], "3dmatch_log") << id;
    EXPECT_NEAR(std::stod(log_row[rre]), std::stod(row[rre]), 1e-9) << id;
    EXPECT_NEAR(std::stod(log_row[rte]), std::stod(row[rte]), 1e-12) << id;
    std::printf("[ measured ] problem %s: RRE %.3f deg, RTE %.1f mm\n", id.c_str(), std::stod(row[rre]),
                1e3 * std::stod(row[rte]));
  }
  EXPECT_GE(solved, 7);
}
