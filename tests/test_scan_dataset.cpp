// Scan datasets (docs/dataset_format.md "Scans") through the one dataset reader,
// synthreg::open_dataset, and scored by regeval (docs/evaluation.md "Points"). A tiny vlp16 dataset
// of the room (3 stations, 1° azimuth step: 5760 beams a scan) is read back and checked against its
// own manifest and groundtruth.txt; malformed manifests fail naming the file and the field; regeval
// scores the exact truth as zero and a known perturbation with its analytic errors, the exact
// points recomputed here straight from the scan PLY as (x, y, z) · range_gt / range.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/results_io.hpp"
#include "synthreg/scan_ply.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::CsvRow;
using test::read_csv;

namespace {

constexpr std::size_t kViews = 3;


double num(const CsvRow& r, const std::string& key) { return std::stod(r.at(key)); }

// The exact points of a scan file by the format's definition, in the sensor frame.
std::vector<Vec3d> exact_points_of(const fs::path& ply) {
  const Scan scan = read_scan_ply(ply);
  std::vector<Vec3d> out;
  for (const ScanPoint& p : scan.points) out.push_back(p.point.cast<double>() * (double(p.range_gt) / double(p.range)));
  return out;
}

class ScanDataset : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("scan_dataset");
    const fs::path ds = dir_->path() / "ds";
    const test::RunResult r = test::run_command(
        std::string(SYNTHREG_SYNTHGEN) + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
            " --sensor vlp16 --sensor-param azimuth_step_deg=1 --views " + std::to_string(kViews) + " --seed 5 -q -o " + ds.string(),
        dir_->path() / "synthgen.log");
    ASSERT_EQ(r.code, 0) << r.out;
    manifest_ = new nlohmann::json(nlohmann::json::parse(test::read_text(ds / "dataset.json")));
  }
  static void TearDownTestSuite() {
    delete manifest_;
    delete dir_;
  }
  [[nodiscard]] static fs::path ds() { return dir_->path() / "ds"; }

  // open_dataset of a copy of the manifest changed by `edit` must throw naming the file and `fragment`.
  template <typename Edit>
  static void expect_manifest_error(const std::string& name, Edit edit, const std::string& fragment) {
    const fs::path dir = dir_->path() / ("bad_" + name);
    fs::create_directories(dir);
    nlohmann::json m = *manifest_;
    edit(m);
    test::write_text(dir / "dataset.json", m.dump(1));
    try {
      (void)open_dataset(dir);
      ADD_FAILURE() << name << ": no error";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find((dir / "dataset.json").string()), std::string::npos) << name << ": " << what;
      EXPECT_NE(what.find(fragment), std::string::npos) << name << ": " << what;
    }
  }

  static test::TempDir* dir_;
  static nlohmann::json* manifest_;
};

test::TempDir* ScanDataset::dir_ = nullptr;
nlohmann::json* ScanDataset::manifest_ = nullptr;

TEST_F(ScanDataset, OpenDatasetReadsViewsPosesAndSensor) {
  const Dataset d = open_dataset(ds());
  EXPECT_TRUE(d.is_scan());
  EXPECT_EQ(d.sensor, "vlp16");
  ASSERT_EQ(d.views.size(), kViews);
  const std::vector<StampedPose> tum = read_tum(ds() / "groundtruth.txt");
  ASSERT_EQ(tum.size(), kViews);
  for (std::size_t i = 0; i < kViews; ++i) {
    const DatasetView& v = d.views[i];
    const nlohmann::json& mv = (*manifest_)["views"][i];
    EXPECT_EQ(v.index, i);
    EXPECT_EQ(v.sensor, "vlp16");
    EXPECT_EQ(v.scan, ds() / mv["scan"].get<std::string>());
    EXPECT_TRUE(fs::is_regular_file(v.scan));
    EXPECT_TRUE(v.rgb.empty() && v.depth.empty() && v.gt_depth.empty() && v.cloud.empty());
    for (int e = 0; e < 16; ++e)  // T_world_sensor, row-major, exactly as written
      EXPECT_EQ(v.T_world_camera(e / 4, e % 4), mv["T_world_sensor"][static_cast<std::size_t>(e)].get<double>()) << i << " " << e;
    EXPECT_LT((v.T_world_camera - tum[i].T_world_camera).cwiseAbs().maxCoeff(), 1e-9) << i;
    // Every return of a synthgen scan has an exact range: one exact point per PLY vertex, on the beam.
    const std::vector<Vec3d> exact = read_exact_scan_points(d, i);
    const Scan scan = read_scan_ply(v.scan);
    ASSERT_EQ(exact.size(), mv["points"].get<std::size_t>());
    ASSERT_EQ(exact.size(), scan.points.size());
    ASSERT_GT(exact.size(), 1000u);
    for (std::size_t k = 0; k < exact.size(); k += 97) {
      EXPECT_NEAR(exact[k].norm(), scan.points[k].range_gt, 1e-5 * scan.points[k].range_gt) << k;
      EXPECT_LT((exact[k].normalized() - scan.points[k].point.cast<double>().normalized()).norm(), 1e-6) << k;
    }
  }
  const Mat4d T = d.T_target_source(0, 1);
  EXPECT_LT((T - d.views[1].T_world_camera.inverse() * d.views[0].T_world_camera).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(read_dataset_problems(d).size() > 0);
}

TEST_F(ScanDataset, ExactPointsSkipReturnsWithoutAnExactRange) {
  const test::TempDir work("scan_dataset_skip");
  fs::copy(ds(), work / "ds", fs::copy_options::recursive);
  const Dataset d = open_dataset(work / "ds");
  Scan scan = read_scan_ply(d.views[0].scan);
  const std::size_t n = scan.points.size();
  ScanPoint no_return = scan.points[0], no_surface = scan.points[0], broken = scan.points[0];
  no_return.range = 0.f;
  no_surface.range_gt = 0.f;
  broken.point.x() = std::numeric_limits<float>::quiet_NaN();
  scan.points.insert(scan.points.begin(), {no_return, no_surface, broken});
  scan.points.push_back(no_surface);
  write_scan_ply(d.views[0].scan, scan);
  const std::vector<Vec3d> exact = read_exact_scan_points(d, 0);
  ASSERT_EQ(exact.size(), n);
  EXPECT_EQ(exact.front(), scan.exact_point(3));
  EXPECT_EQ(exact.back(), scan.exact_point(n + 2));
}

TEST_F(ScanDataset, MalformedManifestNamesFileAndField) {
  using J = nlohmann::json;
  expect_manifest_error("short_pose", [](J& m) { m["views"][1]["T_world_sensor"].erase(15); },
                        "views[1]: field 'T_world_sensor' is not 16 numbers (it has 15)");
  expect_manifest_error("not_array", [](J& m) { m["views"][1]["T_world_sensor"] = "identity"; },
                        "views[1]: field 'T_world_sensor' is not 16 numbers");
  expect_manifest_error("scaled", [](J& m) { m["views"][1]["T_world_sensor"][0] = 2.0; },
                        "views[1]: T_world_sensor is not a rigid transform");
  expect_manifest_error("reflection", [](J& m) {
    for (std::size_t r = 0; r < 3; ++r) m["views"][2]["T_world_sensor"][4 * r] = -m["views"][2]["T_world_sensor"][4 * r].get<double>();
  }, "views[2]: T_world_sensor is not a rigid transform");
  expect_manifest_error("bottom_row", [](J& m) { m["views"][0]["T_world_sensor"][12] = 1.0; },
                        "views[0]: T_world_sensor is not a rigid transform");
  // A NaN becomes null in JSON (nlohmann writes it so); a string is no number either.
  expect_manifest_error("nan", [](J& m) { m["views"][2]["T_world_sensor"][5] = std::numeric_limits<double>::quiet_NaN(); },
                        "views[2]: T_world_sensor[5] is not a finite number");
  expect_manifest_error("nan_text", [](J& m) { m["views"][2]["T_world_sensor"][7] = "nan"; },
                        "views[2]: T_world_sensor[7] is not a finite number");
  expect_manifest_error("camera_pose", [](J& m) {
    m["views"][0]["T_world_camera"] = m["views"][0]["T_world_sensor"];
    m["views"][0].erase("T_world_sensor");
  }, "views[0]: missing field 'T_world_sensor'");
  expect_manifest_error("no_scan", [](J& m) { m["views"][0].erase("scan"); }, "views[0]: missing field 'scan'");
  expect_manifest_error("scan_number", [](J& m) { m["views"][0]["scan"] = 7; }, "views[0]: field 'scan' is not a file name");
  expect_manifest_error("sensor_number", [](J& m) { m["views"][1]["sensor"] = 3; }, "views[1]: field 'sensor' is not a model name");
  expect_manifest_error("index", [](J& m) { m["views"][1]["index"] = 2; }, "views[1]: field 'index' is not 1");
  expect_manifest_error("output", [](J& m) { m["output"] = "lidar"; }, "field 'output' is \"lidar\"");
  expect_manifest_error("version", [](J& m) { m["format_version"] = 3; }, "field 'format_version'");
  // Without "output": "scan" it is read as an image dataset, with the image reader's messages.
  expect_manifest_error("image", [](J& m) { m.erase("output"); }, "missing field 'intrinsics'");
}

// regeval on the scan dataset: "exact" writes T_gt, "perturbed" T_gt · D with D = 1° about the
// source sensor's z axis and 5 cm along its x axis, "fused" the union of the exact scans in the
// world frame as fused.ply.
TEST_F(ScanDataset, RegevalScoresExactTruthZeroAndAKnownPerturbationAnalytically) {
  const test::TempDir work("scan_dataset_regeval");
  const Dataset d = open_dataset(ds());
  const std::vector<Problem> problems = read_dataset_problems(d);
  ASSERT_FALSE(problems.empty());
  const double angle = std::numbers::pi / 180.0;
  Mat4d D = Mat4d::Identity();
  D.topLeftCorner<3, 3>() = Eigen::AngleAxisd(angle, Vec3d::UnitZ()).toRotationMatrix();
  D.topRightCorner<3, 1>() = Vec3d(0.05, 0, 0);
  const fs::path results = work / "results";
  for (const char* name : {"exact", "perturbed", "fused"}) {
    fs::create_directories(results / name);
    test::write_text(results / name / "method.json", nlohmann::json({{"name", name}, {"dataset", ds().string()}}).dump());
  }
  std::vector<Estimate> exact, perturbed;
  for (const Problem& p : problems) {
    Estimate e;
    e.id = p.id;
    e.T_target_source = d.T_target_source(p.source, p.target);
    exact.push_back(e);
    e.T_target_source = e.T_target_source * D;
    perturbed.push_back(e);
  }
  write_estimates_csv(results / "exact" / "estimates.csv", exact);
  write_estimates_csv(results / "perturbed" / "estimates.csv", perturbed);
  PointCloud fused;
  std::size_t exact_total = 0;
  for (const DatasetView& v : d.views)
    for (const Vec3d& p : exact_points_of(v.scan)) {
      fused.points.push_back((v.T_world_camera.topLeftCorner<3, 3>() * p + v.T_world_camera.topRightCorner<3, 1>()).cast<float>());
      ++exact_total;
    }
  write_ply(results / "fused" / "fused.ply", fused);

  const test::RunResult r = test::run_command(std::string(SYNTHREG_REGEVAL) + " " + results.string() + " --recon-voxel 0 --fscore-tau 0.02",
                                              work / "regeval.log");
  ASSERT_EQ(r.code, 0) << r.out;

  // The analytic errors of T_gt · D: R_gtᵀ·R_est = R_z(1°), so RRE = 1°; t_est − t_gt = R_gt·(0.05, 0, 0),
  // so RTE = 0.05 m; b_i − a_i = R_gt·((R_z − I)·p_i + t_D), so the RMSE and MAE over the exact points
  // p_i of the source scan are those of (R_z − I)·p_i + t_D.
  std::map<std::size_t, std::pair<double, double>> rmse_mae;
  for (std::size_t v = 0; v < kViews; ++v) {
    double sum2 = 0, sum = 0;
    const std::vector<Vec3d> points = exact_points_of(d.views[v].scan);
    for (const Vec3d& p : points) {
      const Vec3d e = D.topLeftCorner<3, 3>() * p - p + D.topRightCorner<3, 1>();
      sum2 += e.squaredNorm();
      sum += e.norm();
    }
    rmse_mae[v] = {std::sqrt(sum2 / double(points.size())), sum / double(points.size())};
  }
  std::map<std::string, std::size_t> rows;
  for (const CsvRow& row : read_csv(results / "report" / "per_problem.csv")) {
    const std::string& m = row.at("method");
    ++rows[m];
    const std::size_t source = std::stoul(row.at("source"));
    EXPECT_EQ(row.at("status"), "ok") << m << " " << row.at("id");
    EXPECT_EQ(row.at("sensor"), "vlp16");
    EXPECT_EQ(num(row, "points"), (*manifest_)["views"][source]["points"].get<double>()) << row.at("id");
    if (m == "exact") {
      for (const char* k : {"rre_deg", "rte_m", "rmse_m", "mae_m", "fontana_err"}) EXPECT_NEAR(num(row, k), 0.0, 1e-9) << k << " id " << row.at("id");
      EXPECT_EQ(row.at("success"), "1");
    } else {
      ASSERT_EQ(m, "perturbed");
      EXPECT_NEAR(num(row, "rre_deg"), 1.0, 1e-9) << row.at("id");
      EXPECT_NEAR(num(row, "rte_m"), 0.05, 1e-9) << row.at("id");
      EXPECT_NEAR(num(row, "rmse_m"), rmse_mae[source].first, 1e-9) << row.at("id");
      EXPECT_NEAR(num(row, "mae_m"), rmse_mae[source].second, 1e-9) << row.at("id");
      EXPECT_GT(num(row, "rmse_m"), 0.05);  // the rotation adds to the 5 cm everywhere off the z axis
    }
  }
  EXPECT_EQ(rows["exact"], problems.size());
  EXPECT_EQ(rows["perturbed"], problems.size());

  // Reconstruction: the exact scans themselves are a perfect fused cloud of the exact surface.
  const std::vector<CsvRow> recon = read_csv(results / "report" / "recon.csv");
  ASSERT_EQ(recon.size(), 1u);
  EXPECT_EQ(recon[0].at("method"), "fused");
  EXPECT_EQ(num(recon[0], "points_gt"), static_cast<double>(exact_total));
  EXPECT_EQ(num(recon[0], "precision"), 1.0);
  EXPECT_EQ(num(recon[0], "recall"), 1.0);
  EXPECT_LT(num(recon[0], "accuracy_mean_m"), 1e-5);  // float storage of fused.ply
  EXPECT_LT(num(recon[0], "completeness_mean_m"), 1e-5);
}

}  // namespace
