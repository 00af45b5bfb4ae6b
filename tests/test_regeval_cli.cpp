// regeval end to end, as a user runs it: synthgen makes a dataset, "methods" write the exact
// truth and the initial guess, regeval must report exactly that; every kind of bad input is
// reported, counted and survived; the HTML report renders in headless Chromium; numpy/scipy
// recompute the metrics from the same files (tests/eval_crosscheck.py).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>

#include "synthreg/eval/depth_metrics.hpp"
#include "synthreg/dataset.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/results_io.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::CsvRow;
using test::read_csv;
using test::RunResult;
using test::read_text;
using test::run_command;

namespace {

const std::string kRegeval = SYNTHREG_REGEVAL;
const std::string kSynthgen = SYNTHREG_SYNTHGEN;
const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";


RunResult run_cmd(const std::string& cmd_line, const fs::path& log) { return run_command(cmd_line, log); }



double num(const CsvRow& r, const std::string& key) { return std::stod(r.at(key)); }

std::string cell(const CsvRow& r, const std::string& key) {
  const auto it = r.find(key);
  if (it == r.end()) {
    ADD_FAILURE() << "no column " << key << " in a row of " << r.size() << " cells";
    return {};
  }
  return it->second;
}

// The dataset is rendered once for every test of this file.
class RegevalCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("regeval_cli");
    const fs::path ds = dir_->path() / "ds";
    const RunResult r = run_cmd(kSynthgen + " " + kRoom.string() + " --views 8 --width 160 --height 120 --perturbations 3 -q -o " + ds.string(),
                                dir_->path() / "synthgen.log");
    ASSERT_EQ(r.code, 0) << r.out;
    dataset_ = new Dataset(open_dataset(ds));
    problems_ = new std::vector<Problem>(read_dataset_problems(*dataset_));
    ASSERT_GE(problems_->size(), 20u);
  }
  static void TearDownTestSuite() {
    delete problems_;
    delete dataset_;
    delete dir_;
  }

  [[nodiscard]] static const fs::path& ds() { return dataset_->root; }
  [[nodiscard]] static Mat4d T_gt(const Problem& p) { return dataset_->T_target_source(p.source, p.target); }

  // A method folder with method.json naming the dataset (and its sha256 if asked).
  static fs::path method(const fs::path& results, const std::string& name, const std::string& dataset_sha = "") {
    const fs::path m = results / name;
    fs::create_directories(m);
    nlohmann::json j = {{"name", name}, {"version", "test"}};
    if (dataset_sha.empty())
      j["dataset"] = ds().string();
    else
      j["dataset"] = {{"path", ds().string()}, {"sha256", dataset_sha}};
    test::write_text(m / "method.json", j.dump(2));
    return m;
  }

  static std::vector<Estimate> estimates(bool initial_guess) {
    std::vector<Estimate> out;
    for (const Problem& p : *problems_) {
      Estimate e;
      e.id = p.id;
      e.runtime_s = 0.01 * static_cast<double>(p.id + 1);
      e.T_target_source = initial_guess ? Mat4d(p.T_init * T_gt(p)) : T_gt(p);
      out.push_back(e);
    }
    return out;
  }

  static RunResult regeval(const std::string& args, const fs::path& log_dir) {
    return run_cmd(kRegeval + " " + args, log_dir / "regeval.log");
  }

  static std::map<std::string, std::vector<CsvRow>> rows_by_method(const fs::path& results) {
    std::map<std::string, std::vector<CsvRow>> out;
    for (const CsvRow& r : read_csv(results / "report" / "per_problem.csv")) out[r.at("method")].push_back(r);
    return out;
  }

  static nlohmann::json summary(const fs::path& results) { return nlohmann::json::parse(read_text(results / "report" / "summary.json")); }

  static std::size_t issue_count(const nlohmann::json& s, const std::string& method, const std::string& kind) {
    std::size_t n = 0;
    for (const auto& i : s["issues"])
      if (i["method"] == method && i["kind"] == kind) n += i["count"].get<std::size_t>();
    return n;
  }

  static test::TempDir* dir_;
  static Dataset* dataset_;
  static std::vector<Problem>* problems_;
};

test::TempDir* RegevalCli::dir_ = nullptr;
Dataset* RegevalCli::dataset_ = nullptr;
std::vector<Problem>* RegevalCli::problems_ = nullptr;

}  // namespace

TEST_F(RegevalCli, ExactTruthScoresZeroAndTheInitialGuessScoresTheMisalignment) {
  test::TempDir work("regeval_e2e");
  const fs::path results = work / "results";
  write_estimates_csv(method(results, "exact") / "estimates.csv", estimates(false));
  write_estimates_csv(method(results, "initial") / "estimates.csv", estimates(true));
  const RunResult r = regeval(results.string(), work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("# regeval summary"), std::string::npos);  // Markdown on stdout
  for (const char* f : {"per_problem.csv", "summary.csv", "summary.json", "summary.md", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(results / "report" / f)) << f;
  for (const auto& e : fs::directory_iterator(results))  // nothing half-written left beside it
    EXPECT_TRUE(e.path().filename() == "report" || e.path().filename() == "exact" || e.path().filename() == "initial") << e.path();

  auto rows = rows_by_method(results);
  ASSERT_EQ(rows["exact"].size(), problems_->size());
  ASSERT_EQ(rows["initial"].size(), problems_->size());
  std::map<std::uint64_t, const Problem*> by_id;
  for (const Problem& p : *problems_) by_id[p.id] = &p;
  for (const CsvRow& row : rows["exact"]) {
    EXPECT_EQ(row.at("status"), "ok");
    for (const char* k : {"rre_deg", "rte_m", "rmse_m", "mae_m", "fontana_err"}) EXPECT_EQ(num(row, k), 0.0) << k << " id " << row.at("id");
    EXPECT_EQ(row.at("success"), "1");
    EXPECT_EQ(row.at("recalled"), "1");
    EXPECT_GT(num(row, "points"), 1000);
  }
  for (const CsvRow& row : rows["initial"]) {
    const Problem& p = *by_id.at(std::stoull(row.at("id")));
    EXPECT_EQ(row.at("status"), "ok");
    // Independent truth: T_est = T_init·T_gt, so R_gtᵀR_est has T_init's angle (problems.csv rot_deg),
    // and t_est − t_gt = (R_init − I)·t_gt + t_init.
    EXPECT_NEAR(num(row, "rre_deg"), p.rot_deg, 1e-9 * std::max(1.0, p.rot_deg)) << p.id;
    const Mat4d G = T_gt(p);
    const Vec3d dt = (p.T_init.topLeftCorner<3, 3>() - Mat3d::Identity()) * G.topRightCorner<3, 1>() + p.T_init.topRightCorner<3, 1>();
    EXPECT_NEAR(num(row, "rte_m"), dt.norm(), 1e-12) << p.id;
    for (const char* k : {"rre_deg", "rte_m", "rmse_m", "mae_m", "fontana_err"})
      EXPECT_EQ(num(row, k), num(row, std::string("init_") + k)) << k << " id " << p.id;
    EXPECT_EQ(num(row, "init_rot_deg"), p.rot_deg);
    EXPECT_EQ(num(row, "init_trans_m"), p.trans_m);
    EXPECT_EQ(row.at("success") == "1", num(row, "rte_m") < 0.6 && num(row, "rre_deg") < 10);
    EXPECT_GT(num(row, "rmse_m"), 0);
  }
  const nlohmann::json s = summary(results);
  for (const auto& g : s["groups"]) {
    if (g["group_by"] != "all") continue;
    if (g["method"] == "exact") {
      EXPECT_EQ(g["success_rate"].get<double>(), 1.0);
      EXPECT_EQ(g["n"].get<std::size_t>(), problems_->size());
    }
    if (g["method"] == "initial") {
      // The initial guess's RRE is its misalignment: ρ(RRE, initial rotation) = 1.
      EXPECT_NEAR(g["metrics"]["rre_deg"]["spearman"]["init_rot_deg"]["rho"].get<double>(), 1.0, 1e-12);
    }
  }
  EXPECT_TRUE(s["issues"].empty()) << s["issues"].dump();
  const std::string md = read_text(results / "report" / "summary.md");
  EXPECT_NE(md.find("| exact | 100.0 |"), std::string::npos) << md;
  EXPECT_EQ(md.find("3DMatch .info approximation"), std::string::npos);  // only when asked

  // --3dmatch-compat: the exact truth has p = 0 and is recalled; the approximation never exceeds
  // the exact RMSE by much (it drops the lever-arm factor 2 of the rotation part).
  // Run again: the default report folder (results/report) exists, so --overwrite is needed.
  const std::string md_before = read_text(results / "report" / "summary.md");
  const RunResult again = regeval(results.string() + " --3dmatch-compat", work.path());
  EXPECT_EQ(again.code, 1) << again.out;
  EXPECT_NE(again.out.find("regeval: error: " + (results / "report").string() + ": exists (use --overwrite to replace it)"), std::string::npos)
      << again.out;
  EXPECT_EQ(read_text(results / "report" / "summary.md"), md_before);
  ASSERT_EQ(regeval(results.string() + " --3dmatch-compat --overwrite", work.path()).code, 0);
  for (const CsvRow& row : read_csv(results / "report" / "per_problem.csv")) {
    const double approx = num(row, "rmse_3dmatch_approx");
    if (row.at("method") == "exact") {
      EXPECT_LT(approx, 1e-12);  // T_gt⁻¹·T_gt is the identity up to rounding
      EXPECT_EQ(row.at("recalled_3dmatch"), "1");
    } else {
      EXPECT_GT(approx, 0.0);
      EXPECT_EQ(row.at("recalled_3dmatch") == "1", approx <= 0.2);
    }
  }
  EXPECT_NE(read_text(results / "report" / "summary.md").find("3DMatch .info approximation"), std::string::npos);
}

TEST_F(RegevalCli, FusedCloudOfTheExactSurfaceScoresPerfectAndALiftedOneItsLift) {
  test::TempDir work("regeval_fused");
  const fs::path results = work / "results";
  // "exact": every view's exact depth back-projected, written in a gauge-shifted world with a
  // trajectory in the same gauge, so regeval must undo the gauge with the trajectory's alignment.
  // "lifted": the same points 5 mm higher in the dataset world, no trajectory (no alignment).
  Mat4d gauge = Mat4d::Identity();
  gauge.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Vec3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  gauge.topRightCorner<3, 1>() = Vec3d(0.3, -1.2, 2.0);
  PointCloud exact, lifted;
  std::vector<StampedPose> poses;
  for (const DatasetView& view : dataset_->views) {
    const std::vector<float> depth = read_exact_depth(*dataset_, view.index);
    const PinholeIntrinsics& k = dataset_->intrinsics;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const double z = depth[static_cast<std::size_t>(v * k.width + u)];
        if (!(z > 0)) continue;
        const Vec3d w = view.T_world_camera.topLeftCorner<3, 3>() * (z * k.ray_z1(u, v)) + view.T_world_camera.topRightCorner<3, 1>();
        exact.points.push_back((gauge.topLeftCorner<3, 3>() * w + gauge.topRightCorner<3, 1>()).cast<float>());
        lifted.points.push_back((w + Vec3d(0, 0, 0.005)).cast<float>());
      }
    poses.push_back({static_cast<double>(view.index), gauge * view.T_world_camera});
  }
  const fs::path me = method(results, "exact");
  write_tum(me / "trajectory.txt", poses, "test trajectory");
  write_ply(me / "fused.ply", exact);
  write_ply(method(results, "lifted") / "fused.ply", lifted);
  const RunResult r = regeval(results.string() + " --recon-voxel 0 --fscore-tau 0.02", work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::vector<CsvRow> rows = read_csv(results / "report" / "recon.csv");
  ASSERT_EQ(rows.size(), 2u);
  for (const CsvRow& row : rows) {
    EXPECT_EQ(num(row, "points_recon"), static_cast<double>(exact.size()));
    EXPECT_EQ(num(row, "points_gt"), static_cast<double>(exact.size()));
    EXPECT_EQ(num(row, "precision"), 1.0);
    EXPECT_EQ(num(row, "tau_m"), 0.02);
    if (row.at("method") == "exact") {
      EXPECT_EQ(row.at("alignment"), "umeyama_se3");
      EXPECT_LT(num(row, "accuracy_mean_m"), 1e-6);  // float storage of fused.ply
      EXPECT_LT(num(row, "completeness_mean_m"), 1e-6);
      EXPECT_EQ(num(row, "recall"), 1.0);
      EXPECT_EQ(num(row, "fscore"), 1.0);
    } else {
      EXPECT_EQ(row.at("alignment"), "none");
      EXPECT_GT(num(row, "accuracy_mean_m"), 1e-3);  // the floor and ceiling are exactly 5 mm away
      EXPECT_LT(num(row, "accuracy_mean_m"), 0.005 + 1e-6);  // nothing is farther than the lift
    }
  }
  EXPECT_NE(read_text(results / "report" / "report.html").find("id=\"plot-recon-recall\""), std::string::npos);
  EXPECT_NE(read_text(results / "report" / "summary.md").find("## Fused cloud vs the exact surface"), std::string::npos);
  // A fused.ply with a NaN point is reported, not a crash; the method is then unscored.
  PointCloud bad = lifted;
  bad.points[3].x() = std::numeric_limits<float>::quiet_NaN();
  test::TempDir work2("regeval_fused_bad");
  write_ply(method(work2 / "results", "nan") / "fused.ply", bad);
  const RunResult r2 = regeval((work2 / "results").string(), work2.path());
  EXPECT_EQ(r2.code, 1) << r2.out;
  EXPECT_NE(r2.out.find("fused.ply: point 3 is not finite"), std::string::npos) << r2.out;
}

TEST_F(RegevalCli, ReadsThreeDMatchLogFontanaResultsTrajectoriesAndDepth) {
  test::TempDir work("regeval_formats");
  const fs::path results = work / "results";
  // 3DMatch .log: "i j N" with T mapping fragment j into fragment i (source j, target i).
  {
    std::ofstream log(method(results, "log") / "pairs.log");
    std::set<std::pair<std::size_t, std::size_t>> done;
    for (const Problem& p : *problems_) {
      if (!done.insert({p.source, p.target}).second) continue;
      const Mat4d T = T_gt(p);
      log << p.target << "\t" << p.source << "\t" << dataset_->views.size() << "\n";
      for (int r = 0; r < 4; ++r) log << exact_number(T(r, 0)) << "\t" << exact_number(T(r, 1)) << "\t" << exact_number(T(r, 2)) << "\t" << exact_number(T(r, 3)) << "\n";
    }
  }
  // Fontana *_result.txt: the correction after the misplacement; perfect = inv(T_init); repeated spaces.
  {
    std::ofstream f(method(results, "fontana") / "room_local_result.txt");
    f << "# test\nid;initial_error;final_error;transformation;status_code\n";
    for (const Problem& p : *problems_) {
      const Mat4d C = rigid_inverse(p.T_init);
      f << p.id << ";1;0;";
      for (int k = 0; k < 16; ++k) f << (k ? "  " : "") << exact_number(C(k / 4, k % 4));
      f << ";" << (p.id == 0 ? "OOM" : "ok") << "\n";
    }
  }
  // Multi-view trajectory in another gauge, and refined depth equal to the exact depth.
  {
    const fs::path m = method(results, "multiview");
    Mat4d gauge = Mat4d::Identity();
    gauge.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.7, Vec3d(0, 1, 0)).toRotationMatrix();
    gauge.topRightCorner<3, 1>() = Vec3d(1, 2, 3);
    std::vector<StampedPose> poses;
    for (const DatasetView& v : dataset_->views) poses.push_back({static_cast<double>(v.index), gauge * v.T_world_camera});
    write_tum(m / "trajectory.txt", poses);
    fs::create_directories(m / "depth");
    for (std::size_t v = 0; v < 2; ++v) {
      const std::vector<float> d = read_exact_depth(*dataset_, v);
      write_exr(m / "depth" / ("00000" + std::to_string(v) + ".exr"), dataset_->intrinsics.width, dataset_->intrinsics.height, {"Z"}, d);
    }
  }
  const RunResult r = regeval(results.string(), work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  auto rows = rows_by_method(results);
  ASSERT_EQ(rows["log"].size(), problems_->size());
  for (const CsvRow& row : rows["log"]) {
    EXPECT_EQ(row.at("status"), "ok");
    EXPECT_EQ(row.at("format"), "3dmatch_log");
    EXPECT_LT(num(row, "rmse_m"), 1e-15);
  }
  for (const CsvRow& row : rows["fontana"]) {
    EXPECT_EQ(row.at("format"), "fontana");
    if (row.at("id") == "0") {
      EXPECT_EQ(row.at("status"), "oom");
      EXPECT_EQ(row.at("success"), "0");
      continue;
    }
    EXPECT_EQ(row.at("status"), "ok");
    EXPECT_LT(num(row, "rre_deg"), 1e-6);
    EXPECT_LT(num(row, "rmse_m"), 1e-12);
    EXPECT_EQ(row.at("success"), "1");
  }
  const std::vector<CsvRow> traj = read_csv(results / "report" / "trajectory.csv");
  ASSERT_EQ(traj.size(), 1u);
  EXPECT_EQ(traj[0].at("alignment"), "umeyama_se3");
  EXPECT_LT(num(traj[0], "ate_rmse_m"), 1e-9);
  EXPECT_LT(num(traj[0], "pair_rre_median_deg"), 1e-6);
  EXPECT_EQ(num(traj[0], "pair_success_rate"), 1.0);
  const std::vector<CsvRow> depth = read_csv(results / "report" / "depth.csv");
  ASSERT_EQ(depth.size(), 4u);  // 2 frames × (refined, input)
  for (const CsvRow& d : depth) {
    if (d.at("which") == "refined") {
      EXPECT_EQ(num(d, "rmse"), 0.0);
      EXPECT_EQ(num(d, "coverage"), 1.0);
      EXPECT_EQ(num(d, "delta1"), 1.0);
    } else {
      EXPECT_TRUE(std::isfinite(num(d, "rmse")));
    }
  }
  EXPECT_EQ(summary(results)["options"]["depth_pixels"], "all");

  // --depth-overlap: the same frames scored only where another view sees them; gt_pixels is the
  // count of seen_by_other_views (the mask itself is checked analytically in test_eval_metrics).
  const RunResult o = regeval(results.string() + " --depth-overlap --overwrite", work.path());
  ASSERT_EQ(o.code, 0) << o.out;
  EXPECT_EQ(summary(results)["options"]["depth_pixels"], "seen_by_another_view");
  EXPECT_NE(o.out.find("pixels another view sees"), std::string::npos) << o.out;
  const std::vector<CsvRow> seen = read_csv(results / "report" / "depth.csv");
  ASSERT_EQ(seen.size(), depth.size());
  std::vector<std::vector<float>> exact;
  std::vector<Mat4d> poses;
  for (std::size_t v = 0; v < dataset_->views.size(); ++v) {
    exact.push_back(read_exact_depth(*dataset_, v));
    poses.push_back(dataset_->views[v].T_world_camera);
  }
  for (std::size_t row = 0; row < seen.size(); ++row) {
    const std::size_t view = static_cast<std::size_t>(num(seen[row], "view"));
    const std::vector<std::uint8_t> mask = eval::seen_by_other_views(dataset_->intrinsics, exact, poses, view);
    std::size_t count = 0;
    for (std::size_t i = 0; i < mask.size(); ++i) count += mask[i] && exact[view][i] >= 0.1f;  // --depth-min
    EXPECT_EQ(static_cast<std::size_t>(num(seen[row], "gt_pixels")), count) << "view " << view;
    EXPECT_GT(count, 0u);
    EXPECT_LT(num(seen[row], "gt_pixels"), num(depth[row], "gt_pixels")) << "view " << view;
    if (seen[row].at("which") == "refined") {
      EXPECT_EQ(num(seen[row], "rmse"), 0.0);
    }
  }
}

TEST_F(RegevalCli, BrokenRowsAreScoredInvalidAndCounted) {
  test::TempDir work("regeval_broken");
  const fs::path results = work / "results";
  std::vector<Estimate> e = estimates(false);
  const std::size_t n = e.size();
  e[1].T_target_source(0, 1) += 1e-4;  // small defect: repaired and flagged
  e[2].T_target_source(0, 1) += 0.2;   // large: invalid_output
  e[4].status = synthreg::EstimateStatus::failed;
  const fs::path m = method(results, "broken");
  write_estimates_csv(m / "estimates.csv", {e.begin(), e.end() - 5});  // the last 5 rows missing
  std::string text = read_text(m / "estimates.csv");
  std::istringstream in(text);
  std::string out, line;
  int data_row = -1;
  while (std::getline(in, line)) {
    if (line[0] != '#' && line.rfind("id,", 0) != 0) {
      ++data_row;
      if (data_row == 0) line.replace(line.find(",ok,") + 4, 0, "");  // untouched
      if (data_row == 3) {                                            // NaN entry
        std::vector<std::string> c;
        std::stringstream ss(line);
        for (std::string x; std::getline(ss, x, ',');) c.push_back(x);
        c[4] = "nan";
        line.clear();
        for (std::size_t k = 0; k < c.size(); ++k) line += (k ? "," : "") + c[k];
        line += ",";
      }
      if (data_row == 5) line = line.substr(0, line.rfind(',', line.rfind(',') - 1));  // wrong column count
      if (data_row == 6) line = "garbage,row";                                          // no readable id
    }
    out += line + "\n";
  }
  test::write_text(m / "estimates.csv", out);
  const RunResult r = regeval(results.string(), work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  std::map<std::uint64_t, CsvRow> by_id;
  auto rows = rows_by_method(results);
  for (const CsvRow& row : rows["broken"]) by_id[std::stoull(row.at("id"))] = row;
  ASSERT_EQ(by_id.size(), n);
  EXPECT_EQ(cell(by_id[e[0].id], "status"), "ok");
  EXPECT_EQ(cell(by_id[e[1].id], "status"), "ok");
  EXPECT_EQ(cell(by_id[e[1].id], "repaired"), "1");
  EXPECT_GT(num(by_id[e[1].id], "defect"), 0.9e-4);
  EXPECT_LT(num(by_id[e[1].id], "defect"), 2.1e-4);
  EXPECT_LT(num(by_id[e[1].id], "rre_deg"), 0.01);
  EXPECT_EQ(cell(by_id[e[2].id], "status"), "invalid_output");
  EXPECT_NE(cell(by_id[e[2].id], "reason").find("not orthonormal"), std::string::npos);
  EXPECT_EQ(cell(by_id[e[3].id], "status"), "invalid_output");
  EXPECT_NE(cell(by_id[e[3].id], "reason").find("not a finite number"), std::string::npos) << cell(by_id[e[3].id], "reason");
  EXPECT_EQ(cell(by_id[e[4].id], "status"), "failed");
  EXPECT_EQ(cell(by_id[e[4].id], "rre_deg"), "nan");
  EXPECT_EQ(cell(by_id[e[5].id], "status"), "invalid_output");
  EXPECT_NE(cell(by_id[e[5].id], "reason").find("columns"), std::string::npos);
  EXPECT_EQ(cell(by_id[e[6].id], "status"), "missing");  // its row had no readable id
  for (std::size_t k = n - 5; k < n; ++k) EXPECT_EQ(cell(by_id[e[k].id], "status"), "missing");
  const nlohmann::json s = summary(results);
  EXPECT_EQ(issue_count(s, "broken", "missing_rows"), 6u);
  EXPECT_EQ(issue_count(s, "broken", "reader"), 1u);      // the row without an id
  EXPECT_EQ(issue_count(s, "broken", "broken_row"), 3u);  // NaN, column count, non-orthonormal
  EXPECT_EQ(issue_count(s, "broken", "repaired"), 1u);
  for (const auto& g : s["groups"])
    if (g["group_by"] == "all") {
      EXPECT_EQ(g["n_invalid"], 3);
      EXPECT_EQ(g["n_missing"], 6);
      EXPECT_EQ(g["n_failed"], 1);
      EXPECT_NEAR(g["success_rate"].get<double>(), static_cast<double>(n - 10) / static_cast<double>(n), 1e-15);
    }
  EXPECT_NE(read_text(results / "report" / "summary.md").find("missing_rows"), std::string::npos);
}

TEST_F(RegevalCli, MissingMethodFolderIsReportedAndAloneExitsOne) {
  test::TempDir work("regeval_missing");
  const fs::path results = work / "results";
  write_estimates_csv(method(results, "exact") / "estimates.csv", estimates(false));
  RunResult r = regeval(results.string() + " --method exact --method nosuch", work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(issue_count(summary(results), "nosuch", "missing_method"), 1u);
  EXPECT_NE(r.out.find("nosuch"), std::string::npos);
  fs::remove_all(results / "report");
  r = regeval(results.string() + " --method nosuch", work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("regeval: error: "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("method folder does not exist"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(results / "report"));
}

TEST_F(RegevalCli, ResultsForADifferentDatasetAreRefused) {
  test::TempDir work("regeval_mismatch");
  const fs::path results = work / "results";
  write_estimates_csv(method(results, "exact") / "estimates.csv", estimates(false));
  write_estimates_csv(method(results, "other", std::string(64, 'a')) / "estimates.csv", estimates(false));
  RunResult r = regeval(results.string(), work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json s = summary(results);
  EXPECT_EQ(issue_count(s, "other", "dataset_mismatch"), 1u);
  EXPECT_EQ(rows_by_method(results).count("other"), 0u);
  // A path mismatch against --dataset (no sha recorded) is refused too.
  const fs::path copy = work / "elsewhere";
  fs::create_directories(copy);
  fs::copy_file(ds() / "dataset.json", copy / "dataset.json");
  r = regeval(results.string() + " --method exact --overwrite --dataset " + copy.string(), work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("results for a different dataset"), std::string::npos) << r.out;
}

TEST_F(RegevalCli, NothingToScoreExitsOneWithTheReason) {
  test::TempDir work("regeval_nothing");
  const fs::path results = work / "results";
  fs::create_directories(results);
  RunResult r = regeval(results.string(), work.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("no method folders"), std::string::npos) << r.out;
  method(results, "empty");
  r = regeval(results.string(), work.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("nothing to score"), std::string::npos) << r.out;
  test::write_text(results / "empty" / "estimates.csv", "this,is,not,our,header\n1,2,3,4,5\n");
  r = regeval(results.string(), work.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("header lacks"), std::string::npos) << r.out;
  fs::create_directories(results / "nodataset");
  test::write_text(results / "nodataset" / "estimates.csv", "id,status,runtime_s\n");
  r = regeval(results.string() + " --method nodataset", work.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("does not name one"), std::string::npos) << r.out;
  r = regeval((work / "does_not_exist").string(), work.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_FALSE(fs::exists(results / "report"));
  EXPECT_EQ(regeval("", work.path()).code, 2);
  EXPECT_EQ(regeval(results.string() + " --success-rre -1", work.path()).code, 2);
  // Numbers are decimal (no C prefixes, no wrapped negatives): a usage error naming the option.
  for (const char* bad : {" --success-rte 0x1", " --threads -1", " --max-points 1e3", " --recall-rmse nan", " --problems 1-x"}) {
    r = regeval(results.string() + bad, work.path());
    EXPECT_EQ(r.code, 2) << bad << "\n" << r.out;
    EXPECT_NE(r.out.find(std::string(bad).substr(1, std::string(bad).find(' ', 1) - 1)), std::string::npos) << bad << "\n" << r.out;
  }
  EXPECT_FALSE(fs::exists(results / "report"));
  // A dataset where results belong (its cloud/, depth/, gt/, rgb/ would pass for methods): bad usage.
  fs::create_directories(work / "ds" / "cloud");
  test::write_text(work / "ds" / "dataset.json", "{}");
  r = regeval((work / "ds").string(), work.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("is a dataset (it holds dataset.json), not a results folder"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(work / "ds" / "report"));
  EXPECT_EQ(regeval("--help", work.path()).code, 0);
}

// Several results folders are scored as one, a column per dataset (the Comparative Evaluation thesis's tables): the same
// method on two datasets gives two cells; the same method on the same dataset in two folders, two
// different datasets under one folder name, or several folders without -o are refused.
TEST_F(RegevalCli, SeveralResultsFoldersGiveAColumnPerDataset) {
  test::TempDir work("regeval_several");
  const fs::path copy = work / "ds_copy";
  fs::copy(ds(), copy, fs::copy_options::recursive);
  auto method_on = [](const fs::path& results, const std::string& name, const fs::path& dataset) {
    const fs::path m = results / name;
    fs::create_directories(m);
    test::write_text(m / "method.json", nlohmann::json({{"name", name}, {"dataset", dataset.string()}}).dump());
    return m;
  };
  const fs::path a = work / "a", b = work / "b", report = work / "report";
  write_estimates_csv(method_on(a, "exact", ds()) / "estimates.csv", estimates(false));
  write_estimates_csv(method_on(a, "initial", ds()) / "estimates.csv", estimates(true));
  write_estimates_csv(method_on(b, "exact", copy) / "estimates.csv", estimates(false));
  RunResult r = regeval(a.string() + " " + b.string() + " -o " + report.string(), work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  std::map<std::string, std::size_t> rows;  // "method/dataset" -> rows
  for (const CsvRow& row : read_csv(report / "per_problem.csv")) {
    ++rows[row.at("method") + "/" + row.at("dataset")];
    if (row.at("method") == "exact") {
      EXPECT_EQ(num(row, "rre_deg"), 0.0) << row.at("dataset");
    }
  }
  EXPECT_EQ(rows["exact/ds"], problems_->size());
  EXPECT_EQ(rows["exact/ds_copy"], problems_->size());
  EXPECT_EQ(rows["initial/ds"], problems_->size());
  EXPECT_EQ(rows.size(), 3u);
  const std::string md = read_text(report / "summary.md");
  EXPECT_NE(md.find("| method | ds | ds_copy |"), std::string::npos) << md;
  EXPECT_NE(md.find("| exact | 100.0 | 100.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| initial | "), std::string::npos) << md;
  EXPECT_NE(md.find(" | – |"), std::string::npos) << md;  // initial has no ds_copy cell

  // An existing -o folder: refused without --overwrite; with it, a report regeval wrote is
  // replaced and an empty folder accepted, but a file regeval did not write is refused (exit 1,
  // named, kept) and the report stays as it was.
  test::write_text(report / "summary.md", "stale");
  const std::string both = a.string() + " " + b.string() + " -q -o ";
  r = regeval(both + report.string(), work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(report.string() + ": exists (use --overwrite to replace it)"), std::string::npos) << r.out;
  EXPECT_EQ(read_text(report / "summary.md"), "stale");
  r = regeval(both + report.string() + " --overwrite", work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_text(report / "summary.md"), md);
  test::write_text(report / "notes.txt", "mine");
  r = regeval(both + report.string() + " --overwrite", work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("regeval: error: " + report.string() + ": --overwrite refuses to replace it: it holds " + (report / "notes.txt").string() +
                       ", which regeval did not write"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(read_text(report / "notes.txt"), "mine");
  EXPECT_EQ(read_text(report / "summary.md"), md);
  const fs::path empty = work / "empty";
  fs::create_directories(empty);
  r = regeval(both + empty.string() + " --overwrite", work.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(read_text(empty / "summary.md"), md);

  // Refusals, nothing written.
  fs::remove_all(report);
  const fs::path c = work / "c";
  write_estimates_csv(method_on(c, "exact", ds()) / "estimates.csv", estimates(false));
  r = regeval(a.string() + " " + c.string() + " -o " + report.string(), work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("is also in"), std::string::npos) << r.out;
  const fs::path other = work / "other" / "ds";
  fs::create_directories(other.parent_path());
  fs::copy(ds(), other, fs::copy_options::recursive);
  test::write_text(other / "dataset.json", read_text(other / "dataset.json") + "\n");  // another sha256
  const fs::path d = work / "d";
  write_estimates_csv(method_on(d, "exact", other) / "estimates.csv", estimates(false));
  r = regeval(a.string() + " " + d.string() + " -o " + report.string(), work.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("with the same folder name 'ds'"), std::string::npos) << r.out;
  EXPECT_EQ(regeval(a.string() + " " + b.string(), work.path()).code, 2);
  EXPECT_EQ(regeval(a.string() + " " + b.string() + " -o " + report.string() + " --dataset " + ds().string(), work.path()).code, 2);
  EXPECT_FALSE(fs::exists(report));
}

TEST_F(RegevalCli, ReportHtmlRendersInHeadlessChromium) {
  if (std::system("command -v chromium > /dev/null 2>&1") != 0) GTEST_SKIP() << "chromium is not installed";
  test::TempDir work("regeval_html");
  const fs::path results = work / "results";
  write_estimates_csv(method(results, "exact") / "estimates.csv", estimates(false));
  const fs::path m = method(results, "initial");
  write_estimates_csv(m / "estimates.csv", estimates(true));
  std::vector<IterationRecord> its;
  for (const Problem& p : *problems_)
    for (int k = 0; k < 10; ++k) its.push_back({p.id, k, 0.2 / (1.0 + k), 0.5 + 0.04 * k});
  write_iterations_csv(m / "iterations.csv", its);
  fs::create_directories(m / "depth");
  const std::vector<float> d = read_measured_depth(*dataset_, 0);
  write_exr(m / "depth" / "000000.exr", dataset_->intrinsics.width, dataset_->intrinsics.height, {"Z"}, d);
  ASSERT_EQ(regeval(results.string(), work.path()).code, 0);
  const fs::path html = results / "report" / "report.html";
  const std::string text = read_text(html);
  for (const char* id : {"plot-success-vs-rre", "plot-success-vs-rte", "plot-ecdf-fontana", "plot-rre-vs-misalignment", "plot-rre-vs-overlap",
                         "plot-rmse-vs-iteration", "depth-error-initial-0"})
    EXPECT_NE(text.find(std::string("<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_EQ(text.find("http://www.w3.org/2000/svg\" id=\"plot-rmse-vs-iteration\"") == std::string::npos, false);
  EXPECT_EQ(text.find("<script"), std::string::npos);
  EXPECT_EQ(text.find("src=\"http"), std::string::npos);  // self-contained
  const fs::path png = work / "shot.png";
  const RunResult r = run_cmd("chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --screenshot=" + png.string() +
                                  " --window-size=1200,2000 file://" + html.string(),
                              work / "chromium.log");
  ASSERT_TRUE(fs::exists(png)) << r.out;
  const ImageData<std::uint8_t> shot = read_image_u8(png);
  ASSERT_EQ(shot.width, 1200);
  double sum = 0, sq = 0;
  std::size_t non_white = 0;
  for (std::size_t i = 0; i < shot.pixels.size(); ++i) {
    const double v = shot.pixels[i];
    sum += v, sq += v * v;
    non_white += v < 200;
  }
  const double n = static_cast<double>(shot.pixels.size());
  const double variance = sq / n - (sum / n) * (sum / n);
  EXPECT_GT(variance, 100.0);
  EXPECT_GT(static_cast<double>(non_white) / n, 0.01);
}

TEST_F(RegevalCli, NumpyScipyCrossCheckAgreesToOnePartInABillion) {
  const std::string py = SYNTHREG_PYTHON;
  if (std::system((py + " -c 'import numpy, scipy, OpenImageIO' > /dev/null 2>&1").c_str()) != 0)
    GTEST_SKIP() << py << " lacks numpy, scipy or OpenImageIO (python3-numpy python3-scipy python3-openimageio)";
  test::TempDir work("regeval_xcheck");
  const fs::path results = work / "results";
  // A method with small, varied errors: the initial guess pulled 90 % of the way back to the truth,
  // plus a trajectory and refined depth.
  std::vector<Estimate> e;
  for (const Problem& p : *problems_) {
    Estimate x;
    x.id = p.id;
    x.runtime_s = 0.5 + 0.001 * static_cast<double>(p.id);
    const Eigen::AngleAxisd aa(Mat3d(p.T_init.topLeftCorner<3, 3>()));
    Mat4d small = Mat4d::Identity();
    small.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.1 * aa.angle(), aa.axis()).toRotationMatrix();
    small.topRightCorner<3, 1>() = 0.1 * p.T_init.topRightCorner<3, 1>();
    x.T_target_source = small * T_gt(p);
    e.push_back(x);
  }
  const fs::path m = method(results, "approx");
  write_estimates_csv(m / "estimates.csv", e);
  write_estimates_csv(method(results, "initial") / "estimates.csv", estimates(true));
  std::vector<StampedPose> poses;
  for (const DatasetView& v : dataset_->views) {
    Mat4d T = v.T_world_camera;
    T(0, 3) += 0.01 * static_cast<double>(v.index % 3);
    T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(0.002 * static_cast<double>(v.index), Vec3d(0, 1, 0)).toRotationMatrix() * T.topLeftCorner<3, 3>();
    poses.push_back({static_cast<double>(v.index), T});
  }
  write_tum(m / "trajectory.txt", poses);
  // fused.ply: every view's measured depth placed by the (perturbed) trajectory.
  PointCloud fused;
  for (const DatasetView& v : dataset_->views) {
    const std::vector<float> d = read_measured_depth(*dataset_, v.index);
    const Mat4d& T = poses[v.index].T_world_camera;
    const PinholeIntrinsics& k = dataset_->intrinsics;
    for (int y = 0; y < k.height; ++y)
      for (int x = 0; x < k.width; ++x)
        if (const double z = d[static_cast<std::size_t>(y * k.width + x)]; z > 0)
          fused.points.push_back((T.topLeftCorner<3, 3>() * (z * k.ray_z1(x, y)) + T.topRightCorner<3, 1>()).cast<float>());
  }
  write_ply(m / "fused.ply", fused);
  fs::create_directories(m / "depth");
  for (std::size_t v = 0; v < 2; ++v) {
    std::vector<float> d = read_measured_depth(*dataset_, v);
    for (std::size_t i = 0; i < d.size(); ++i)
      if (d[i] > 0) d[i] *= 1.0f + 0.01f * static_cast<float>((i * 7919) % 11) / 11.0f;
    write_exr(m / "depth" / ("00000" + std::to_string(v) + ".exr"), dataset_->intrinsics.width, dataset_->intrinsics.height, {"Z"}, d);
  }
  ASSERT_EQ(regeval(results.string(), work.path()).code, 0);
  const RunResult r = run_cmd(py + " " + std::string(SYNTHREG_SOURCE_DIR) + "/tests/eval_crosscheck.py " + results.string() + " " + ds().string(),
                              work / "xcheck.log");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("crosscheck: ok"), std::string::npos) << r.out;
}
