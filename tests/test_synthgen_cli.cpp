// synthgen end to end, as a user runs it: the dataset layout, determinism across thread
// counts, and the exit codes and leftovers of bad invocations.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "synthreg/image_io.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/pose_io.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::RunResult;
using test::read_text;
using test::run_command;

namespace {

const std::string kSynthgen = SYNTHREG_SYNTHGEN;
const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";


RunResult run(const std::string& args, const fs::path& log_dir) { return run_command(kSynthgen + " " + args, log_dir / "log.txt"); }


std::vector<fs::path> files_under(const fs::path& root) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) out.push_back(fs::relative(e.path(), root));
  std::sort(out.begin(), out.end());
  return out;
}

bool only_logs(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename() != "log.txt") return false;
  return true;
}

}  // namespace

TEST(Synthgen, WritesTheDatasetLayoutOfDesignMd) {
  test::TempDir dir("sg_layout");
  const RunResult r = run("--views 3 --width 160 --height 120 --fx 131.25 --fy 131.25 -q -o " + (dir / "ds").string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path ds = dir / "ds";
  for (const char* f : {"dataset.json", "camera_intrinsic.json", "groundtruth.txt", "trajectory.log", "rgb.txt", "depth.txt",
                        "associations.txt", "pairs.csv", "problems.csv"})
    EXPECT_TRUE(fs::is_regular_file(ds / f)) << f;
  for (int i = 0; i < 3; ++i) {
    const std::string n = "00000" + std::to_string(i);
    for (const std::string& f : {"rgb/" + n + ".png", "depth/" + n + ".png", "gt/depth/" + n + ".exr", "gt/range/" + n + ".exr",
                                "gt/normal/" + n + ".exr", "gt/instance/" + n + ".png", "cloud/" + n + ".ply"})
      EXPECT_TRUE(fs::is_regular_file(ds / f)) << f;
  }
  const auto manifest = nlohmann::json::parse(read_text(ds / "dataset.json"));
  EXPECT_EQ(manifest["format_version"], 1);
  EXPECT_EQ(manifest["scene"]["sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(manifest["views"].size(), 3u);
  EXPECT_EQ(manifest["intrinsics"]["width"], 160);
  EXPECT_DOUBLE_EQ(manifest["intrinsics"]["cx"].get<double>(), 79.5);
  // Every ordered pair, with T_gt = inv(T_wj) T_wi.
  std::istringstream pairs(read_text(ds / "pairs.csv"));
  std::string line;
  int rows = 0;
  const auto poses = read_tum(ds / "groundtruth.txt");
  while (std::getline(pairs, line)) {
    if (line.empty() || line[0] == '#' || line.rfind("source", 0) == 0) continue;
    ++rows;
    std::vector<double> v;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 15u);
    const auto s = static_cast<std::size_t>(v[0]), t = static_cast<std::size_t>(v[1]);
    const Mat4d T_gt = rigid_inverse(poses[t].T_world_camera) * poses[s].T_world_camera;
    for (int k = 0; k < 12; ++k) EXPECT_NEAR(v[3 + static_cast<std::size_t>(k)], T_gt(k / 4, k % 4), 1e-12);
    EXPECT_GT(v[2], 0.0);
    EXPECT_LE(v[2], 1.0);
  }
  EXPECT_EQ(rows, 6);
  // Depth PNG is the measurement in millimetres; exact depth agrees for the ideal sensor.
  const auto png = read_image_u16(ds / "depth/000001.png");
  const auto exr = read_image_float(ds / "gt/depth/000001.exr");
  ASSERT_EQ(png.pixels.size(), exr.pixels.size());
  std::size_t valid = 0;
  for (std::size_t i = 0; i < png.pixels.size(); ++i) {
    if (exr.pixels[i] <= 0.f) continue;
    ++valid;
    ASSERT_NEAR(png.pixels[i] / 1000.0, exr.pixels[i], 0.0005 + 1e-6);
  }
  EXPECT_GT(valid, png.pixels.size() / 2);
  EXPECT_EQ(read_ply(ds / "cloud/000001.ply").size(), valid);
}

TEST(Synthgen, SameSeedGivesByteIdenticalDatasetsAtOneAndTwoThreads) {
  test::TempDir dir("sg_det");
  const std::string common = "--views 4 --width 320 --height 240 --sensor gaussian -q ";
  ASSERT_EQ(run(common + "--seed 5 --threads 1 -o " + (dir / "a").string(), dir.path()).code, 0);
  ASSERT_EQ(run(common + "--seed 5 --threads 2 -o " + (dir / "b").string(), dir.path()).code, 0);
  const auto fa = files_under(dir / "a"), fb = files_under(dir / "b");
  ASSERT_EQ(fa, fb);
  ASSERT_GT(fa.size(), 30u);
  for (const fs::path& f : fa) EXPECT_EQ(read_text(dir / "a" / f), read_text(dir / "b" / f)) << f;
  // A different seed changes the noisy depth but not the exact truth.
  ASSERT_EQ(run(common + "--seed 6 -o " + (dir / "c").string(), dir.path()).code, 0);
  EXPECT_NE(read_text(dir / "a/depth/000000.png"), read_text(dir / "c/depth/000000.png"));
  EXPECT_EQ(read_text(dir / "a/gt/depth/000000.exr"), read_text(dir / "c/gt/depth/000000.exr"));
}

TEST(Synthgen, BadUsageExitsTwoWithUsage) {
  test::TempDir dir("sg_usage");
  for (const char* args : {"--no-such-flag", "--views", "--rig spiral", "--views abc", "--sensor-param novalue"}) {
    const RunResult r = run(std::string(args) + " -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << args;
    EXPECT_FALSE(fs::exists(dir / "out")) << args;
  }
  const RunResult help = run("--help", dir.path());
  EXPECT_EQ(help.code, 0);
  for (const char* opt : {"--views", "--rig", "--seed", "--threads", "--quiet", "--overwrite", "--sensor", "--camera",
                          "--allow-missing-textures", "--version"})
    EXPECT_NE(help.out.find(opt), std::string::npos) << opt;
  const RunResult version = run("--version", dir.path());
  EXPECT_EQ(version.code, 0);
  EXPECT_NE(version.out.find("synthgen"), std::string::npos);
  // A dataset without problems (4 ring views overlap too little) is written, and said so with what to change.
  const RunResult empty = run("--views 4 --width 32 --height 24 -o " + (dir / "empty").string(), dir.path());
  EXPECT_EQ(empty.code, 0) << empty.out;
  EXPECT_NE(empty.out.find("problems: 0"), std::string::npos) << empty.out;
  EXPECT_NE(empty.out.find("warning: no registration problems"), std::string::npos) << empty.out;
  EXPECT_NE(empty.out.find("lower --min-overlap"), std::string::npos) << empty.out;
}

// Numbers are decimal and in range (issue 25): each bad one is exit 2 naming the option and
// what it needs, with nothing written; a leading zero is ten, not C's octal eight.
TEST(Synthgen, EveryNumberIsDecimalAndInRange) {
  test::TempDir dir("sg_numbers");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"--seed -1", "--seed: '-1' is not a whole number >= 0"},   {"--seed 0x10", "--seed: '0x10' is not"},
      {"--width -320", "--width: '-320' is not"},                   {"--fx -100", "--fx: must be >= 0"},
      {"--fx nan", "--fx: 'nan' is not a decimal number"},         {"--cy -3", "--cy: must be >= 0"},
      {"--views 0", "--views: Value 0 not in range 1 to 100000"},  {"--min-overlap 1.5", "--min-overlap"},
      {"--rot-range 0,1e", "--rot-range: '1e' is not"},            {"--arc 0", "--arc: must be > 0"},
      {"--threads -2", "--threads: '-2' is not"},                  {"--width 321", "--width 321 alone"},
  };
  for (const auto& [args, needle] : bad) {
    const RunResult r = run(args + " --views 2 -q -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(needle), std::string::npos) << args << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir / "out")) << args;
  }
  // "010" is seed 10, and one side alone keeps the preset's aspect with both focal lengths scaled.
  ASSERT_EQ(run("--seed 010 --width 320 --views 2 -q -o " + (dir / "a").string(), dir.path()).code, 0);
  const auto manifest = nlohmann::json::parse(read_text(dir / "a" / "dataset.json"));
  EXPECT_EQ(manifest["seed"].get<std::uint64_t>(), 10u);
  const auto k = nlohmann::json::parse(read_text(dir / "a" / "camera_intrinsic.json"));
  EXPECT_EQ(k["width"].get<int>(), 320);
  EXPECT_EQ(k["height"].get<int>(), 240);
  EXPECT_DOUBLE_EQ(k["intrinsic_matrix"][0].get<double>(), 262.5);
  EXPECT_DOUBLE_EQ(k["intrinsic_matrix"][4].get<double>(), 262.5);
}

TEST(Synthgen, BadInputExitsOneWithAReasonAndLeavesNothing) {
  test::TempDir dir("sg_bad");
  std::ofstream(dir / "broken.gltf") << "{ this is not json";
  std::ofstream(dir / "empty.obj") << "# no faces\nv 0 0 0\n";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {(dir / "missing.gltf").string(), "missing.gltf"},
      {(dir / "broken.gltf").string(), "broken.gltf"},
      {(dir / "empty.obj").string(), "empty.obj"},
      {"--sensor nope", "nope"},
      {"--sensor gaussian --sensor-param zz=1", "zz"},
      {"--camera nope", "nope"},
  };
  for (const auto& [args, needle] : cases) {
    const RunResult r = run(args + " --views 2 --width 64 --height 48 -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 1) << args << "\n" << r.out;
    EXPECT_NE(r.out.find("synthgen: error:"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(needle), std::string::npos) << r.out;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << "one line: " << r.out;
    EXPECT_FALSE(fs::exists(dir / "out"));
  }
  // Unwritable output: a parent that does not exist, or a parent that is a file.
  std::ofstream(dir / "afile") << "x";
  for (const fs::path& out : {dir / "no/such/parent", dir / "afile" / "ds"}) {
    const RunResult r = run("--views 2 --width 64 --height 48 -o " + out.string(), dir.path());
    EXPECT_EQ(r.code, 1) << r.out;
    EXPECT_NE(r.out.find("synthgen: error:"), std::string::npos);
  }
  // No temporary folders left beside the outputs.
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  (void)only_logs;
}

// A scene that names a file outside its folder is refused (exit 1, the file named, nothing
// written); --allow-outside-references renders it and says so in dataset.json.
TEST(Synthgen, SceneFilesOutsideTheScenesFolderNeedTheFlag) {
  test::TempDir dir("sg_outside");
  fs::create_directories(dir / "scene");
  std::ofstream(dir / "m.mtl") << "newmtl m\nKd 0.5 0.5 0.5\n";
  std::ofstream(dir / "scene" / "quad.obj") << "mtllib ../m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nusemtl m\nf 1 2 3 4\n";
  const std::string common = (dir / "scene" / "quad.obj").string() + " --views 2 --width 32 --height 24 -q ";
  const RunResult refused = run(common + "-o " + (dir / "out").string(), dir.path());
  EXPECT_EQ(refused.code, 1) << refused.out;
  EXPECT_NE(refused.out.find((dir / "scene" / "quad.obj").string()), std::string::npos) << refused.out;
  EXPECT_NE(refused.out.find("m.mtl', which is not inside the scene's folder"), std::string::npos) << refused.out;
  EXPECT_FALSE(fs::exists(dir / "out"));
  ASSERT_EQ(run(common + "--allow-outside-references -o " + (dir / "out").string(), dir.path()).code, 0);
  std::ifstream in(dir / "out" / "dataset.json");
  EXPECT_TRUE(nlohmann::json::parse(in)["scene"]["allow_outside_references"].get<bool>());
}

// An existing output is refused without --overwrite; with it, only an empty folder or a dataset
// synthgen wrote that holds nothing else is replaced. Anything else is refused (exit 1) naming a
// file it would have destroyed, and nothing is written or deleted.
TEST(Synthgen, OverwriteReplacesOnlyAFolderSynthgenWrote) {
  test::TempDir dir("sg_overwrite");
  const std::string tiny = "--width 32 --height 24 -q ";
  const fs::path thesis = dir / "precious", ds = dir / "ds";
  fs::create_directories(thesis);
  std::ofstream(thesis / "thesis.tex") << "years of work";
  RunResult r = run("--views 2 " + tiny + "-o " + thesis.string(), dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(thesis.string() + ": exists (use --overwrite to replace it)"), std::string::npos) << r.out;
  r = run("--views 2 " + tiny + "--overwrite -o " + thesis.string(), dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("synthgen: error: " + thesis.string() + ": --overwrite refuses to replace a folder synthgen did not write (it holds " +
                       (thesis / "thesis.tex").string() + ")"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(read_text(thesis / "thesis.tex"), "years of work");
  EXPECT_EQ(files_under(thesis), std::vector<fs::path>{"thesis.tex"});
  // An empty folder is accepted; a dataset synthgen wrote is replaced as a whole (3 views, then 2:
  // view 2's files are gone).
  fs::create_directories(ds);
  ASSERT_EQ(run("--views 3 " + tiny + "--overwrite -o " + ds.string(), dir.path()).code, 0);
  EXPECT_TRUE(fs::exists(ds / "rgb" / "000002.png"));
  r = run("--views 2 " + tiny + "--overwrite -o " + ds.string(), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_FALSE(fs::exists(ds / "rgb" / "000002.png"));
  EXPECT_EQ(nlohmann::json::parse(read_text(ds / "dataset.json"))["views"].size(), 2u);
  // A note put into the dataset is not synthgen's: refused, named, kept; the dataset unchanged.
  std::ofstream(ds / "gt" / "notes.txt") << "mine";
  const std::vector<fs::path> before = files_under(ds);
  const std::string manifest = read_text(ds / "dataset.json");
  r = run("--views 3 " + tiny + "--overwrite -o " + ds.string(), dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find(ds.string() + ": --overwrite refuses to replace it: it holds " + (ds / "gt" / "notes.txt").string() +
                       ", which synthgen did not write"),
            std::string::npos)
      << r.out;
  EXPECT_EQ(read_text(ds / "gt" / "notes.txt"), "mine");
  EXPECT_EQ(files_under(ds), before);
  EXPECT_EQ(read_text(ds / "dataset.json"), manifest);
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(Synthgen, ProblemsFromAFileAreReusedExactly) {
  test::TempDir dir("sg_problems");
  const std::string common = "--views 8 --width 160 --height 120 -q --protocol fontana --perturbations 3 --min-overlap 0.1 ";
  ASSERT_EQ(run(common + "--seed 1 -o " + (dir / "a").string(), dir.path()).code, 0);
  const std::string a = read_text(dir / "a/problems.csv");
  EXPECT_GT(std::count(a.begin(), a.end(), '\n'), 6);
  // Another seed samples other problems; --problems-from brings the first ones back byte for byte.
  ASSERT_EQ(run(common + "--seed 2 -o " + (dir / "b").string(), dir.path()).code, 0);
  EXPECT_NE(read_text(dir / "b/problems.csv"), a);
  ASSERT_EQ(run(common + "--seed 2 --problems-from " + (dir / "a/problems.csv").string() + " -o " + (dir / "c").string(), dir.path()).code, 0);
  EXPECT_EQ(read_text(dir / "c/problems.csv"), a);
  // A list naming views this dataset does not have is refused, and nothing is written.
  std::ofstream(dir / "bad.csv") << "id,source,target,overlap,t1,t2,t3,t4,t5,t6,t7,t8,t9,t10,t11,t12\n0,0,9,0.5,1,0,0,0,0,1,0,0,0,0,1,0\n";
  const RunResult r = run(common + "--problems-from " + (dir / "bad.csv").string() + " -o " + (dir / "d").string(), dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("bad.csv"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "d"));
}

// --shading pbr end to end: a dataset whose manifest names the BRDF and the lights it used, the
// same bytes at one and two threads, other colours than lambert's; a model it does not know is
// a usage error.
TEST(Synthgen, PbrShadingWritesItsLightsAndIsDeterministic) {
  test::TempDir dir("sg_pbr");
  const std::string common = "--views 4 --width 160 --height 120 -q ";
  ASSERT_EQ(run(common + "--shading pbr --threads 1 -o " + (dir / "a").string(), dir.path()).code, 0);
  ASSERT_EQ(run(common + "--shading pbr --threads 2 -o " + (dir / "b").string(), dir.path()).code, 0);
  ASSERT_EQ(run(common + "-o " + (dir / "lambert").string(), dir.path()).code, 0);
  const auto fa = files_under(dir / "a");
  ASSERT_EQ(fa, files_under(dir / "b"));
  for (const fs::path& f : fa) EXPECT_EQ(read_text(dir / "a" / f), read_text(dir / "b" / f)) << f;
  EXPECT_NE(read_text(dir / "a/rgb/000000.png"), read_text(dir / "lambert/rgb/000000.png"));
  EXPECT_EQ(read_text(dir / "a/gt/depth/000000.exr"), read_text(dir / "lambert/gt/depth/000000.exr"));

  const auto manifest = nlohmann::json::parse(read_text(dir / "a/dataset.json"));
  const auto& shading = manifest.at("shading");
  EXPECT_EQ(shading.at("model"), "pbr");
  const auto& lights = shading.at("pbr").at("lights");
  ASSERT_EQ(lights.size(), 2u);  // room.gltf has no lights: the Lambert key and fill lights
  EXPECT_EQ(lights[0].at("name"), "key");
  EXPECT_NEAR(lights[0].at("intensity").get<double>(), 0.55 * M_PI, 1e-5);  // illuminance pi * key_intensity
  EXPECT_NEAR(shading.at("pbr").at("ambient").get<double>(), 0.35, 1e-6);
  const auto lambert = nlohmann::json::parse(read_text(dir / "lambert/dataset.json"));
  EXPECT_FALSE(lambert.at("shading").contains("pbr"));

  const RunResult bad = run("--shading phong -o " + (dir / "phong").string(), dir.path());
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("--shading"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(dir / "phong"));
}

// Time (docs/sensors.md "Time"): a path rig at --fps writes seconds, the colour instants apart
// from the depth ones; nonsense time options are usage errors naming the option.
TEST(Synthgen, TimedPathWritesColourAndDepthTimestampsApart) {
  test::TempDir dir("sg_time");
  const std::string common = "--rig path --views 3 --arc 30 --width 64 --height 48 --fx 52.5 --fy 52.5 -q ";
  const RunResult r = run(common + "--sensor kinect_v1 --fps 30 --color-time-offset 0.012 --color-time-jitter 0.002 "
                                   "--line-delay 20e-6 --exposure-time 0.004 --blur-samples 3 -j 2 -o " + (dir / "ds").string(),
                          dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  const fs::path ds = dir / "ds";
  const auto manifest = nlohmann::json::parse(read_text(ds / "dataset.json"));
  EXPECT_EQ(manifest["time"]["fps"], 30.0);
  EXPECT_EQ(manifest["time"]["blur_samples"], 3);
  EXPECT_EQ(manifest["rig"]["fps"], 30.0);
  std::string rgb = "# color images\n# timestamp filename\n", depth = "# depth maps\n# timestamp filename\n", assoc;
  const auto poses = read_tum(ds / "groundtruth.txt");
  ASSERT_EQ(poses.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& t = manifest["views"][i]["time"];
    const double t_depth = t["depth_s"].get<double>(), t_color = t["color_s"].get<double>();
    EXPECT_EQ(t_depth, static_cast<double>(i) / 30.0);
    EXPECT_GE(t_color - t_depth, 0.010 - 1e-12);
    EXPECT_LE(t_color - t_depth, 0.014 + 1e-12);
    EXPECT_EQ(poses[i].stamp, t_depth) << "groundtruth.txt holds the depth instants";
    const std::string n = "00000" + std::to_string(i);
    rgb += exact_number(t_color) + " rgb/" + n + ".png\n";
    depth += exact_number(t_depth) + " depth/" + n + ".png\n";
    assoc += exact_number(t_color) + " rgb/" + n + ".png " + exact_number(t_depth) + " depth/" + n + ".png\n";
  }
  EXPECT_NE(manifest["views"][0]["time"]["color_s"], manifest["views"][1]["time"]["color_s"].get<double>() - 1.0 / 30.0)
      << "jittered per view";
  EXPECT_EQ(read_text(ds / "rgb.txt"), rgb);
  EXPECT_EQ(read_text(ds / "depth.txt"), depth);
  EXPECT_EQ(read_text(ds / "associations.txt"), assoc);
  // The same at one thread and at two, byte for byte.
  ASSERT_EQ(run(common + "--sensor kinect_v1 --fps 30 --color-time-offset 0.012 --color-time-jitter 0.002 --line-delay 20e-6 "
                         "--exposure-time 0.004 --blur-samples 3 -j 1 -o " + (dir / "j1").string(), dir.path()).code, 0);
  ASSERT_EQ(files_under(ds), files_under(dir / "j1"));
  for (const fs::path& f : files_under(ds)) EXPECT_EQ(read_text(ds / f), read_text(dir / "j1" / f)) << f;
  // A cmos camera exposes for exactly --exposure-time: photometric and geometric exposure agree.
  ASSERT_EQ(run(common + "--fps 30 --exposure-time 0.004 --blur-samples 2 --color-camera cmos -o " + (dir / "cmos").string(),
                dir.path()).code, 0);
  const auto cmos = nlohmann::json::parse(read_text(dir / "cmos/dataset.json"));
  EXPECT_EQ(cmos["color_camera"]["parameters"]["auto_exposure"], 0.0);
  EXPECT_EQ(cmos["color_camera"]["parameters"]["exposure_s"], 0.004);
  for (const auto& view : cmos["views"]) EXPECT_EQ(view["color_camera"]["exposure_s"], 0.004);
  // --fps alone: timestamps in seconds, colour and depth together; no --fps: the view index.
  ASSERT_EQ(run(common + "--fps 10 -o " + (dir / "fps").string(), dir.path()).code, 0);
  EXPECT_EQ(read_text(dir / "fps/depth.txt"), "# depth maps\n# timestamp filename\n0 depth/000000.png\n0.1 depth/000001.png\n"
                                                "0.2 depth/000002.png\n");
  EXPECT_EQ(read_text(dir / "fps/rgb.txt"), "# color images\n# timestamp filename\n0 rgb/000000.png\n0.1 rgb/000001.png\n"
                                              "0.2 rgb/000002.png\n");
  ASSERT_EQ(run(common + "-o " + (dir / "plain").string(), dir.path()).code, 0);
  EXPECT_EQ(read_text(dir / "plain/rgb.txt"), "# color images\n# timestamp filename\n0 rgb/000000.png\n1 rgb/000001.png\n"
                                                "2 rgb/000002.png\n");
  EXPECT_FALSE(nlohmann::json::parse(read_text(dir / "plain/dataset.json")).contains("time"));
  // The same poses with and without --fps: time does not move the views.
  EXPECT_EQ(read_text(dir / "plain/trajectory.log"), read_text(dir / "fps/trajectory.log"));
}

// A TUM pose file's own timestamps time the views when a colour time option is given.
TEST(Synthgen, TumPoseFileTimesTheColourCamera) {
  test::TempDir dir("sg_time_file");
  const std::string common = "--width 64 --height 48 --fx 52.5 --fy 52.5 -q ";
  ASSERT_EQ(run(common + "--rig path --views 3 --arc 20 -o " + (dir / "src").string(), dir.path()).code, 0);
  // The path's poses restamped 0.05 s apart, from a TUM-like start.
  std::istringstream in(read_text(dir / "src/groundtruth.txt"));
  std::string poses, line;
  const std::vector<std::string> stamps = {"1305031102.175304", "1305031102.225304", "1305031102.275304"};
  for (std::size_t i = 0; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    poses += stamps[i++] + line.substr(line.find(' ')) + "\n";
  }
  test::write_text(dir / "poses.txt", poses);
  const std::string file = "--rig file --poses " + (dir / "poses.txt").string() + " ";
  ASSERT_EQ(run(common + file + "--color-time-offset 0.01 --exposure-time 0.004 --blur-samples 2 -o " + (dir / "ds").string(),
                dir.path()).code, 0);
  const auto poses_out = read_tum(dir / "ds/groundtruth.txt");
  std::istringstream rgb(read_text(dir / "ds/rgb.txt"));
  std::getline(rgb, line), std::getline(rgb, line);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(poses_out[i].stamp, std::stod(stamps[i]));
    ASSERT_TRUE(std::getline(rgb, line));
    EXPECT_EQ(line, exact_number(std::stod(stamps[i]) + 0.01) + " rgb/00000" + std::to_string(i) + ".png");
  }
  // Without a time option a file rig's timestamps stay the view index.
  ASSERT_EQ(run(common + file + "-o " + (dir / "plain").string(), dir.path()).code, 0);
  EXPECT_EQ(read_tum(dir / "plain/groundtruth.txt")[2].stamp, 2.0);
  // A .log has no timestamps.
  test::write_text(dir / "poses.log", read_text(dir / "src/trajectory.log"));
  const RunResult r = run(common + "--rig file --poses " + (dir / "poses.log").string() + " --color-time-offset 0.01 -o " +
                              (dir / "log").string(), dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find(".log has no timestamps"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "log"));
}

TEST(Synthgen, NonsenseTimeOptionsExitTwoNamingTheOption) {
  test::TempDir dir("sg_time_bad");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--rig path --fps 30 --line-delay -1e-5", "--line-delay"},
      {"--rig path --fps 30 --exposure-time -0.01", "--exposure-time"},
      {"--rig path --fps 30 --blur-samples 0", "--blur-samples"},
      {"--rig path --fps 30 --blur-samples 4", "--exposure-time"},
      {"--rig path --fps 30 --color-time-jitter -0.001", "--color-time-jitter"},
      {"--rig path --color-time-offset 0.02", "--fps"},
      {"--fps 30", "--rig path"},
      {"--rig path --fps -30", "--fps"},
      {"--rig path --fps 30 --speed 1", "--speed"},
      {"--rig path --fps 30 --line-delay 0.001", "frame period"},  // 48 rows x 1 ms > 33 ms
      {"--rig path --fps 30 --exposure-time 0.01 --color-camera cmos --color-param auto_exposure=1", "--exposure-time"},
      {"--rig path --fps 30 --exposure-time 0.01 --color-camera cmos --color-param exposure_s=0.02", "exposure_s=0.02"},
  };
  for (const auto& [args, needle] : cases) {
    const RunResult r = run(args + " --views 2 --width 64 --height 48 -o " + (dir / "out").string(), dir.path());
    EXPECT_EQ(r.code, 2) << args << "\n" << r.out;
    EXPECT_NE(r.out.find(needle), std::string::npos) << args << "\n" << r.out;
    EXPECT_FALSE(fs::exists(dir / "out")) << args;
  }
}
