// Our icp_p2p, icp_p2l, gicp and color_icp against Open3D's (python3-open3d 0.16, run through
// tests/reg_open3d_crosscheck.py) on the same PLY clouds with the same parameters: converged
// poses must agree within 0.01° and 0.1 mm. Problems: the analytic corner scene, a synthgen view
// pair of the room (different samplings, so the optimum is not the truth and the agreement is not
// implied by both being right), and colored ICP started at the truth on the ideal room and
// tabletop pairs (both implementations leave it for the same pose). With the Open3D peer built,
// regrun's open3d_* methods are checked against the Python run as well. Skipped when
// /usr/bin/python3 lacks open3d.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include <nlohmann/json.hpp>

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"
#include "test_reg_shapes.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {
namespace {

using namespace test_shapes;

int run(const std::string& cmd) { return test::run_status(cmd); }

/// Writes `c` as PLY and reads it back, so our cloud is exactly what Open3D reads (float32).
Cloud through_ply(const Cloud& c, const fs::path& path) {
  PointCloud ply;
  for (std::size_t i = 0; i < c.size(); ++i) {
    ply.points.push_back(c.points[i].cast<float>());
    ply.normals.push_back(c.normals[i].cast<float>());
    const Vec3f col = c.colors[i] * 255.0f;
    ply.colors.push_back({static_cast<std::uint8_t>(std::lround(col.x())), static_cast<std::uint8_t>(std::lround(col.y())),
                          static_cast<std::uint8_t>(std::lround(col.z()))});
  }
  write_ply(path, ply);
  const PointCloud back = read_ply(path);
  Cloud out;
  for (std::size_t i = 0; i < back.points.size(); ++i) {
    out.points.push_back(back.points[i].cast<double>());
    out.normals.push_back(back.normals[i].cast<double>());
    out.colors.emplace_back(back.colors[i][0] / 255.0f, back.colors[i][1] / 255.0f, back.colors[i][2] / 255.0f);
  }
  covariances_from_normals(out, 1e-3);  // what Open3D's GICP does for clouds with normals
  return out;
}

/// synthgen's 12-view ideal-sensor `scene` at w×h (extra synthgen flags `rig`) into `out`; the exit status.
int ideal_scene(const fs::path& out, const std::string& scene, int w, int h, const std::string& rig = "") {
  const char* env = std::getenv("SYNTHREG_SYNTHGEN");
  const std::string synthgen = env ? env : SYNTHREG_SYNTHGEN;
  return run(synthgen + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / (scene + ".gltf")).string() + " --views 12 --width " +
             std::to_string(w) + " --height " + std::to_string(h) + " --sensor ideal " + rig + " -q -o " + out.string());
}

int ideal_room(const fs::path& out, int w, int h) { return ideal_scene(out, "room", w, h); }

Cloud view_cloud(const Dataset& d, std::size_t view, double voxel = 0.02) {
  Cloud s = voxel_downsample(exact_view_cloud(d, view), voxel);
  estimate_normals(s, 20, Vec3d::Zero());
  return s;
}

class RegOpen3d : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>("rego3d");
    have_open3d_ = run(std::string(SYNTHREG_PYTHON) + " -c 'import open3d' > /dev/null 2>&1") == 0;
  }
  static void TearDownTestSuite() { dir_.reset(); }

  /// Open3D's (Python) pose and fitness for `method` from `T_guess` on the PLY clouds `sp`, `tp`.
  static void open3d_python(const std::string& tag, const fs::path& sp, const fs::path& tp, const Mat4d& T_guess,
                            const std::string& method, double max_dist, Mat4d& T_o3d, double& fitness) {
    const fs::path init = dir_->path() / (tag + "_init.txt"), out = dir_->path() / (tag + "_" + method + ".json");
    {
      std::ofstream f(init);
      f.precision(17);
      for (int r = 0; r < 4; ++r) f << T_guess(r, 0) << " " << T_guess(r, 1) << " " << T_guess(r, 2) << " " << T_guess(r, 3) << "\n";
    }
    const std::string cmd = std::string(SYNTHREG_PYTHON) + " " + SYNTHREG_SOURCE_DIR + "/tests/reg_open3d_crosscheck.py " +
                            sp.string() + " " + tp.string() + " " + init.string() + " " + method + " " +
                            std::to_string(max_dist) + " 200 " + out.string() + " --threads 1";
    ASSERT_EQ(run(cmd), 0) << cmd;
    std::ifstream in(out);
    const nlohmann::json j = nlohmann::json::parse(in);
    for (int i = 0; i < 16; ++i) T_o3d(i / 4, i % 4) = j["T"][static_cast<std::size_t>(i)].get<double>();
    fitness = j["fitness"].get<double>();
  }

  /// Our result and Open3D's for `method` from `T_guess`.
  void compare(const std::string& tag, const Cloud& source_in, const Cloud& target_in, const Mat4d& T_guess,
               const std::string& method, double max_dist, Mat4d* ours_out = nullptr, Mat4d* open3d_out = nullptr) {
    const fs::path sp = dir_->path() / (tag + "_source.ply"), tp = dir_->path() / (tag + "_target.ply");
    const Cloud source = through_ply(source_in, sp), target = through_ply(target_in, tp);
    Mat4d T_o3d = Mat4d::Identity();
    double fitness_o3d = 0.0;
    ASSERT_NO_FATAL_FAILURE(open3d_python(tag, sp, tp, T_guess, method, max_dist, T_o3d, fitness_o3d));

    char dist[32];
    std::snprintf(dist, sizeof dist, "%.17g", max_dist);
    const RegistrationResult ours =
        // One distance, as Open3D: our default coarse-to-fine schedule is switched off.
        make_registration(method, {{"max_correspondence_distance", dist}, {"max_iterations", "200"},
                                   {"coarse_correspondence_distance", "0"},
                                   {"translation_tolerance", "1e-10"}, {"rotation_tolerance", "1e-10"}})
            ->align(source, target, T_guess);
    ASSERT_EQ(ours.status, synthreg::reg::Status::ok) << ours.reason;
    if (ours_out) *ours_out = ours.T_target_source;
    if (open3d_out) *open3d_out = T_o3d;
    const auto [dr, dt] = pose_error(ours.T_target_source, T_o3d);
    EXPECT_LT(dr, 0.01) << tag << " " << method;
    EXPECT_LT(dt, 1e-4) << tag << " " << method;
    std::printf("[ measured ] %s %s: ours vs Open3D %.2e deg, %.2e mm; fitness %.4f vs %.4f\n", tag.c_str(),
                method.c_str(), dr, 1e3 * dt, ours.fitness, fitness_o3d);
    if (peer_built()) check_peer(tag, source, target, T_guess, method, dist, T_o3d, fitness_o3d);
  }

  static bool peer_built() {
    const std::vector<std::string> names = registration_names();
    return std::find(names.begin(), names.end(), "open3d_icp_p2l") != names.end();
  }

  /// regrun's open3d_<method> (the C++ library behind our interface) on the same clouds and
  /// parameters as the Python run: the same library, so the same pose up to the OpenMP
  /// reductions' rounding — a check of what the wrapper hands Open3D (clouds, covariances,
  /// colours, distance, criteria) and of its per-iteration log.
  static void check_peer(const std::string& tag, const Cloud& source, const Cloud& target, const Mat4d& T_guess,
                         const std::string& method, const char* dist, const Mat4d& T_o3d, double fitness_o3d) {
    const RegistrationResult peer =
        make_registration("open3d_" + method, {{"max_correspondence_distance", dist}, {"max_iterations", "200"},
                                               {"coarse_correspondence_distance", "0"}, {"relative_fitness", "1e-12"},
                                               {"relative_rmse", "1e-12"}})
            ->align(source, target, T_guess);
    ASSERT_EQ(peer.status, synthreg::reg::Status::ok) << peer.reason;
    const auto [pr, pt] = pose_error(peer.T_target_source, T_o3d);
    // GICP: the backend hands Open3D our covariances I − (1 − ε)·n·nᵀ, the Python run lets Open3D
    // build R·diag(ε, 1, 1)·Rᵀ from the same normals — equal but for rounding, which moves the
    // iterate at which the 1e-12 relative criteria stop (room: 6e-5° / 0.017 mm). Bit-level
    // agreement is asserted for the others.
    const bool gicp = method == "gicp";
    EXPECT_LT(pr, gicp ? 1e-3 : 1e-6) << tag << " open3d_" << method;
    EXPECT_LT(pt, gicp ? 1e-4 : 1e-8) << tag << " open3d_" << method;
    EXPECT_NEAR(peer.fitness, fitness_o3d, gicp ? 1e-3 : 1e-9) << tag << " open3d_" << method;
    // Open3D logs every iteration with 4 decimals, each row the fitness before that iteration's
    // step: a run that stopped on the 1e-12 relative criteria changed it by less than that in its
    // last step, so its last row is the final pose's; a run stopped at the cap need not be.
    ASSERT_GT(peer.iterations, 0) << tag << " open3d_" << method;
    ASSERT_EQ(peer.log.size(), static_cast<std::size_t>(peer.iterations));
    if (peer.converged) {
      EXPECT_NEAR(peer.log.back().fitness, peer.fitness, 1e-4 + 1e-12);
    }
    std::printf("[ measured ] %s open3d_%s (C++) vs Open3D (Python): %.2e deg, %.2e mm, %d iterations\n", tag.c_str(),
                method.c_str(), pr, 1e3 * pt, peer.iterations);
  }

  static inline std::unique_ptr<test::TempDir> dir_;
  static inline bool have_open3d_ = false;
};

TEST_F(RegOpen3d, AnalyticScene) {
  if (!have_open3d_) GTEST_SKIP() << "no open3d in " << SYNTHREG_PYTHON;
  const Mat4d T_gt = pose(25.0, Vec3d(0.3, -1.0, 0.4), Vec3d(0.3, -0.2, 0.5));
  const Cloud target = corner_scene(0.025);
  const Cloud source = transformed(target, T_gt.inverse());
  const Mat4d C = translation(centroid(target.points));
  const Mat4d T_guess = C * pose(4.0, Vec3d(-1, 0.5, 1), Vec3d(0.03, -0.02, 0.03)) * C.inverse() * T_gt;
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp", "color_icp"}) compare("corner", source, target, T_guess, m, 0.2);
}

TEST_F(RegOpen3d, RoomViewPair) {
  if (!have_open3d_) GTEST_SKIP() << "no open3d in " << SYNTHREG_PYTHON;
  const fs::path ds = dir_->path() / "room";
  ASSERT_EQ(ideal_room(ds, 320, 240), 0);
  const Dataset d = open_dataset(ds);
  const Cloud source = view_cloud(d, 0), target = view_cloud(d, 1);
  const Mat4d T_gt = d.views[1].T_world_camera.inverse() * d.views[0].T_world_camera;
  const Mat4d C = translation(centroid(target.points));
  const Mat4d T_guess = C * pose(2.0, Vec3d(1, 2, 3), Vec3d(0.02, 0.0, -0.01)) * C.inverse() * T_gt;
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp", "color_icp"}) compare("room", source, target, T_guess, m, 0.05);
}

// Colored ICP's known limit (docs/registration.md): on the ideal room its photometric term has
// an optimum away from the truth. Started *at* the truth on the inverse 160×120 pair of
// RegRoomConvergence, our color_icp and Open3D's both walk away from it by more than issue 5's
// 0.05°, to the same pose (within the cross-check's 0.01° / 0.1 mm), while point-to-plane
// (σ = 1) stays at the truth: the bias is the method's, not our implementation's.
TEST_F(RegOpen3d, ColoredIcpLeavesTheTruthOnTheRoomAsOpen3dDoes) {
  if (!have_open3d_) GTEST_SKIP() << "no open3d in " << SYNTHREG_PYTHON;
  const fs::path ds = dir_->path() / "room_small";
  ASSERT_EQ(ideal_room(ds, 160, 120), 0);
  const Dataset d = open_dataset(ds);
  const Cloud source = view_cloud(d, 1), target = view_cloud(d, 0);
  const Mat4d T_gt = d.views[0].T_world_camera.inverse() * d.views[1].T_world_camera;
  Mat4d ours = Mat4d::Identity(), open3d = Mat4d::Identity();
  ASSERT_NO_FATAL_FAILURE(compare("room_truth", source, target, T_gt, "color_icp", 0.02, &ours, &open3d));
  const auto [rre_ours, rte_ours] = pose_error(ours, T_gt);
  const auto [rre_o3d, rte_o3d] = pose_error(open3d, T_gt);
  EXPECT_GT(rre_ours, 0.05);
  EXPECT_GT(rre_o3d, 0.05);
  Mat4d p2l = Mat4d::Identity();
  ASSERT_NO_FATAL_FAILURE(compare("room_truth", source, target, T_gt, "icp_p2l", 0.02, &p2l));
  const auto [rre_p2l, rte_p2l] = pose_error(p2l, T_gt);
  EXPECT_LT(rre_p2l, 0.05);
  EXPECT_LT(rte_p2l, 1e-3);
  std::printf("[ measured ] from the truth: color_icp ours %.4f deg / %.3f mm, Open3D %.4f deg / %.3f mm; "
              "icp_p2l %.4f deg / %.3f mm\n",
              rre_ours, 1e3 * rte_ours, rre_o3d, 1e3 * rte_o3d, rre_p2l, 1e3 * rte_p2l);
}

// The same on the tabletop fixture of RegRoomConvergence (ring radius 0.9 m, 0.6 m high, 5 mm
// voxels), forward and inverse: started at the truth, our colored ICP and Open3D's end at the
// same pose (the cross-check's 0.01° / 0.1 mm), more than issue 5's 0.05° or 1 mm from the
// truth — measured 0.061° / 0.85 mm and 0.117° / 1.43 mm — while point-to-plane stays within
// issue 5's 0.05° / 1 mm (measured ≤ 0.017° / 0.25 mm).
TEST_F(RegOpen3d, ColoredIcpLeavesTheTruthOnTheTabletopAsOpen3dDoes) {
  if (!have_open3d_) GTEST_SKIP() << "no open3d in " << SYNTHREG_PYTHON;
  const fs::path ds = dir_->path() / "tabletop_small";
  ASSERT_EQ(ideal_scene(ds, "tabletop", 160, 120, "--rig-radius 0.9 --rig-height 0.6"), 0);
  const Dataset d = open_dataset(ds);
  for (const auto& [from, to] : {std::pair<std::size_t, std::size_t>{0, 1}, {1, 0}}) {
    const std::string tag = "tabletop_" + std::to_string(from);
    const Cloud source = view_cloud(d, from, 0.005), target = view_cloud(d, to, 0.005);
    const Mat4d T_gt = d.views[to].T_world_camera.inverse() * d.views[from].T_world_camera;
    Mat4d ours = Mat4d::Identity(), open3d = Mat4d::Identity(), p2l = Mat4d::Identity();
    ASSERT_NO_FATAL_FAILURE(compare(tag, source, target, T_gt, "color_icp", 0.005, &ours, &open3d));
    ASSERT_NO_FATAL_FAILURE(compare(tag, source, target, T_gt, "icp_p2l", 0.005, &p2l));
    const auto [rre_ours, rte_ours] = pose_error(ours, T_gt);
    const auto [rre_o3d, rte_o3d] = pose_error(open3d, T_gt);
    const auto [rre_p2l, rte_p2l] = pose_error(p2l, T_gt);
    EXPECT_TRUE(rre_ours > 0.05 || rte_ours > 1e-3) << tag << ": " << rre_ours << " deg, " << 1e3 * rte_ours << " mm";
    EXPECT_TRUE(rre_o3d > 0.05 || rte_o3d > 1e-3) << tag << ": " << rre_o3d << " deg, " << 1e3 * rte_o3d << " mm";
    EXPECT_LT(rre_p2l, 0.05) << tag;
    EXPECT_LT(rte_p2l, 1e-3) << tag;
    std::printf("[ measured ] tabletop %zu -> %zu from the truth: color_icp ours %.4f deg / %.3f mm, Open3D %.4f deg / "
                "%.3f mm; icp_p2l %.4f deg / %.3f mm\n",
                from, to, rre_ours, 1e3 * rte_ours, rre_o3d, 1e3 * rte_o3d, rre_p2l, 1e3 * rte_p2l);
  }
}

// The peer methods' bad input: a per-problem "failed" with the reason, never a crash; bad
// parameters are errors naming the method (as ours).
TEST_F(RegOpen3d, PeerBadInputIsAFailedStatus) {
  if (!peer_built()) GTEST_SKIP() << "SynthReg was built without Open3D";
  const Cloud target = corner_scene(0.025);
  Cloud tiny;
  for (int i = 0; i < 4; ++i) tiny.points.emplace_back(0.1 * i, 0.0, 0.0);
  const Mat4d I = Mat4d::Identity();
  for (const char* m : {"open3d_icp_p2p", "open3d_icp_p2l", "open3d_gicp", "open3d_color_icp", "open3d_ransac", "open3d_fgr"}) {
    const auto reg = make_registration(m);
    const RegistrationResult r = reg->align(tiny, target, I);
    EXPECT_EQ(r.status, synthreg::reg::Status::failed) << m;
    EXPECT_FALSE(r.reason.empty()) << m;
    EXPECT_EQ(r.T_target_source, I) << m;
  }
  Cloud bare = target;  // no covariances: GICP must say so
  bare.covariances.clear();
  const RegistrationResult g = make_registration("open3d_gicp")->align(bare, bare, I);
  EXPECT_EQ(g.status, synthreg::reg::Status::failed);
  EXPECT_NE(g.reason.find("covariances"), std::string::npos) << g.reason;
  EXPECT_THROW((void)make_registration("open3d_icp_p2l", {{"translation_tolerance", "1e-6"}}), Error);
  EXPECT_THROW((void)make_registration("open3d_icp_p2p", {{"kernel", "huber"}}), Error);
  EXPECT_THROW((void)make_registration("open3d_color_icp", {{"lambda_geometric", "2"}}), Error);
}

}  // namespace
}  // namespace synthreg::reg
