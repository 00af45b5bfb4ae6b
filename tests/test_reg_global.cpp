// Global registration (issue 6): FPFH against Open3D's and against hand-computed histograms,
// rigid invariance of FPFH, RANSAC and ransac+icp_p2l on an ideal-sensor room pair with a large
// misplacement (against the dataset's ground truth), thread-count independence, determinism, the
// composite's parameter scheme and bad input.
//
// Fixture: synthgen's 12-view ideal-sensor room at 320×240 (exact depth back-projected), views 0 → 1.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <sstream>

#include "../registration/fpfh_bins.hpp"  // private to registration/: tested white-box here
#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/registration/composite.hpp"
#include "synthreg/registration/fpfh.hpp"
#include "synthreg/registration/kdtree.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/ransac.hpp"
#include "synthreg/registration/registration.hpp"
#include "test_reg_shapes.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {
namespace {

using namespace test_shapes;

/// Writes `c` (points and normals) as float PLY and reads it back, so our cloud is exactly what Open3D reads.
Cloud through_ply(const Cloud& c, const fs::path& path) {
  PointCloud ply;
  for (std::size_t i = 0; i < c.size(); ++i) {
    ply.points.push_back(c.points[i].cast<float>());
    ply.normals.push_back(c.normals[i].cast<float>());
  }
  write_ply(path, ply);
  const PointCloud back = read_ply(path);
  Cloud out;
  for (std::size_t i = 0; i < back.points.size(); ++i) {
    out.points.push_back(back.points[i].cast<double>());
    out.normals.push_back(back.normals[i].cast<double>());
  }
  return out;
}

class RegGlobal : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>("regglobal");
    const char* env = std::getenv("SYNTHREG_SYNTHGEN");
    const std::string synthgen = env ? env : SYNTHREG_SYNTHGEN;
    const fs::path out = dir_->path() / "room";
    ASSERT_EQ(test::run_status(synthgen + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
                               " --views 12 --width 320 --height 240 --sensor ideal -q -o " + out.string()),
              0);
    dataset_ = std::make_unique<Dataset>(open_dataset(out));
    have_open3d_ = test::run_status(std::string(SYNTHREG_PYTHON) + " -c 'import open3d' > /dev/null 2>&1") == 0;
  }
  static void TearDownTestSuite() {
    dataset_.reset();
    dir_.reset();
  }
  /// View `v` voxel-downsampled as the ransac preset does, with radius normals (0.1 m, 30).
  static Cloud feature_view(std::size_t v) {
    return prepare_feature_cloud(exact_view_cloud(*dataset_, v), FeatureCloudOptions{});
  }

  static inline std::unique_ptr<test::TempDir> dir_;
  static inline std::unique_ptr<Dataset> dataset_;
  static inline bool have_open3d_ = false;
};

/// Largest |ours − Open3D's| over all bins (raw, and of unit-L2 descriptors), and how many
/// descriptors differ by more than 1e-9 in any bin, for Open3D's FPFH of `ply` at (radius, max_nn).
struct Open3dComparison {
  double worst_raw = 0.0, worst_normalised = 0.0;
  std::size_t rows = 0, nonzero = 0, differing = 0;
};

Open3dComparison compare_with_open3d(const Cloud& cloud, const fs::path& ply, const fs::path& out, double radius, int max_nn) {
  Open3dComparison c;
  const std::string cmd = std::string(SYNTHREG_PYTHON) + " " + SYNTHREG_SOURCE_DIR + "/tests/reg_global_open3d.py " +
                          ply.string() + " " + exact_number(radius) + " " + std::to_string(max_nn) + " " + out.string();
  EXPECT_EQ(test::run_status(cmd), 0) << cmd;
  FpfhOptions options;
  options.radius = radius;
  options.max_nn = max_nn;
  const std::vector<Fpfh> ours = compute_fpfh(cloud, options);
  std::ifstream in(out);
  for (std::string line; std::getline(in, line); ++c.rows) {
    if (c.rows >= ours.size()) break;
    std::istringstream ss(line);
    Fpfh theirs{};
    for (double& v : theirs) ss >> v;
    EXPECT_TRUE(ss) << "row " << c.rows;
    double norm_ours = 0.0, norm_theirs = 0.0, row_worst = 0.0;
    for (std::size_t b = 0; b < theirs.size(); ++b) {
      norm_ours += ours[c.rows][b] * ours[c.rows][b];
      norm_theirs += theirs[b] * theirs[b];
    }
    norm_ours = std::sqrt(norm_ours);
    norm_theirs = std::sqrt(norm_theirs);
    c.nonzero += norm_theirs > 0.0;
    for (std::size_t b = 0; b < theirs.size(); ++b) {
      row_worst = std::max(row_worst, std::abs(ours[c.rows][b] - theirs[b]));
      const double a = norm_ours > 0 ? ours[c.rows][b] / norm_ours : 0.0, t = norm_theirs > 0 ? theirs[b] / norm_theirs : 0.0;
      c.worst_normalised = std::max(c.worst_normalised, std::abs(a - t));
    }
    c.worst_raw = std::max(c.worst_raw, row_worst);
    c.differing += row_worst > 1e-9;
  }
  EXPECT_EQ(c.rows, ours.size());
  return c;
}

// Our FPFH against Open3D's compute_fpfh_feature on a real cloud (room view 0, 5 cm voxels, our
// radius normals written into the PLY so both use the same points and normals).
TEST_F(RegGlobal, FpfhEqualsOpen3dOnARoomView) {
  if (!have_open3d_) GTEST_SKIP() << "no open3d in " << SYNTHREG_PYTHON;
  const fs::path ply = dir_->path() / "fpfh_view.ply";
  const Cloud cloud = through_ply(feature_view(0), ply);
  ASSERT_GT(cloud.size(), 500u);
  // the Comparative Evaluation thesis's hybrid search (0.25 m, 100 nearest): the acceptance, each unit-L2
  // descriptor within 1e-4. Where the 100th and 101st neighbours are equally far (voxel centroids
  // of a pixel grid are nearly a lattice) the two KD-trees may keep different ones, so a few
  // descriptors differ slightly; the test below without truncation shows that is all there is.
  const Open3dComparison hybrid = compare_with_open3d(cloud, ply, dir_->path() / "fpfh_o3d_hybrid.txt", 0.25, 100);
  EXPECT_GT(hybrid.nonzero, hybrid.rows * 9 / 10);
  EXPECT_LT(hybrid.worst_normalised, 1e-4);
  EXPECT_LT(hybrid.differing, hybrid.rows / 50);
  std::printf("[ measured ] FPFH vs Open3D (0.25 m, max_nn 100) on %zu points: max |Δ| %.2e (bins), %.2e (unit-L2); "
              "%zu descriptors differ by > 1e-9\n",
              hybrid.rows, hybrid.worst_raw, hybrid.worst_normalised, hybrid.differing);
  // Radius only (max_nn above any neighbour count): the same neighbour sets, so every bin agrees.
  const KdTree tree(cloud.points);
  std::size_t most = 0;
  std::vector<std::size_t> idx;
  std::vector<double> d2;
  for (const Vec3d& p : cloud.points) {
    tree.radius(p, 0.25 * 0.25, idx, d2);
    most = std::max(most, idx.size());
  }
  ASSERT_LT(most, 400u);
  const Open3dComparison radius = compare_with_open3d(cloud, ply, dir_->path() / "fpfh_o3d_radius.txt", 0.25, 400);
  EXPECT_EQ(radius.differing, 0u);
  EXPECT_LT(radius.worst_raw, 1e-9);
  std::printf("[ measured ] FPFH vs Open3D (0.25 m, no max_nn): max |Δ| %.2e (bins), %zu descriptors differ by > 1e-9\n",
              radius.worst_raw, radius.differing);
}

/// Brute-force nearest descriptor: squared L2 summed bin by bin, ties to the lower index.
std::uint32_t brute_nearest(const Fpfh& q, const std::vector<Fpfh>& rows) {
  double best = std::numeric_limits<double>::infinity();
  std::uint32_t at = 0;
  for (std::size_t j = 0; j < rows.size(); ++j) {
    double d = 0.0;
    for (std::size_t b = 0; b < q.size(); ++b) d += (q[b] - rows[j][b]) * (q[b] - rows[j][b]);
    if (d < best) best = d, at = static_cast<std::uint32_t>(j);
  }
  return at;
}

// match_features (a KD-tree over the 33-D descriptors) against brute force, forward and mutual,
// on two real room views and on a set with planted ties, at 1 and 2 threads. Ties: target rows
// 100·e_k on distinct axes, so a zero source row is equally far (10⁴) from all of them and an
// axis source row equally far (2·10⁴) from all but its own axis; duplicated target rows. The
// lower index must win every tie.
TEST_F(RegGlobal, FeatureMatchingEqualsBruteForce) {
  const std::vector<Fpfh> fs = compute_fpfh(feature_view(0)), ft = compute_fpfh(feature_view(1));
  ASSERT_GT(fs.size(), 500u);
  ASSERT_GT(ft.size(), 500u);
  std::vector<Fpfh> ts(40), tt(30);
  for (std::size_t i = 0; i < ts.size(); ++i) {
    ts[i].fill(0.0);
    if (i % 5 != 0) ts[i][(i * 3) % 33] = 100.0;  // every fifth source row is zero
  }
  for (std::size_t j = 0; j < tt.size(); ++j) {
    tt[j].fill(0.0);
    tt[j][(j * 7) % 33] = 100.0;
    if (j % 4 == 0 && j > 0) tt[j] = tt[j / 2];  // duplicates of lower rows
  }
  {
    // The planted ties do decide: a zero source row goes to target 0, the lowest of many at 10⁴.
    const std::vector<FeatureMatch> m = match_features(ts, tt, false, 1);
    EXPECT_EQ(m[0], FeatureMatch(0, 0));
    EXPECT_EQ(m[5], FeatureMatch(5, 0));
  }
  using Rows = const std::vector<Fpfh>*;
  for (const auto& [source, target] : {std::pair<Rows, Rows>{&fs, &ft}, std::pair<Rows, Rows>{&ts, &tt}}) {
    std::vector<FeatureMatch> forward, mutual;
    for (std::size_t i = 0; i < source->size(); ++i) {
      const std::uint32_t j = brute_nearest((*source)[i], *target);
      forward.emplace_back(static_cast<std::uint32_t>(i), j);
      if (brute_nearest((*target)[j], *source) == i) mutual.emplace_back(static_cast<std::uint32_t>(i), j);
    }
    EXPECT_GT(mutual.size(), 0u);
    EXPECT_LT(mutual.size(), forward.size());
    for (int threads : {1, 2}) {
      EXPECT_EQ(match_features(*source, *target, false, threads), forward) << source->size() << " rows, " << threads << " threads";
      EXPECT_EQ(match_features(*source, *target, true, threads), mutual) << source->size() << " rows, " << threads << " threads";
    }
  }
  EXPECT_TRUE(match_features({}, ft, true).empty());
  EXPECT_TRUE(match_features(fs, {}, false).empty());
}

// Rigid invariance on a cloud without exact ties: a bumpy surface z = 0.15 sin(3x) cos(2y), jittered
// samples, analytic normals (no two normals parallel, no equal distances to the truncation boundary).
TEST_F(RegGlobal, FpfhIsInvariantToARigidTransform) {
  Cloud cloud;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.4, 0.4);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const double x = 0.03 * (i + jitter(rng)), y = 0.03 * (j + jitter(rng));
      cloud.points.emplace_back(x, y, 0.15 * std::sin(3 * x) * std::cos(2 * y));
      cloud.normals.push_back(Vec3d(-0.45 * std::cos(3 * x) * std::cos(2 * y), 0.3 * std::sin(3 * x) * std::sin(2 * y), 1.0).normalized());
    }
  const Mat4d T = pose(73.0, Vec3d(0.3, -1.0, 0.5), Vec3d(4.0, -2.5, 1.5));
  FpfhOptions o;
  o.radius = 0.12;
  o.max_nn = 40;  // truncates most neighbourhoods (about 50 within the radius)
  const std::vector<Fpfh> a = compute_fpfh(cloud, o), b = compute_fpfh(transformed(cloud, T), o);
  ASSERT_EQ(a.size(), b.size());
  double worst = 0.0, largest = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t k = 0; k < a[i].size(); ++k) {
      largest = std::max(largest, a[i][k]);
      worst = std::max(worst, std::abs(a[i][k] - b[i][k]));
    }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(largest, 30.0);  // real histograms, not all zero
  std::printf("[ measured ] FPFH of a surface vs of its transform: max |Δ| %.2e over %zu points\n", worst, a.size());
  // And the room view under an exact rotation (90° about the camera's z: a permutation of
  // coordinates, so every distance and dot product is bit-identical): identical descriptors.
  const Cloud room = feature_view(0);
  Mat4d R = Mat4d::Identity();
  R.topLeftCorner<3, 3>() << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const std::vector<Fpfh> c = compute_fpfh(room), d = compute_fpfh(transformed(room, R));
  EXPECT_EQ(std::memcmp(c.data(), d.data(), c.size() * sizeof(Fpfh)), 0);
}

// Three points, every pair within the radius; features worked out by hand in the Darboux frame
// (u = n_s, v = d × u / |d × u|, w = u × v; θ = atan2(w·n_t, u·n_t), α = v·n_t, φ = u·d/|d|):
//   p0 = 0, n0 = z; p1 = (1, 0, 0), n1 = (0.6, 0, 0.8); p2 = (0, 0, 2), n2 = y.
//   pair 0–1: n1 is closer to the line → frame on p1, d = (−1, 0, 0): v = y, w = (−0.8, 0, 0.6),
//             θ = atan2(0.6, 0.8) = 0.6435 → bin 6, α = 0 → bin 5, φ = −0.6 → bin 2.
//   pair 1–2: frame on p1, d = (−1, 0, 2)/√5: v = y, θ = atan2(0, 0) = 0 → 5, α = 1 → 10, φ = 1/√5 → 7.
//   pair 0–2: d ∥ n0, the frame is undefined → (0, 0, 0) → bins 5, 5, 5.
// Each of a point's two pairs adds 50 to one bin of each sub-histogram.
TEST_F(RegGlobal, SpfhAndFpfhOfAHandComputedConfiguration) {
  Cloud c;
  c.points = {Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0, 0, 2)};
  c.normals = {Vec3d(0, 0, 1), Vec3d(0.6, 0, 0.8), Vec3d(0, 1, 0)};
  const std::array<double, 4> f01 = fpfh_pair_feature(c.points[0], c.normals[0], c.points[1], c.normals[1]);
  EXPECT_NEAR(f01[0], std::atan2(0.6, 0.8), 1e-15);
  EXPECT_NEAR(f01[1], 0.0, 1e-15);
  EXPECT_NEAR(f01[2], -0.6, 1e-15);
  EXPECT_NEAR(f01[3], 1.0, 1e-15);
  FpfhOptions o;
  o.radius = 3.0;
  o.max_nn = 10;
  const std::vector<Fpfh> spfh = compute_spfh(c, o);
  const auto expect_hist = [](const Fpfh& h, const std::map<int, double>& want, const char* what) {
    for (int b = 0; b < kFpfhBins; ++b) {
      const auto it = want.find(b);
      EXPECT_NEAR(h[static_cast<std::size_t>(b)], it == want.end() ? 0.0 : it->second, 1e-12) << what << " bin " << b;
    }
  };
  expect_hist(spfh[0], {{6, 50}, {5, 50}, {11 + 5, 100}, {22 + 2, 50}, {22 + 5, 50}}, "SPFH p0");
  expect_hist(spfh[1], {{6, 50}, {5, 50}, {11 + 5, 50}, {11 + 10, 50}, {22 + 2, 50}, {22 + 7, 50}}, "SPFH p1");
  expect_hist(spfh[2], {{5, 100}, {11 + 5, 50}, {11 + 10, 50}, {22 + 5, 50}, {22 + 7, 50}}, "SPFH p2");
  // FPFH(p0) = SPFH(p0) + 100/125 · (SPFH(p1)/1² + SPFH(p2)/2²): each weighted sub-histogram sums
  // to 100 + 25 = 125 before scaling.
  const std::vector<Fpfh> fpfh = compute_fpfh(c, o);
  expect_hist(fpfh[0], {{5, 110}, {6, 90}, {11 + 5, 150}, {11 + 10, 50}, {22 + 2, 90}, {22 + 5, 60}, {22 + 7, 50}},
              "FPFH p0");
}

// SPFH bins θ without atan2 where the bin is certain (registration/fpfh_bins.hpp): it must be the
// bin of Open3D's formula on libm's atan2 for every input, including directions within 1e-15 of
// a bin edge (where only the formula's own rounding decides: a fast path trusted there would
// disagree now and then), signed zeros (θ = ±π, ±0), and non-finite components.
TEST_F(RegGlobal, ThetaBinWithoutAtan2IsTheFormulasBin) {
  const auto formula = [](double y, double x) { return detail::bin_of(std::atan2(y, x), -M_PI, M_PI); };
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> angle(-M_PI, M_PI), scale(0.01, 2.0), tiny(-3e-15, 3e-15),
      near(-1e-11, 1e-11);
  std::size_t checked = 0;
  const auto check = [&](double y, double x) {
    ASSERT_EQ(detail::theta_bin(y, x), formula(y, x)) << std::hexfloat << "y " << y << " x " << x;
    ++checked;
  };
  for (int i = 0; i < 200000; ++i) {
    const double a = angle(rng), r = scale(rng);
    check(r * std::sin(a), r * std::cos(a));
  }
  for (int k = 0; k <= 11; ++k) {
    const double edge = -M_PI + 2.0 * M_PI * k / 11.0;
    for (int i = 0; i < 20000; ++i) {
      const double a = edge + (i % 2 ? tiny(rng) : near(rng)), r = scale(rng);
      check(r * std::sin(a), r * std::cos(a));
    }
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  for (double y : {0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0, inf, -inf, nan})
    for (double x : {0.0, -0.0, 1e-300, -1e-300, 1.0, -1.0, inf, -inf, nan}) check(y, x);
  EXPECT_GT(checked, 400000u);
}

struct RoomPair {
  Cloud source, target;
  Mat4d T_gt, T_guess;
};

RoomPair room_pair(const Dataset& d) {
  RoomPair p;
  p.source = exact_view_cloud(d, 0);
  p.target = exact_view_cloud(d, 1);
  p.T_gt = d.T_target_source(0, 1);
  // the Comparative Evaluation thesis's thesis protocol at its far end: 45° about a tilted axis, 0.52 m, about the target camera.
  p.T_guess = pose(45.0, Vec3d(0.2, 1.0, -0.3), Vec3d(0.3, -0.3, 0.3)) * p.T_gt;
  return p;
}

TEST_F(RegGlobal, RansacRecoversALargeMisplacementOnTheRoom) {
  const RoomPair p = room_pair(*dataset_);
  const auto [r0, t0] = pose_error(p.T_guess, p.T_gt);
  ASSERT_GT(r0, 44.0);
  const auto t_start = std::chrono::steady_clock::now();
  const RegistrationResult one = make_registration("ransac", {{"threads", "1"}})->align(p.source, p.target, p.T_guess);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  ASSERT_EQ(one.status, synthreg::reg::Status::ok) << one.reason;
  const auto [rre, rte] = pose_error(one.T_target_source, p.T_gt);
  EXPECT_LT(rre, 10.0);
  EXPECT_LT(rte, 0.6);
  EXPECT_LT(rre, 2.0);  // measured 0.3°: RANSAC alone on 5 cm voxels
  EXPECT_LT(rte, 0.05);

  const RegistrationResult two = make_registration("ransac", {{"threads", "2"}})->align(p.source, p.target, p.T_guess);
  ASSERT_EQ(two.status, synthreg::reg::Status::ok) << two.reason;
  EXPECT_EQ(std::memcmp(one.T_target_source.data(), two.T_target_source.data(), sizeof(Mat4d)), 0)
      << "1 and 2 threads differ";
  EXPECT_EQ(one.iterations, two.iterations);
  const RegistrationResult again = make_registration("ransac", {{"threads", "2"}})->align(p.source, p.target, p.T_guess);
  EXPECT_EQ(std::memcmp(two.T_target_source.data(), again.T_target_source.data(), sizeof(Mat4d)), 0) << "not deterministic";
  std::printf("[ measured ] ransac from %.1f deg / %.2f m: %.3f deg / %.1f mm, %d samples, %.2f s (1 thread)\n", r0, t0,
              rre, 1e3 * rte, one.iterations, seconds);

  Cloud source = voxel_downsample(p.source, 0.02), target = voxel_downsample(p.target, 0.02);
  estimate_normals(source);
  estimate_normals(target);
  const auto composite = make_registration("ransac+icp_p2l");
  const RegistrationResult refined = composite->align(source, target, p.T_guess);
  ASSERT_EQ(refined.status, synthreg::reg::Status::ok) << refined.reason;
  const auto [rre2, rte2] = pose_error(refined.T_target_source, p.T_gt);
  EXPECT_LT(rre2, 1.0);
  EXPECT_LT(rte2, 0.01);
  EXPECT_GT(refined.log.size(), one.log.size());
  std::printf("[ measured ] ransac+icp_p2l: %.4f deg / %.2f mm\n", rre2, 1e3 * rte2);
}

TEST_F(RegGlobal, FgrRecoversALargeMisplacementOnTheRoom) {
  const RoomPair p = room_pair(*dataset_);
  const auto t_start = std::chrono::steady_clock::now();
  const RegistrationResult one = make_registration("fgr", {{"threads", "1"}})->align(p.source, p.target, p.T_guess);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  ASSERT_EQ(one.status, synthreg::reg::Status::ok) << one.reason;
  const auto [rre, rte] = pose_error(one.T_target_source, p.T_gt);
  EXPECT_LT(rre, 10.0);
  EXPECT_LT(rte, 0.6);
  const RegistrationResult two = make_registration("fgr", {{"threads", "2"}})->align(p.source, p.target, p.T_guess);
  ASSERT_EQ(two.status, synthreg::reg::Status::ok) << two.reason;
  EXPECT_EQ(std::memcmp(one.T_target_source.data(), two.T_target_source.data(), sizeof(Mat4d)), 0)
      << "1 and 2 threads differ";
  EXPECT_EQ(one.log.size(), 64u);
  std::printf("[ measured ] fgr from 45 deg / 0.49 m: %.3f deg / %.1f mm, %.2f s (1 thread)\n", rre, 1e3 * rte, seconds);
  Cloud source = voxel_downsample(p.source, 0.02), target = voxel_downsample(p.target, 0.02);
  estimate_normals(source);
  estimate_normals(target);
  const RegistrationResult refined = make_registration("fgr+icp_p2l")->align(source, target, p.T_guess);
  ASSERT_EQ(refined.status, synthreg::reg::Status::ok) << refined.reason;
  const auto [rre2, rte2] = pose_error(refined.T_target_source, p.T_gt);
  EXPECT_LT(rre2, 1.0);
  EXPECT_LT(rte2, 0.01);
  std::printf("[ measured ] fgr+icp_p2l: %.4f deg / %.2f mm\n", rre2, 1e3 * rte2);
}

TEST_F(RegGlobal, CompositeParametersAndNeeds) {
  const auto c = make_registration("ransac+icp_p2l", {{"local.max_iterations", "30"}, {"global.seed", "7"}});
  EXPECT_EQ(c->name(), "ransac+icp_p2l");
  EXPECT_TRUE(c->needs().normals);
  const nlohmann::json j = c->parameters();
  EXPECT_EQ(j["global"]["method"], "ransac");
  EXPECT_EQ(j["global"]["parameters"]["seed"], 7);
  EXPECT_EQ(j["global"]["parameters"]["voxel_size"], 0.05);
  EXPECT_EQ(j["local"]["method"], "icp_p2l");
  EXPECT_EQ(j["local"]["parameters"]["max_iterations"], 30);
  EXPECT_EQ(j["local"]["parameters"]["coarse_correspondence_distance"], 0.15);  // the global inlier bound
  EXPECT_THROW((void)make_registration("ransac+icp_p2l", {{"max_iterations", "30"}}), Error);
  EXPECT_THROW((void)make_registration("ransac+icp_p2l", {{"local.no_such_key", "1"}}), Error);
  EXPECT_THROW((void)make_registration("icp_p2p+icp_p2l"), Error);
  EXPECT_THROW((void)make_registration("ransac+ransac"), Error);
  EXPECT_THROW((void)make_registration("ransac", {{"confidence", "1"}}), Error);
  EXPECT_THROW((void)make_registration("ransac", {{"mutual_filter", "2"}}), Error);
  const nlohmann::json r = make_registration("ransac")->parameters();
  for (const char* key : {"voxel_size", "normal_radius", "feature_radius", "feature_max_nn", "max_correspondence_distance",
                          "mutual_filter", "edge_length", "max_iterations", "confidence", "seed"})
    EXPECT_TRUE(r.contains(key)) << key;
  EXPECT_EQ(r["feature_radius"], 0.25);
  EXPECT_EQ(r["max_correspondence_distance"], 0.15);
}

TEST_F(RegGlobal, BadInputFailsWithAReason) {
  const auto ransac = make_registration("ransac");
  const auto composite = make_registration("ransac+icp_p2l");
  const auto fgr = make_registration("fgr");
  const Mat4d guess = translation(Vec3d(0.1, 0, 0));
  Cloud two;
  two.points = {Vec3d(0, 0, 1), Vec3d(0.1, 0, 1)};
  Cloud line;
  for (int i = 0; i < 200; ++i) line.points.emplace_back(0.01 * i, 0.0, 2.0);
  const Cloud room = feature_view(0);
  for (const Cloud* bad : {&two, &line}) {
    for (const auto* m : {ransac.get(), composite.get(), fgr.get()}) {
      RegistrationResult r;
      ASSERT_NO_THROW(r = m->align(*bad, room, guess));
      EXPECT_EQ(r.status, synthreg::reg::Status::failed) << m->name();
      EXPECT_FALSE(r.reason.empty());
      EXPECT_TRUE(r.T_target_source.isApprox(guess));
      ASSERT_NO_THROW(r = m->align(room, *bad, guess));
      EXPECT_EQ(r.status, synthreg::reg::Status::failed) << m->name();
    }
  }
  RegistrationResult r = ransac->align(two, room, guess);
  EXPECT_NE(r.reason.find("points"), std::string::npos) << r.reason;
  r = ransac->align(line, room, guess);
  EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;
  r = composite->align(line, room, guess);
  EXPECT_NE(r.reason.find("global stage (ransac)"), std::string::npos) << r.reason;
  // voxel_size = 0 uses the clouds as given: without normals there are no features.
  Cloud no_normals = room;
  no_normals.normals.clear();
  r = make_registration("ransac", {{"voxel_size", "0"}})->align(no_normals, room, guess);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
  EXPECT_NE(r.reason.find("normals"), std::string::npos) << r.reason;
  EXPECT_THROW((void)compute_fpfh(no_normals), Error);
  // Points farther apart than the feature radius: every descriptor is zero, nothing to match on.
  Cloud sparse;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) sparse.points.emplace_back(1.0 * i, 1.0 * j, 3.0 + 0.5 * ((i * j) % 3));
  r = ransac->align(sparse, sparse, guess);
  EXPECT_EQ(r.status, synthreg::reg::Status::failed);
  EXPECT_FALSE(r.reason.empty());
  const RegistrationResult f = fgr->align(sparse, sparse, guess);
  EXPECT_EQ(f.status, synthreg::reg::Status::failed);
  EXPECT_FALSE(f.reason.empty());
  std::printf("[ measured ] fgr sparse-cloud reason: %s\n", f.reason.c_str());
  std::printf("[ measured ] sparse-cloud reason: %s\n", r.reason.c_str());
}

}  // namespace
}  // namespace synthreg::reg

namespace synthreg::reg {
namespace {

#if defined(SYNTHREG_REGRUN) && defined(SYNTHREG_REGEVAL)
// regrun runs ransac and ransac+icp_p2l (with a stage parameter) on thesis-protocol problems of
// the room with overlap >= 0.5; regeval scores them against the dataset's truth like any method.
TEST_F(RegGlobal, RegrunAndRegevalScoreGlobalAndComposite) {
  const fs::path ds = dir_->path() / "room";
  std::string ids;
  std::set<std::string> chosen;
  int picked = 0;
  for (const test::CsvRow& row : test::read_csv(ds / "problems.csv"))
    if (std::stod(row.at("overlap")) >= 0.5 && picked < 3) {
      ids += (ids.empty() ? "" : ",") + row.at("id");
      chosen.insert(row.at("id"));
      ++picked;
    }
  ASSERT_EQ(picked, 3);
  const fs::path results = dir_->path() / "results";
  const test::RunResult run = test::run_command(
      std::string(SYNTHREG_REGRUN) + " " + ds.string() + " --methods ransac,ransac+icp_p2l --problems " + ids +
          " --param ransac+icp_p2l.local.max_iterations=30 -j 2 -q -o " + results.string(),
      dir_->path() / "regrun.log");
  ASSERT_EQ(run.code, 0) << run.out;
  const nlohmann::json meta = nlohmann::json::parse(test::read_text(results / "ransac+icp_p2l" / "method.json"));
  EXPECT_EQ(meta["parameters"]["local"]["parameters"]["max_iterations"], 30);
  EXPECT_EQ(meta["parameters"]["global"]["method"], "ransac");
  EXPECT_TRUE(meta["needs"]["normals"].get<bool>());
  const test::RunResult eval = test::run_command(std::string(SYNTHREG_REGEVAL) + " " + results.string() + " -q",
                                                 dir_->path() / "regeval.log");
  ASSERT_EQ(eval.code, 0) << eval.out;
  std::map<std::string, int> scored;
  for (const test::CsvRow& row : test::read_csv(results / "report" / "per_problem.csv")) {
    if (!chosen.count(row.at("id"))) continue;  // regeval lists the problems not run as missing
    EXPECT_EQ(row.at("status"), "ok") << row.at("method") << " " << row.at("id") << " " << row.at("reason");
    EXPECT_EQ(row.at("success"), "1") << row.at("method") << " " << row.at("id");
    if (row.at("method") == "ransac+icp_p2l") {
      EXPECT_LT(std::stod(row.at("rre_deg")), 1.0) << row.at("id");
    }
    ++scored[row.at("method")];
    std::printf("[ measured ] %s problem %s (init %.1f deg / %.2f m): %.3f deg / %.1f mm\n", row.at("method").c_str(),
                row.at("id").c_str(), std::stod(row.at("init_rot_deg")), std::stod(row.at("init_trans_m")),
                std::stod(row.at("rre_deg")), 1e3 * std::stod(row.at("rte_m")));
  }
  EXPECT_EQ(scored["ransac"], 3);
  EXPECT_EQ(scored["ransac+icp_p2l"], 3);
  // The composite's iteration log runs on from the global stage into the local one.
  int last_id = -1, last_iteration = -1;
  for (const test::CsvRow& row : test::read_csv(results / "ransac+icp_p2l" / "iterations.csv")) {
    const int id = std::stoi(row.at("id")), it = std::stoi(row.at("iteration"));
    if (id == last_id) {
      EXPECT_GT(it, last_iteration) << "problem " << id;
    }
    last_id = id;
    last_iteration = it;
  }
}

// The acceptance, at a test-sized resolution: every thesis-protocol problem (misplacements
// up to 60° / 0.5 m per axis) of the ideal-sensor room at 160×120 with overlap >= 0.5; RANSAC must
// solve >= 90 % (10° / 0.6 m) and ransac+icp_p2l reach RRE < 1° on >= 90 %. (The same at 320×240
// with 3 perturbations per pair, 72 problems, and for fgr / fgr+icp_p2l: docs/registration.md.)
TEST_F(RegGlobal, AcceptanceOnTheIdealRoom) {
  const char* env = std::getenv("SYNTHREG_SYNTHGEN");
  const std::string synthgen = env ? env : SYNTHREG_SYNTHGEN;
  const fs::path ds = dir_->path() / "room_small", results = dir_->path() / "acceptance";
  ASSERT_EQ(test::run_status(synthgen + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
                             " --views 12 --width 160 --height 120 --sensor ideal --protocol thesis --min-overlap 0.5 -q -o " +
                             ds.string()),
            0);
  const test::RunResult run =
      test::run_command(std::string(SYNTHREG_REGRUN) + " " + ds.string() + " --methods ransac,ransac+icp_p2l -q -o " +
                            results.string(),
                        dir_->path() / "acceptance_regrun.log");
  ASSERT_EQ(run.code, 0) << run.out;
  const test::RunResult eval = test::run_command(std::string(SYNTHREG_REGEVAL) + " " + results.string() + " -q",
                                                 dir_->path() / "acceptance_regeval.log");
  ASSERT_EQ(eval.code, 0) << eval.out;
  std::map<std::string, int> total, solved, fine;
  double worst_init = 0.0;
  for (const test::CsvRow& row : test::read_csv(results / "report" / "per_problem.csv")) {
    const std::string& m = row.at("method");
    ++total[m];
    solved[m] += row.at("success") == "1";
    fine[m] += row.at("status") == "ok" && std::stod(row.at("rre_deg")) < 1.0;
    worst_init = std::max(worst_init, std::stod(row.at("init_rot_deg")));
  }
  ASSERT_GE(total["ransac"], 20);
  EXPECT_EQ(total["ransac"], total["ransac+icp_p2l"]);
  EXPECT_GT(worst_init, 40.0);
  EXPECT_GE(solved["ransac"], 0.9 * total["ransac"]);
  EXPECT_GE(fine["ransac+icp_p2l"], 0.9 * total["ransac+icp_p2l"]);
  std::printf("[ measured ] %d problems (misplacements up to %.1f deg): ransac solves %d, ransac+icp_p2l reaches RRE < 1 deg on %d\n",
              total["ransac"], worst_init, solved["ransac"], fine["ransac+icp_p2l"]);
}
#endif

}  // namespace
}  // namespace synthreg::reg
