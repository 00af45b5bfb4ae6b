// File formats and small utilities: poses, PLY, RNG, colour, intrinsics presets, and which
// output folders --overwrite may replace.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "synthreg/camera.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/rng.hpp"
#include "test_support.hpp"

using namespace synthreg;

namespace {
Mat4d some_pose(double a) {
  return make_pose(Eigen::AngleAxisd(a, Vec3d(1, 2, 3).normalized()).toRotationMatrix(), Vec3d(a, -2 * a, 0.5));
}
void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }
}  // namespace

TEST(PoseIo, TumAndLogRoundTripExactly) {
  test::TempDir dir("poseio");
  std::vector<StampedPose> poses;
  std::vector<Mat4d> mats;
  for (int i = 0; i < 5; ++i) {
    poses.push_back({double(i), some_pose(0.3 * i + 0.1)});
    mats.push_back(some_pose(0.7 * i - 1.0));
  }
  write_tum(dir / "gt.txt", poses);
  write_log(dir / "t.log", mats);
  const auto tum = read_tum(dir / "gt.txt");
  const auto log = read_log(dir / "t.log");
  ASSERT_EQ(tum.size(), 5u);
  ASSERT_EQ(log.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT((tum[static_cast<std::size_t>(i)].T_world_camera - poses[static_cast<std::size_t>(i)].T_world_camera).norm(), 1e-14);
    EXPECT_EQ(log[static_cast<std::size_t>(i)], mats[static_cast<std::size_t>(i)]);  // shortest round-trip formatting is exact
  }
}

TEST(PoseIo, BadFilesNameTheLine) {
  test::TempDir dir("posebad");
  write(dir / "a.txt", "# c\n0 1 2 3 0 0 0 1\n1 2 3\n");
  try {
    (void)read_tum(dir / "a.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("line 3"), std::string::npos) << e.what();
  }
  write(dir / "b.txt", "0 1 2 3 0 0 0 0\n");  // zero quaternion
  EXPECT_THROW((void)read_tum(dir / "b.txt"), Error);
  write(dir / "c.txt", "0 nan 2 3 0 0 0 1\n");
  EXPECT_THROW((void)read_tum(dir / "c.txt"), Error);
  write(dir / "d.log", "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n");  // 4 lines, not 5
  EXPECT_THROW((void)read_log(dir / "d.log"), Error);
  write(dir / "e.log", "0 0 1\n2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");  // not a rotation
  EXPECT_THROW((void)read_log(dir / "e.log"), Error);
  EXPECT_THROW((void)read_tum(dir / "missing.txt"), Error);
}

TEST(Geometry, QuaternionAndAngleAgreeWithEigen) {
  for (double a : {1e-9, 1e-4, 0.3, 1.5, 3.0, 3.14159}) {
    const Mat4d T = some_pose(a);
    const auto q = rotation_to_quaternion_xyzw(T);
    EXPECT_GE(q[3], 0.0);
    EXPECT_LT((quaternion_xyzw_to_rotation(q[0], q[1], q[2], q[3]) - T.topLeftCorner<3, 3>()).norm(), 1e-12);
    EXPECT_NEAR(rotation_angle(T.topLeftCorner<3, 3>()), a, 1e-12 + 1e-9 * a);
  }
  const Mat4d T = some_pose(0.4);
  EXPECT_LT((rigid_inverse(T) * T - Mat4d::Identity()).norm(), 1e-14);
  // look_at: optical axis (z) toward the target, x right when y is up in the world.
  const Mat4d L = look_at(Vec3d(0, 0, -3), Vec3d(0, 0, 0), Vec3d(0, 1, 0));
  EXPECT_LT((L.block<3, 1>(0, 2) - Vec3d(0, 0, 1)).norm(), 1e-15);
  EXPECT_LT((L.block<3, 1>(0, 1) - Vec3d(0, -1, 0)).norm(), 1e-15);  // image y is down
  EXPECT_NEAR((L.topLeftCorner<3, 3>().determinant()), 1.0, 1e-15);
}

TEST(Ply, BinaryRoundTripAndAsciiRead) {
  test::TempDir dir("ply");
  PointCloud c;
  for (int i = 0; i < 100; ++i) {
    c.points.emplace_back(0.01f * static_cast<float>(i), -0.5f * static_cast<float>(i), 3.f);
    c.normals.emplace_back(0.f, 0.f, -1.f);
    c.colors.push_back({static_cast<std::uint8_t>(i), 7, 200});
  }
  write_ply(dir / "c.ply", c);
  const PointCloud r = read_ply(dir / "c.ply");
  ASSERT_EQ(r.size(), 100u);
  EXPECT_EQ(r.points, c.points);
  EXPECT_EQ(r.normals, c.normals);
  EXPECT_EQ(r.colors, c.colors);
  write(dir / "a.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nend_header\n1 2 3\n4 5 6\n");
  const PointCloud a = read_ply(dir / "a.ply");
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a.points[1], Vec3f(4, 5, 6));
  write(dir / "t.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nend_header\nabc");
  EXPECT_THROW((void)read_ply(dir / "t.ply"), Error);
  write(dir / "n.ply", "not a ply");
  EXPECT_THROW((void)read_ply(dir / "n.ply"), Error);
}

TEST(Rng, KeyedDrawsAreReproducibleAndIndependent) {
  const KeyedRng a(42, 3, RngStream::kDepthNoise), b(42, 3, RngStream::kDepthNoise);
  const KeyedRng other_view(42, 4, RngStream::kDepthNoise), other_stream(42, 3, RngStream::kDropout);
  EXPECT_EQ(a.uniform(12345), b.uniform(12345));
  EXPECT_NE(a.uniform(12345), other_view.uniform(12345));
  EXPECT_NE(a.uniform(12345), other_stream.uniform(12345));
  // Moments of 200k normals: mean 0 ± 5σ/√n, variance 1 ± 5·√(2/n).
  const int n = 200000;
  double s = 0, s2 = 0, u = 0;
  for (int i = 0; i < n; ++i) {
    const double x = a.normal(static_cast<std::uint64_t>(i));
    s += x;
    s2 += x * x;
    u += a.uniform(static_cast<std::uint64_t>(i), 1);
  }
  EXPECT_NEAR(s / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 5.0 * std::sqrt(2.0 / n));
  EXPECT_NEAR(u / n, 0.5, 5.0 * std::sqrt(1.0 / 12.0 / n));
}

TEST(Rng, PhiloxMatchesTheRandom123KnownAnswer) {
  // Known-answer test from Random123's kat_vectors: philox4x32_10, counter and key all ones (0xffffffff).
  const auto out = philox4x32({0xffffffffu, 0xffffffffu, 0xffffffffu, 0xffffffffu}, {0xffffffffu, 0xffffffffu});
  EXPECT_EQ(out[0], 0x408f276du);
  EXPECT_EQ(out[1], 0x41c83b0eu);
  EXPECT_EQ(out[2], 0xa20bc7c6u);
  EXPECT_EQ(out[3], 0x6d5451fdu);
  const auto zero = philox4x32({0, 0, 0, 0}, {0, 0});
  EXPECT_EQ(zero[0], 0x6627e8d5u);
  EXPECT_EQ(zero[1], 0xe169c58du);
  EXPECT_EQ(zero[2], 0xbc57ac4cu);
  EXPECT_EQ(zero[3], 0x9b00dbd8u);
}

TEST(Color, SrgbRoundTripsEveryByte) {
  for (int i = 0; i < 256; ++i) EXPECT_EQ(linear_to_srgb8(srgb8_to_linear(static_cast<std::uint8_t>(i))), i);
  EXPECT_NEAR(srgb_to_linear(0.5f), 0.21404f, 1e-5f);  // IEC 61966-2-1
  EXPECT_EQ(linear_to_srgb8(NAN), 0);
  EXPECT_EQ(linear_to_srgb8(2.f), 255);
}

TEST(Camera, PresetsAndValidation) {
  const PinholeIntrinsics k = camera_preset("kinect_v1");
  EXPECT_EQ(k.width, 640);
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_EQ(camera_preset("kinect_v2").width, 512);
  EXPECT_EQ(camera_preset("realsense_d435").width, 1280);
  EXPECT_THROW((void)camera_preset("nope"), Error);
  // Pixel centre convention: the ray of (cx, cy) is the optical axis; projection inverts ray_z1.
  const Vec3d p = k.ray_z1(100, 200) * 2.5;
  EXPECT_LT((k.project(p) - Vec2d(100, 200)).norm(), 1e-12);
}

// check_output_folder: nothing there, or an empty folder, or a folder the tool wrote holding only
// its names may be replaced; anything else is refused naming an entry, and nothing is touched.
TEST(OutputFolder, ReplacesOnlyAnEmptyFolderOrOneTheToolWrote) {
  namespace fs = std::filesystem;
  test::TempDir dir("output_folder");
  const auto put = [](const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    test::write_text(file, text);
  };
  const auto refusal = [](const fs::path& folder, OutputFolder kind, bool overwrite) -> std::string {
    try {
      check_output_folder(folder, kind, overwrite);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  // Nothing there: any kind, with or without --overwrite. Something there: --overwrite needed,
  // even for an empty folder.
  for (const OutputFolder kind : {OutputFolder::dataset, OutputFolder::method, OutputFolder::journal, OutputFolder::report})
    for (const bool overwrite : {false, true}) EXPECT_EQ(refusal(dir / "none", kind, overwrite), "");
  fs::create_directories(dir / "empty");
  EXPECT_EQ(refusal(dir / "empty", OutputFolder::dataset, false), (dir / "empty").string() + ": exists (use --overwrite to replace it)");
  EXPECT_EQ(refusal(dir / "empty", OutputFolder::dataset, true), "");

  // A user's folder: the first file by name is named, with the folder as given (a trailing slash too).
  const fs::path thesis = dir / "precious";
  put(thesis / "thesis.tex", "x");
  put(thesis / "zz.txt", "x");
  fs::create_directories(thesis / "chapters");
  EXPECT_EQ(refusal(thesis, OutputFolder::dataset, true),
            thesis.string() + ": --overwrite refuses to replace a folder synthgen did not write (it holds " + thesis.string() + "/thesis.tex)");
  EXPECT_EQ(refusal(thesis.string() + "/", OutputFolder::report, true),
            thesis.string() + "/: --overwrite refuses to replace a folder regeval did not write (it holds " + thesis.string() + "/thesis.tex)");
  fs::create_directories(dir / "only_folders" / "sub");
  EXPECT_NE(refusal(dir / "only_folders", OutputFolder::method, true).find("(it holds " + (dir / "only_folders" / "sub").string() + "/)"),
            std::string::npos);
  // A file or a symbolic link where the folder would go.
  put(dir / "a_file", "x");
  EXPECT_NE(refusal(dir / "a_file", OutputFolder::dataset, true).find("refuses to replace a file"), std::string::npos);

  // A dataset synthgen wrote (image views, a 7-digit index) is replaced; so is a shard folder.
  const fs::path ds = dir / "ds";
  put(ds / "dataset.json", R"({"format": "synthreg-dataset", "tool": "synthgen", "views": []})");
  for (const char* f : {"pairs.csv", "problems.csv", "camera_intrinsic.json", "rgb/000000.png", "gt/depth/000000.exr", "cloud/1000000.ply"})
    put(ds / f, "x");
  fs::create_directories(ds / "gt" / "normal");
  EXPECT_EQ(refusal(ds, OutputFolder::dataset, true), "");
  fs::create_directory_symlink(ds, dir / "link");
  EXPECT_NE(refusal(dir / "link", OutputFolder::dataset, true).find("refuses to replace a symbolic link"), std::string::npos);
  const fs::path shard = dir / "shard";
  put(shard / "shard.json", R"({"format": "synthreg-shard"})");
  for (const char* f : {"problems_from.csv", "scan/000001.ply", "exact/000001.f32"}) put(shard / f, "x");
  EXPECT_EQ(refusal(shard, OutputFolder::dataset, true), "");
  // ... but not with anything else in it: the first foreign entry by name is named (a folder
  // without descending into it), and how many more there are. Nothing is removed.
  put(ds / "notes.txt", "mine");
  put(ds / "rgb" / "00001.png", "x");  // five digits: not a name synthgen gives
  put(ds / "mine" / "deep" / "file", "x");
  EXPECT_EQ(refusal(ds, OutputFolder::dataset, true), ds.string() + ": --overwrite refuses to replace it: it holds " + ds.string() +
                                                          "/mine/, which synthgen did not write (and 2 more such entries)");
  fs::remove_all(ds / "mine");
  fs::remove(ds / "rgb" / "00001.png");
  EXPECT_EQ(refusal(ds, OutputFolder::dataset, true),
            ds.string() + ": --overwrite refuses to replace it: it holds " + ds.string() + "/notes.txt, which synthgen did not write");
  EXPECT_EQ(test::read_text(ds / "notes.txt"), "mine");
  fs::remove(ds / "notes.txt");
  fs::create_symlink(ds / "pairs.csv", ds / "rgb" / "000001.png");  // a synthgen name, but a link
  EXPECT_NE(refusal(ds, OutputFolder::dataset, true).find(ds.string() + "/rgb/000001.png, which"), std::string::npos);
  fs::remove(ds / "rgb" / "000001.png");
  // Another kind's folder is not this tool's; a manifest of another tool or broken JSON marks nothing.
  EXPECT_NE(refusal(ds, OutputFolder::report, true).find("a folder regeval did not write (it holds " + ds.string() + "/camera_intrinsic.json)"),
            std::string::npos);
  put(ds / "dataset.json", R"({"format": "synthreg-dataset", "tool": "someone-else"})");
  EXPECT_NE(refusal(ds, OutputFolder::dataset, true).find("a folder synthgen did not write"), std::string::npos);
  put(ds / "dataset.json", R"({"format": "synthreg-dataset", "tool": "synthgen")");
  EXPECT_NE(refusal(ds, OutputFolder::dataset, true).find("a folder synthgen did not write"), std::string::npos);

  // regrun's method folder and journal (with a killed write's temporary record), regeval's report.
  const fs::path method = dir / "results" / "icp_p2l";
  put(method / "method.json", R"({"name": "icp_p2l", "tool": "regrun"})");
  for (const char* f : {"estimates.csv", "iterations.csv", "trajectory.txt", "fused.ply", "depth/000003.png"}) put(method / f, "x");
  EXPECT_EQ(refusal(method, OutputFolder::method, true), "");
  put(method / "depth" / "000003.exr", "x");
  EXPECT_NE(refusal(method, OutputFolder::method, true).find(method.string() + "/depth/000003.exr, which regrun did not write"), std::string::npos);
  const fs::path journal = dir / "results" / ".partial" / "icp_p2l";
  put(journal / "run.json", R"({"format": "regrun-journal", "format_version": 1})");
  for (const char* f : {"000000.json", ".000001.json.tmp-4242", ".run.json.tmp-7"}) put(journal / f, "x");
  EXPECT_EQ(refusal(journal, OutputFolder::journal, true), "");
  EXPECT_NE(refusal(journal, OutputFolder::method, true).find("a folder regrun did not write"), std::string::npos);
  const fs::path report = dir / "results" / "report";
  put(report / "summary.json", R"({"format": "regeval-summary", "format_version": 1})");
  for (const char* f : {"per_problem.csv", "summary.csv", "summary.md", "report.html", "trajectory.csv", "recon.csv", "depth.csv"})
    put(report / f, "x");
  EXPECT_EQ(refusal(report, OutputFolder::report, true), "");
  put(report / "summary.json", R"({"format": "something-else"})");
  EXPECT_NE(refusal(report, OutputFolder::report, true).find("a folder regeval did not write"), std::string::npos);

  // The names themselves: files and the folders they lie in, by kind.
  EXPECT_TRUE(output_folder_name(OutputFolder::dataset, "gt", true));
  EXPECT_TRUE(output_folder_name(OutputFolder::dataset, "gt/instance", true));
  EXPECT_TRUE(output_folder_name(OutputFolder::dataset, "gt/instance/000042.png", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::dataset, "gt/instance/000042.png", true));
  EXPECT_FALSE(output_folder_name(OutputFolder::dataset, "gt", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::dataset, "gt/instance/000042.exr", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::dataset, "rgb/00004a.png", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::method, "dataset.json", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::journal, ".000001.json.tmp-", false));
  EXPECT_FALSE(output_folder_name(OutputFolder::report, "summary.json.bak", false));
}
