// Barnwal et al. 2024 end to end (docs/results/seed002.md): a sparse vlp16 scan registered onto a dense
// tls scan of the street scene after Barnwal et al.'s CloudCompare noise filter (k = 6 neighbours,
// relative error 1) and voxel resampling, synthgen → regrun → true pose error. Small: three
// stations per sensor, tls at a 0.5° step, the six vlp16 → tls problems, misplacements ≤ 5° /
// 0.2 m (Barnwal et al. 2024 starts "roughly aligned").
//
// Tolerance from the sensor noise: the vlp16 range σ is 0.03 m per point. Measured (see
// docs/results/seed002.md) icp_p2l and gicp land at 2–50 mm / ≤ 0.35°, i.e. within ≈ 1.5σ, not
// "well below σ": the street's long planar façades and road leave a weakly constrained sliding
// direction, and the vlp16's 2° ring spacing samples them sparsely. Asserted: status ok for all;
// icp_p2l and gicp RTE < 0.1 m (≈ 3σ) and RRE < 0.5°; icp_p2p is printed only (it slides
// 0.2 m along the street on one problem). iterations.csv must show the RMSE falling: the last
// RMSE at most the first, and no rise of more than 5 % between iterations.
//
// The true error is computed here from estimates.csv and the dataset's T_world_sensor poses, and
// then regeval scores the same results: its RRE / RTE per problem must equal ours to 1e-9, none
// re-orthonormalised, its exact RMSE over the vlp16 scan's exact points (beam direction ·
// range_gt) is finite, and report.html has the RMSE-vs-iteration plot from iterations.csv.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "synthreg/problems_io.hpp"
#include "synthreg/registration/cloud_from_view.hpp"
#include "synthreg/results_io.hpp"
#include "test_reg_shapes.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {
namespace {

using namespace test_shapes;

int run(const std::string& cmd) { return test::run_status(cmd); }


#ifdef SYNTHREG_REGRUN
TEST(RegSeed002, SparseVlp16OntoDenseTlsStreet) {
  const test::TempDir dir("regseed002");
  const char* env = std::getenv("SYNTHREG_SYNTHGEN");
  const std::string synthgen = env ? env : SYNTHREG_SYNTHGEN;
  const fs::path ds = dir.path() / "street";
  const std::string log = " >> " + (dir.path() / "log.txt").string() + " 2>&1";
  ASSERT_EQ(run(synthgen + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "street.gltf").string() +
                " --sensor vlp16 --cross-sensor tls --cross-sensor-param step_deg=0.5 --views 3 --rot-range 0 5"
                " --trans-range 0 0.2 --seed 2 -q -o " + ds.string() + log),
            0);
  // vlp16 views are 0..2, tls 3..5: the problems with a vlp16 source.
  std::string ids;
  for (const Problem& p : read_problems_csv(ds / "problems.csv"))
    if (p.source < 3 && p.target >= 3) ids.append(ids.empty() ? "" : ",").append(std::to_string(p.id));  // not "a" + b: GCC 12's false -Wrestrict
  ASSERT_FALSE(ids.empty());
  const fs::path results = dir.path() / "results";
  std::string cmd = std::string(SYNTHREG_REGRUN) + " " + ds.string() + " -m icp_p2p,icp_p2l,gicp -q -o " + results.string() +
                    " --problems " + ids;
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp"})
    for (const char* kv : {"preprocess.noise_k=6", "preprocess.noise_error=1", "preprocess.voxel_size=0.1",
                           "max_correspondence_distance=0.1"})
      cmd += std::string(" --param ") + m + "." + kv;
  ASSERT_EQ(run(cmd + log), 0) << cmd;

  const Dataset d = open_dataset(ds);
  ASSERT_TRUE(d.is_scan());
  std::map<std::pair<std::string, std::uint64_t>, std::pair<double, double>> ours;  // (method, id) → (RRE °, RTE m)
  std::map<std::uint64_t, Problem> problems;
  for (const Problem& p : read_problems_csv(ds / "problems.csv")) problems[p.id] = p;
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp"}) {
    const EstimatesFile est = read_estimates_csv(results / m / "estimates.csv");
    ASSERT_FALSE(est.rows.empty()) << m;
    for (const Estimate& e : est.rows) {
      ASSERT_EQ(e.status, synthreg::EstimateStatus::ok) << m << " problem " << e.id << ": " << e.reason;
      const Problem& p = problems.at(e.id);
      const auto [rre, rte] = pose_error(e.T_target_source, d.T_target_source(p.source, p.target));
      ours[{m, e.id}] = {rre, rte};
      std::printf("[ measured ] %s problem %llu (%zu -> %zu): RRE %.4f deg, RTE %.2f mm\n", m,
                  static_cast<unsigned long long>(e.id), p.source, p.target, rre, 1e3 * rte);
      if (std::string(m) == "icp_p2p") continue;
      EXPECT_LT(rte, 0.1) << m << " problem " << e.id;
      EXPECT_LT(rre, 0.5) << m << " problem " << e.id;
    }
    const IterationsFile it = read_iterations_csv(results / m / "iterations.csv");
    std::map<std::uint64_t, std::vector<double>> rmse;
    for (const IterationRecord& r : it.rows) rmse[r.id].push_back(r.rmse);
    ASSERT_EQ(rmse.size(), est.rows.size()) << m;
    for (const auto& [id, curve] : rmse) {
      ASSERT_FALSE(curve.empty());
      EXPECT_LE(curve.back(), curve.front()) << m << " problem " << id;
      for (std::size_t k = 1; k < curve.size(); ++k)
        EXPECT_LE(curve[k], 1.05 * curve[k - 1] + 1e-4) << m << " problem " << id << " iteration " << k;
    }
  }

#ifdef SYNTHREG_REGEVAL
  // regeval reads the scan dataset and reports the same true pose errors.
  const std::string regeval = std::string(SYNTHREG_REGEVAL) + " " + results.string() + " --dataset " + ds.string() + " -q";
  ASSERT_EQ(run(regeval + log), 0) << regeval;
  std::size_t scored = 0;
  for (const auto& row : test::read_csv(results / "report" / "per_problem.csv")) {
    const std::string& m = row.at("method");
    const std::uint64_t id = std::stoull(row.at("id"));
    const auto it = ours.find({m, id});
    if (it == ours.end()) continue;  // a problem regrun was not asked to run (status missing)
    ++scored;
    EXPECT_EQ(row.at("status"), "ok") << m << " " << id;
    EXPECT_EQ(row.at("repaired"), "0") << m << " " << id;
    EXPECT_NEAR(std::stod(row.at("rre_deg")), it->second.first, 1e-9) << m << " problem " << id;
    EXPECT_NEAR(std::stod(row.at("rte_m")), it->second.second, 1e-9) << m << " problem " << id;
    const double rmse = std::stod(row.at("rmse_m"));
    EXPECT_TRUE(std::isfinite(rmse) && rmse > 0.0) << m << " problem " << id;
    EXPECT_EQ(std::stoul(row.at("points")), d.manifest["views"][problems.at(id).source]["points"].get<std::size_t>());
  }
  EXPECT_EQ(scored, ours.size());
  // The RMSE-vs-iteration plot, with a curve for every method.
  const std::string html = test::read_text(results / "report" / "report.html");
  const std::size_t plot = html.find("id=\"plot-rmse-vs-iteration\"");
  ASSERT_NE(plot, std::string::npos);
  const std::string svg = html.substr(plot, html.find("</svg>", plot) - plot);
  EXPECT_EQ(svg.find("no data"), std::string::npos);
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp"})
    EXPECT_NE(svg.find(std::string(">") + m + " (median over problems)<"), std::string::npos) << m;
#endif
}
#endif

}  // namespace
}  // namespace synthreg::reg
