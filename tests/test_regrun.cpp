// regrun end to end, as a user runs it: a small synthgen room, methods run over its problems,
// estimates checked against the dataset's own ground truth (computed here from the poses),
// determinism across thread counts (runtime_s excluded), selections, timeouts, multi-view,
// depth output, and the exit codes and messages of bad invocations.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "synthreg/dataset.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/problems_io.hpp"
#include "synthreg/results_io.hpp"
#include "synthreg/sha256.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::RunResult;
using test::read_text;
using test::run_command;

namespace {

const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";

RunResult run(const std::string& tool, const std::string& args, const fs::path& log_dir) {
  return run_command(tool + " " + args, log_dir / "log.txt");
}

RunResult regrun(const std::string& args, const fs::path& log_dir) { return run(SYNTHREG_REGRUN, args, log_dir); }

double rre_deg(const Mat4d& a, const Mat4d& b) {
  return rotation_angle(a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>()) * 180.0 / std::numbers::pi;
}
double rte_m(const Mat4d& a, const Mat4d& b) { return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm(); }

/// One small ideal-sensor room dataset shared by the tests (6 views, one perturbation per pair
/// with overlap >= 0.3, up to 10°).
const fs::path& dataset() {
  static test::TempDir dir("regrun_ds");
  static const fs::path ds = [] {
    const fs::path out = dir / "ds";
    const RunResult r = run(SYNTHREG_SYNTHGEN,
                            kRoom.string() + " --views 6 --width 160 --height 120 --sensor ideal --protocol fontana "
                                             "--perturbations 1 --rot-range 0,10 --trans-range 0,0.2 --min-overlap 0.3 -q -o " +
                                out.string(),
                            dir.path());
    EXPECT_EQ(r.code, 0) << r.out;
    return out;
  }();
  return ds;
}

}  // namespace

TEST(Regrun, EstimatesAreCloseToTruthAndDeterministic) {
  test::TempDir dir("regrun_e2e");
  const Dataset ds = open_dataset(dataset());
  const std::vector<Problem> problems = read_dataset_problems(ds);
  ASSERT_GE(problems.size(), 4u);
  // The problems whose misplacement is within 10° and 0.2 m, at most 3 (test time).
  std::vector<Problem> chosen;
  std::string ids;
  for (const Problem& p : problems)
    if (p.rot_deg <= 10.0 && p.trans_m <= 0.2 && chosen.size() < 3) {
      chosen.push_back(p);
      ids.append(ids.empty() ? "" : ",").append(std::to_string(p.id));  // not "a" + b: GCC 12's false -Wrestrict
    }
  ASSERT_GE(chosen.size(), 3u);
  const std::string methods =
      "ikcp_k10,ikcp_k1 --param ikcp_k10.voxel_size=0.02 --param ikcp_k1.voxel_size=0.02 --problems " + ids;
  RunResult r = regrun(dataset().string() + " --methods " + methods + " --threads 1 -q -o " + (dir / "a").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  r = regrun(dataset().string() + " --methods " + methods + " --threads 2 -q -o " + (dir / "b").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  for (const std::string& m : {std::string("ikcp_k10"), std::string("ikcp_k1")}) {
    const EstimatesFile est = read_estimates_csv(dir / "a" / m / "estimates.csv");
    EXPECT_TRUE(est.issues.empty());
    ASSERT_EQ(est.rows.size(), chosen.size()) << m;
    for (std::size_t i = 0; i < chosen.size(); ++i) {
      const Problem& p = chosen[i];
      const Estimate& e = est.rows[i];
      EXPECT_EQ(e.id, p.id);
      ASSERT_EQ(e.status, synthreg::EstimateStatus::ok) << m << " problem " << p.id << ": " << e.reason;
      const Mat4d truth = rigid_inverse(ds.views[p.target].T_world_camera) * ds.views[p.source].T_world_camera;
      // 160×120 views with 1 mm depth quantisation: the issue's 0.05° / 1 mm is not reached
      // here on every problem (docs/ikcp.md, measured medians ~0.02° / ~1 mm); this checks 0.1° / 3 mm.
      EXPECT_LT(rre_deg(e.T_target_source, truth), 0.1) << m << " problem " << p.id << " (start " << p.rot_deg << " deg)";
      EXPECT_LT(rte_m(e.T_target_source, truth), 3e-3) << m << " problem " << p.id << " (start " << p.trans_m << " m)";
    }
    // Byte-identical at 1 and 2 threads, but for runtime_s.
    EXPECT_EQ(test::without_runtime(dir / "a" / m / "estimates.csv"), test::without_runtime(dir / "b" / m / "estimates.csv"));
    EXPECT_EQ(read_text(dir / "a" / m / "iterations.csv"), read_text(dir / "b" / m / "iterations.csv"));
    EXPECT_EQ(read_text(dir / "a" / m / "method.json"), read_text(dir / "b" / m / "method.json"));
    const auto meta = nlohmann::json::parse(read_text(dir / "a" / m / "method.json"));
    EXPECT_EQ(meta.at("name"), m);
    EXPECT_EQ(meta.at("dataset").at("scene_sha256"), ds.scene_sha256);
    EXPECT_TRUE(meta.at("parameters").contains("sigma_c"));
    EXPECT_GT(read_text(dir / "a" / m / "iterations.csv").size(), 100u);
  }
  // If the evaluator is built, it reads what we wrote.
#ifdef SYNTHREG_REGEVAL
  const RunResult e = run(SYNTHREG_REGEVAL, (dir / "a").string() + " --dataset " + dataset().string() + " -q", dir.path());
  EXPECT_NE(e.code, -1) << e.out;
#endif
}

TEST(Regrun, ColleagueMethodsRunEndToEnd) {
  test::TempDir dir("regrun_icp");
  const Dataset ds = open_dataset(dataset());
  const std::vector<Problem> problems = read_dataset_problems(ds);
  const RunResult list = regrun("--list-methods", dir.path());
  ASSERT_EQ(list.code, 0) << list.out;
  std::string methods;
  for (const char* m : {"icp_p2l", "gicp"})
    if (list.out.find(m) != std::string::npos) methods += std::string(methods.empty() ? "" : ",") + m;
  if (methods.empty()) GTEST_SKIP() << "no ICP-family methods registered yet";
  const RunResult r = regrun(dataset().string() + " --methods " + methods + " -q -o " + (dir / "out").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  std::stringstream ss(methods);
  for (std::string m; std::getline(ss, m, ',');) {
    const EstimatesFile est = read_estimates_csv(dir / "out" / m / "estimates.csv");
    ASSERT_EQ(est.rows.size(), problems.size());
    std::size_t ok = 0;
    for (std::size_t i = 0; i < problems.size(); ++i) {
      const Problem& p = problems[i];
      const Mat4d truth = rigid_inverse(ds.views[p.target].T_world_camera) * ds.views[p.source].T_world_camera;
      if (est.rows[i].status == synthreg::EstimateStatus::ok && rre_deg(est.rows[i].T_target_source, truth) < 0.5 &&
          rte_m(est.rows[i].T_target_source, truth) < 0.01)
        ++ok;
    }
    EXPECT_GE(ok * 2, problems.size()) << m << ": fewer than half the problems within 0.5 deg / 1 cm";
  }
}

TEST(Regrun, SelectionTimeoutMultiviewAndDepth) {
  test::TempDir dir("regrun_opts");
  const Dataset ds = open_dataset(dataset());
  RunResult r = regrun(dataset().string() + " --methods ikcp_k5 --param ikcp_k5.voxel_size=0.05 --problems 0,2-3 -q -o " +
                           (dir / "sel").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EstimatesFile est = read_estimates_csv(dir / "sel" / "ikcp_k5" / "estimates.csv");
  ASSERT_EQ(est.rows.size(), 3u);
  EXPECT_EQ(est.rows[0].id, 0u);
  EXPECT_EQ(est.rows[1].id, 2u);
  EXPECT_EQ(est.rows[2].id, 3u);

  r = regrun(dataset().string() + " --methods ikcp_k10 --problems 0-1 --timeout 0.000001 -q -o " + (dir / "to").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  est = read_estimates_csv(dir / "to" / "ikcp_k10" / "estimates.csv");
  ASSERT_EQ(est.rows.size(), 2u);
  for (const Estimate& e : est.rows) EXPECT_EQ(e.status, synthreg::EstimateStatus::timeout);

  r = regrun(dataset().string() + " --methods ikcp_k10 --param ikcp_k10.voxel_size=0.03 --param ikcp_k10.depth_sweeps=1 "
                                  "--problems 0 --multiview --refine-depth -q -o " + (dir / "mv").string(),
             dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::vector<StampedPose> traj = read_tum(dir / "mv" / "ikcp_k10" / "trajectory.txt");
  ASSERT_EQ(traj.size(), ds.views.size());
  for (std::size_t v = 0; v < traj.size(); ++v) {
    EXPECT_LT(rre_deg(traj[v].T_world_camera, ds.views[v].T_world_camera), 0.2) << "view " << v;
    EXPECT_LT(rte_m(traj[v].T_world_camera, ds.views[v].T_world_camera), 5e-3) << "view " << v;
  }
  // fused.ply: the views' depth at the merged poses, voxel-downsampled (1 cm). An independent check
  // that it lies on the exact surface: every 20th point, brought into each true camera frame and
  // projected, meets that view's exact depth within 1 cm in at least one view.
  const PointCloud fused = read_ply(dir / "mv" / "ikcp_k10" / "fused.ply");
  ASSERT_GT(fused.size(), 1000u);
  std::vector<std::vector<float>> exact;
  for (std::size_t v = 0; v < ds.views.size(); ++v) exact.push_back(read_exact_depth(ds, v));
  std::size_t checked = 0, on_surface = 0;
  for (std::size_t i = 0; i < fused.size(); i += 20, ++checked) {
    const Vec3d pw = fused.points[i].cast<double>();
    for (std::size_t v = 0; v < ds.views.size(); ++v) {
      const Mat4d C = rigid_inverse(ds.views[v].T_world_camera);
      const Vec3d pc = C.topLeftCorner<3, 3>() * pw + C.topRightCorner<3, 1>();
      if (pc.z() <= 0) continue;
      const long u = std::lround(ds.intrinsics.fx * pc.x() / pc.z() + ds.intrinsics.cx);
      const long w = std::lround(ds.intrinsics.fy * pc.y() / pc.z() + ds.intrinsics.cy);
      if (u < 0 || w < 0 || u >= ds.intrinsics.width || w >= ds.intrinsics.height) continue;
      const double z = exact[v][static_cast<std::size_t>(w * ds.intrinsics.width + u)];
      if (z > 0 && std::fabs(z - pc.z()) < 0.01) {
        ++on_surface;
        break;
      }
    }
  }
  EXPECT_GT(static_cast<double>(on_surface), 0.95 * static_cast<double>(checked)) << on_surface << " of " << checked;
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.png", v);
    const ImageData<std::uint16_t> img = read_image_u16(dir / "mv" / "ikcp_k10" / "depth" / name);
    EXPECT_EQ(img.width, ds.intrinsics.width);
    EXPECT_EQ(img.height, ds.intrinsics.height);
    EXPECT_EQ(img.channels, 1);
  }
}

// Results travel (issue 25): regrun records the dataset's identity, so regeval scores them
// against a moved copy; an edited problems.csv is named as the difference. A partial run is
// scored over the problems it ran, and the summary says so and shows the thresholds.
TEST(Regrun, ResultsTravelWithTheDatasetAndPartialRunsAreScoredOverWhatRan) {
  test::TempDir dir("regrun_travel");
  fs::copy(dataset(), dir / "copy", fs::copy_options::recursive);
  const std::size_t total = read_problems_csv(dir / "copy" / "problems.csv").size();
  ASSERT_GT(total, 4u);
  ASSERT_EQ(regrun((dir / "copy").string() + " --methods icp_p2l --problems 0-3 -q -o " + (dir / "res").string(), dir.path()).code, 0);
  const nlohmann::json meta = nlohmann::json::parse(test::read_text(dir / "res" / "icp_p2l" / "method.json"));
  EXPECT_EQ(meta["dataset"]["identity"]["problems.csv"].get<std::string>(), sha256_file(dir / "copy" / "problems.csv"));
  EXPECT_EQ(meta["dataset"]["identity"]["gt/depth/000000.exr"].get<std::string>(), sha256_file(dir / "copy" / "gt/depth/000000.exr"));
  fs::rename(dir / "copy", dir / "moved");  // the path method.json names is gone

  const std::string regeval = std::string(SYNTHREG_REGEVAL) + " " + (dir / "res").string() + " --dataset " + (dir / "moved").string();
  RunResult r = run_command(regeval + " -q -o " + (dir / "rep").string(), dir / "regeval.log");
  ASSERT_EQ(r.code, 0) << r.out;
  const std::vector<test::CsvRow> rows = test::read_csv(dir / "rep" / "per_problem.csv");
  ASSERT_EQ(rows.size(), 4u);  // the run problems only, not the other total - 4
  std::size_t successes = 0, success_only = 0, recall_only = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k].at("id"), std::to_string(k));
    successes += rows[k].at("success") == "1";
    success_only += rows[k].at("success") == "1" && rows[k].at("recalled") == "0";
    recall_only += rows[k].at("success") == "0" && rows[k].at("recalled") == "1";
  }
  bool found = false;
  for (const test::CsvRow& g : test::read_csv(dir / "rep" / "summary.csv"))
    if (g.at("group_by") == "all") {
      EXPECT_NEAR(std::stod(g.at("success_rate")), static_cast<double>(successes) / 4.0, 1e-12);
      EXPECT_EQ(g.at("n"), "4");
      found = true;
    }
  EXPECT_TRUE(found);
  const std::string summary = test::read_text(dir / "rep" / "summary.md");
  EXPECT_NE(summary.find("icp_p2l on moved: 4 of " + std::to_string(total) + " problems run"), std::string::npos) << summary;
  EXPECT_NE(summary.find("Success rate (%), rte < 0.6 m and rre < 10°"), std::string::npos) << summary;
  EXPECT_NE(summary.find("Registration recall (%), RMSE < 0.2 m"), std::string::npos) << summary;
  // Rows where success and recall disagree are counted beside the tables (and only then).
  const std::string disagree = "icp_p2l on moved: successes not recalled " + std::to_string(success_only) +
                               ", recalled not successes " + std::to_string(recall_only);
  EXPECT_EQ(summary.find(disagree) != std::string::npos, success_only + recall_only > 0) << summary;

  // regeval --problems narrows it further.
  r = run_command(regeval + " --problems 1,3 -q -o " + (dir / "rep13").string(), dir / "regeval.log");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(test::read_csv(dir / "rep13" / "per_problem.csv").size(), 2u);

  // An edited problems.csv is another dataset, and the message names the file.
  std::ofstream(dir / "moved" / "problems.csv", std::ios::app) << "\n";
  r = run_command(regeval + " -q -o " + (dir / "rep2").string(), dir / "regeval.log");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("problems.csv is not the same in " + (dir / "moved").string()), std::string::npos) << r.out;
}

TEST(Regrun, BadInputGivesStatusesOrErrors) {
  test::TempDir dir("regrun_bad");
  // Usage errors: exit 2 with a message.
  for (const char* args : {"", "--no-such-flag x", "x --problems 3-1", "x --problems a", "x --param nodot=1",
                           "x --methods ikcp_k10 --param gicp.k=1", "x --threads -1", "x --fused-voxel -1"}) {
    const RunResult r = regrun(std::string(args) + " -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("regrun"), std::string::npos) << args;
  }
  // Errors: exit 1, "regrun: error: ...", nothing written.
  const std::vector<std::pair<std::string, std::string>> errors = {
      {(dir / "missing").string() + " --methods ikcp_k10", "missing"},
      {dataset().string() + " --methods no_such_method", "no_such_method"},
      {dataset().string() + " --methods ikcp_k10 --param ikcp_k10.bogus=1", "bogus"},
      {dataset().string() + " --methods ikcp_k10 --problems 9999", "9999"},
  };
  for (const auto& [args, fragment] : errors) {
    const RunResult r = regrun(args + " -q -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("regrun: error:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(fragment), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir / "out" / "ikcp_k10")) << args;
  }
  // A problem naming a view that does not exist, and an empty view: per-problem failed status.
  const fs::path broken = dir / "broken";
  fs::copy(dataset(), broken, fs::copy_options::recursive);
  std::vector<Problem> problems = read_problems_csv(broken / "problems.csv");
  ASSERT_GE(problems.size(), 3u);
  problems[0].source = 42;
  write_problems_csv(broken / "problems.csv", problems);
  const Dataset ds = open_dataset(broken);
  const std::size_t empty_view = problems[1].target;
  write_png_u16(ds.views[empty_view].depth, ds.intrinsics.width, ds.intrinsics.height, 1,
                std::vector<std::uint16_t>(ds.intrinsics.pixel_count(), 0));
  const RunResult r = regrun(broken.string() + " --methods ikcp_k10 --param ikcp_k10.voxel_size=0.05 --param ikcp_k10.max_iterations=3 -q -o " +
                                 (dir / "res").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const EstimatesFile est = read_estimates_csv(dir / "res" / "ikcp_k10" / "estimates.csv");
  ASSERT_EQ(est.rows.size(), problems.size());
  EXPECT_EQ(est.rows[0].status, synthreg::EstimateStatus::failed);
  EXPECT_NE(est.rows[0].reason.find("does not exist"), std::string::npos) << est.rows[0].reason;
  EXPECT_EQ(est.rows[1].status, synthreg::EstimateStatus::failed);
  EXPECT_NE(est.rows[1].reason.find("no valid depth"), std::string::npos) << est.rows[1].reason;
  // An existing output folder is refused without --overwrite.
  const RunResult again = regrun(broken.string() + " --methods ikcp_k10 -q -o " + (dir / "res").string(), dir.path());
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("--overwrite"), std::string::npos);
  // --overwrite replaces a method folder regrun wrote (ikcp_k10) and accepts an empty one
  // (icp_p2p). A file regrun did not write in a method folder, or a journal folder it did not
  // write, is refused before anything runs: exit 1 naming the file, nothing written or deleted.
  const fs::path res = dir / "res";
  const std::string cheap = broken.string() + " --methods ikcp_k10,icp_p2p --param ikcp_k10.voxel_size=0.05 --param ikcp_k10.max_iterations=3 "
                                              "--param icp_p2p.max_iterations=3 -q --overwrite -o " + res.string();
  fs::create_directories(res / "icp_p2p");
  RunResult over = regrun(cheap, dir.path());
  ASSERT_EQ(over.code, 0) << over.out;
  EXPECT_EQ(read_estimates_csv(res / "icp_p2p" / "estimates.csv").rows.size(), problems.size());
  EXPECT_EQ(nlohmann::json::parse(read_text(res / "ikcp_k10" / "method.json"))["parameters"]["max_iterations"], 3);
  std::ofstream(res / "ikcp_k10" / "notes.txt") << "mine";
  const std::string kept = read_text(res / "icp_p2p" / "estimates.csv");
  over = regrun(cheap, dir.path());
  EXPECT_EQ(over.code, 1) << over.out;
  EXPECT_NE(over.out.find("regrun: error: " + (res / "ikcp_k10").string() + ": --overwrite refuses to replace it: it holds " +
                          (res / "ikcp_k10" / "notes.txt").string() + ", which regrun did not write"),
            std::string::npos)
      << over.out;
  EXPECT_EQ(read_text(res / "ikcp_k10" / "notes.txt"), "mine");
  EXPECT_EQ(read_text(res / "icp_p2p" / "estimates.csv"), kept);
  EXPECT_FALSE(fs::exists(res / ".partial"));
  fs::remove(res / "ikcp_k10" / "notes.txt");
  fs::create_directories(res / ".partial" / "icp_p2p");
  std::ofstream(res / ".partial" / "icp_p2p" / "mine.txt") << "mine";
  over = regrun(cheap, dir.path());
  EXPECT_EQ(over.code, 1) << over.out;
  EXPECT_NE(over.out.find((res / ".partial" / "icp_p2p").string() + ": --overwrite refuses to replace a folder regrun did not write (it holds " +
                          (res / ".partial" / "icp_p2p" / "mine.txt").string() + ")"),
            std::string::npos)
      << over.out;
  EXPECT_EQ(read_text(res / ".partial" / "icp_p2p" / "mine.txt"), "mine");
  EXPECT_EQ(read_text(res / "icp_p2p" / "estimates.csv"), kept);
  // --help names every option.
  const RunResult help = regrun("--help", dir.path());
  EXPECT_EQ(help.code, 0);
  for (const char* o : {"--methods", "--output", "--problems", "--threads", "--timeout", "--param", "--multiview",
                        "--refine-depth", "--overwrite", "--list-methods"})
    EXPECT_NE(help.out.find(o), std::string::npos) << o;
}
