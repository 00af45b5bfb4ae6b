// Generation and registration across many machines (docs/cluster.md): shards of a synthgen run
// merged by `synthgen merge` give, file for file and byte for byte, the dataset of the same run
// on one machine (N = 1, 3, 7; the noisy tof sensor exercises the per-view noise keys; a
// --problems-from list travels with the shards; a cross-source scan dataset too); merge refuses
// incomplete, duplicate and mixed sets and writes nothing; `--shard auto` reads Slurm and
// Kubernetes, and the recorded command line leaves the shard options out; `regrun --shard` +
// `regeval merge` give the unsharded run's result files (runtime_s aside), hence its scores.
//
// Cheap on purpose (the CI budget): datasets are rendered in process through the library calls
// synthgen makes (generate_dataset, merge_shards), and the tools run only where their command
// line is the point (the recorded command, exit codes, regrun and regeval).
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <functional>
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>

#include "synthreg/error.hpp"
#include "synthreg/eval/results_merge.hpp"
#include "synthreg/generator/generate.hpp"
#include "synthreg/generator/shard.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/shard.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::read_text;
using test::RunResult;

namespace {

const std::string kSynthgen = SYNTHREG_SYNTHGEN;
const std::string kRegrun = SYNTHREG_REGRUN;
const std::string kRegeval = SYNTHREG_REGEVAL;

// Concatenation by append (GCC 12 warns falsely, -Wrestrict, on `"literal" + std::string`).
std::string cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (const std::string_view p : parts) out.append(p);
  return out;
}

// A test runner inside Slurm or Kubernetes must not leak its own shard into these runs.
RunResult run(const std::string& env, const std::string& tool, const std::string& args, const fs::path& dir) {
  return test::run_command(cat({"env -u SLURM_ARRAY_TASK_ID -u SLURM_ARRAY_TASK_MIN -u SLURM_ARRAY_TASK_COUNT -u SLURM_ARRAY_TASK_STEP "
                                "-u JOB_COMPLETION_INDEX -u SYNTHREG_SHARD_COUNT ",
                                env, " ", tool, " ", args}),
                           dir / "log.txt");
}

// What `synthgen --views V --width W --height H --sensor S` passes to generate_dataset (W = 0:
// the preset's size, as for scans).
GenerateOptions options(int views, int width, int height, const std::string& sensor) {
  GenerateOptions opt;
  opt.rig.views = views;
  PinholeIntrinsics k = camera_preset("kinect_v1");
  opt.camera = "kinect_v1";
  if (width > 0) {
    k.fx *= static_cast<double>(width) / k.width;
    k.fy *= static_cast<double>(height) / k.height;
    k.width = width;
    k.height = height;
    k.cx = 0.5 * (width - 1);
    k.cy = 0.5 * (height - 1);
    opt.camera = "kinect_v1+custom";
  }
  opt.intrinsics = k;
  opt.sensor = sensor;
  opt.problems.apply_protocol_defaults();
  opt.threads = 2;
  opt.command_line = {"synthgen", "--views", std::to_string(views), "-o", "<elided>"};
  return opt;
}

// The room, 8 views at 160x120 with the tof sensor (flying pixels, phase noise): every view's
// noise differs, so a view rendered under another key or after another view would show.
GenerateOptions room_tof() {
  GenerateOptions opt = options(8, 160, 120, "tof");
  opt.seed = 5;
  opt.problems.rot_hi_deg = 5;
  opt.problems.t_hi = 0.05;
  return opt;
}

void generate(GenerateOptions opt, const fs::path& out) {
  opt.output = out;
  (void)generate_dataset(opt);
}

// The N shards of `opt` into dir/<tag>I; their folders in reverse order (merge takes any order).
std::vector<fs::path> make_shards(const GenerateOptions& opt, std::size_t n, const fs::path& dir, const std::string& tag = "shard") {
  std::vector<fs::path> shards;
  for (std::size_t i = n; i-- > 0;) {
    GenerateOptions s = opt;
    s.shard_index = static_cast<int>(i);
    s.shard_count = static_cast<int>(n);
    shards.push_back(dir / cat({tag, std::to_string(i)}));
    generate(s, shards.back());
    EXPECT_TRUE(fs::exists(shards.back() / kShardManifestFile));
    EXPECT_FALSE(fs::exists(shards.back() / "dataset.json")) << "a shard is not a dataset";
  }
  return shards;
}

GenerateSummary merge(const std::vector<fs::path>& shards, const fs::path& out) {
  MergeOptions m;
  m.output = out;
  m.threads = 1;
  return merge_shards(shards, m);
}

// A copy of a shard folder: with its files, or its shard.json alone (enough for the refusals that
// come before any view file is read).
fs::path copy_shard(const fs::path& from, const fs::path& to, bool files = true) {
  if (files) {
    fs::copy(from, to, fs::copy_options::recursive);
  } else {
    fs::create_directories(to);
    fs::copy_file(from / kShardManifestFile, to / kShardManifestFile);
  }
  return to;
}

// Edits a shard.json as a forger would: the fingerprint is recomputed (it guards against
// accidents and mixed runs, not against a hostile file).
void edit_shard_json(const fs::path& dir, const std::function<void(nlohmann::json&)>& edit) {
  nlohmann::json j = nlohmann::json::parse(read_text(dir / kShardManifestFile));
  edit(j);
  ShardManifest m;
  m.manifest = j["manifest"];
  m.problem_spec = j["problem_spec"];
  m.problems_from_sha256 = j["problems_from_sha256"].get<std::string>();
  m.dataset_views = j["dataset_views"].get<std::size_t>();
  j["fingerprint"] = m.fingerprint();
  test::write_text(dir / kShardManifestFile, j.dump(2));
}

// Expects `call` to throw synthreg::Error holding `fragment`, and `out` not to exist afterwards.
void expect_refused(const std::function<void()>& call, const std::string& fragment, const fs::path& out) {
  try {
    call();
    ADD_FAILURE() << fragment << ": no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(out)) << fragment;
}


// The same file list and the same bytes in every file.
void expect_identical_trees(const fs::path& expected, const fs::path& actual) {
  const std::vector<std::string> a = test::files_under(expected), b = test::files_under(actual);
  ASSERT_EQ(a, b) << expected << " vs " << actual;
  for (const std::string& f : a) EXPECT_TRUE(read_text(expected / f) == read_text(actual / f)) << f << " differs";
}

// N = 1, 3, 7 against one one-machine run (one test: the whole run is rendered once).
TEST(ShardedSynthgen, MergeIsByteIdenticalToOneMachine) {
  test::TempDir dir("shard_synthgen");
  const GenerateOptions opt = room_tof();
  generate(opt, dir / "whole");
  for (const std::size_t n : {std::size_t{1}, std::size_t{3}, std::size_t{7}}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const fs::path sub = dir / cat({"n", std::to_string(n)});
    fs::create_directories(sub);
    const GenerateSummary s = merge(make_shards(opt, n, sub), sub / "merged");
    EXPECT_EQ(s.views, 8);
    EXPECT_GT(s.problems, 0u);
    expect_identical_trees(dir / "whole", sub / "merged");
  }
}

// Scans: the merge reads each shard's exact points (exact/NNNNNN.f32, raw float32) for the
// overlap pass and the fontana centroids; cross-source, so the sensor assignment is exercised too.
TEST(ShardMerge, ScanDatasetsMergeByteIdentical) {
  test::TempDir dir("shard_scans");
  GenerateOptions opt = options(2, 0, 0, "vlp16");
  opt.cross_sensor = "hdl64";
  opt.problems.protocol = "fontana";
  opt.problems.apply_protocol_defaults();
  opt.problems.min_overlap = 0.0;
  generate(opt, dir / "whole");
  const std::vector<fs::path> shards = make_shards(opt, 3, dir.path());
  EXPECT_TRUE(fs::exists(dir / "shard0" / "exact" / "000000.f32"));
  EXPECT_GT(merge(shards, dir / "merged").problems, 0u);
  expect_identical_trees(dir / "whole", dir / "merged");

  // Hostile shard.json (shard0 holds views 0 and 3): a point count whose byte count wraps
  // (points + 2^62: 12 x that is the file's size mod 2^64) and an exact-points file of another view.
  const fs::path out = dir / "bad";
  const fs::path wrapped = copy_shard(dir / "shard0", dir / "wrapped");
  edit_shard_json(wrapped, [](nlohmann::json& j) { j["views"][0]["points"] = j["views"][0]["points"].get<std::uint64_t>() + (std::uint64_t{1} << 62); });
  expect_refused([&] { (void)merge({wrapped, dir / "shard1", dir / "shard2"}, out); }, "exact/000000.f32: ", out);
  const fs::path renamed = copy_shard(dir / "shard0", dir / "renamed", false);
  edit_shard_json(renamed, [](nlohmann::json& j) { j["scan"]["views"][0]["exact_points"] = "exact/000003.f32"; });
  expect_refused([&] { (void)merge({renamed, dir / "shard1", dir / "shard2"}, out); },
                 cat({(renamed / kShardManifestFile).string(), ": scan.views[0]: view 0: exact_points \"exact/000003.f32\" is not view 0's file"}), out);
}

TEST(ShardMerge, ProblemsFromTravelWithTheShards) {
  test::TempDir dir("shard_problems_from");
  GenerateOptions opt = options(4, 80, 60, "gaussian");
  generate(opt, dir / "source");
  const fs::path list = dir / "problems.csv";
  fs::copy_file(dir / "source" / "problems.csv", list);
  opt.seed = 2;
  opt.problems.from = list;
  generate(opt, dir / "whole");
  const std::vector<fs::path> shards = make_shards(opt, 2, dir.path());
  fs::remove(list);  // merge reads the copy each shard carries, not the original file
  EXPECT_TRUE(fs::exists(dir / "shard1" / kShardProblemsFile));
  (void)merge(shards, dir / "merged");
  expect_identical_trees(dir / "whole", dir / "merged");

  // A carried list that is not the one shard.json recorded: refused, whichever shard carries it.
  for (const char* which : {"shard0", "shard1"}) {
    const fs::path tampered = copy_shard(dir / which, dir / cat({"tampered_", which}));
    std::string csv = read_text(tampered / kShardProblemsFile);
    csv.back() = csv.back() == '0' ? '1' : '0';
    test::write_text(tampered / kShardProblemsFile, csv);
    std::vector<fs::path> set = {dir / "shard0", dir / "shard1"};
    set[std::string(which) == "shard0" ? 0 : 1] = tampered;
    expect_refused([&] { (void)merge(set, dir / "bad"); },
                   cat({(tampered / kShardProblemsFile).string(), ": its sha256 is not the problems_from_sha256"}), dir / "bad");
  }
}

TEST(ShardMerge, RefusesIncompleteDuplicateAndMixedSets) {
  test::TempDir dir("shard_refusals");
  const GenerateOptions opt = options(5, 40, 30, "tof");
  std::vector<fs::path> s = make_shards(opt, 3, dir.path(), "s");
  std::reverse(s.begin(), s.end());
  GenerateOptions seeded = opt;
  seeded.seed = 1;
  const fs::path other_seed = make_shards(seeded, 3, dir.path(), "seed1_")[1];
  const fs::path other_split = make_shards(opt, 2, dir.path(), "split2_")[0];
  const fs::path not_shard = dir / "plain";
  fs::create_directories(not_shard);
  const fs::path edited = dir / "edited";
  fs::copy(s[1], edited, fs::copy_options::recursive);
  std::string text = read_text(edited / kShardManifestFile);
  text.replace(text.find("\"seed\": 0"), 9, "\"seed\": 9");
  test::write_text(edited / kShardManifestFile, text);

  const fs::path out = dir / "merged";
  struct Case {
    std::vector<fs::path> dirs;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {{s[0], s[2]}, "incomplete set: missing shard(s) 1 of 3"},
      {{s[0], s[1], s[1], s[2]}, cat({s[1].string(), ": shard 1/3 is given twice (also ", s[1].string()})},
      {{s[0], other_seed, s[2]}, cat({other_seed.string(), ": made with other settings than ", s[0].string(), " (differs in: seed)"})},
      {{s[0], other_split, s[2]}, cat({other_split.string(), ": shard 1 of 2, but ", s[0].string(), " is a shard of 3"})},
      {{s[0], s[1], s[2], not_shard}, cat({not_shard.string(), ": not a synthgen shard folder"})},
      {{s[0], edited, s[2]}, "fingerprint does not match"},
  };
  for (const Case& c : cases) {
    try {
      (void)merge(c.dirs, out);
      ADD_FAILURE() << c.fragment << ": merged";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.fragment), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(out)) << c.fragment;
  }

  // Hostile shard.json files (s[0] holds views 0 and 3, s[1] 1 and 4, s[2] 2): refused with the
  // file and the key named, before anything is written. `one` edits a copy of s[0]; `all` edits
  // copies of every shard alike (fingerprinted settings).
  int copies = 0;
  const auto one = [&](const std::function<void(nlohmann::json&)>& edit, bool files = false) {
    const fs::path d = copy_shard(s[0], dir / cat({"hostile", std::to_string(copies++)}), files);
    edit_shard_json(d, edit);
    return d;
  };
  const auto all = [&](const std::function<void(nlohmann::json&)>& edit) {
    std::vector<fs::path> set;
    for (const fs::path& shard : s) {
      set.push_back(copy_shard(shard, dir / cat({"hostile", std::to_string(copies++)}), false));
      edit_shard_json(set.back(), edit);
    }
    return set;
  };
  const auto json_of = [](const fs::path& d) { return (d / kShardManifestFile).string(); };
  const auto refused = [&](const std::vector<fs::path>& dirs, const std::string& fragment) {
    expect_refused([&] { (void)merge(dirs, out); }, fragment, out);
  };
  // 1. A view's file must be the writer's name for it: not another view's, not pairs.csv.
  fs::path h = one([](nlohmann::json& j) { j["views"][1]["rgb"] = "rgb/000000.png"; });
  refused({h, s[1], s[2]}, cat({json_of(h), ": views[1]: view 3: rgb \"rgb/000000.png\" is not view 3's file \"rgb/000003.png\""}));
  h = one([](nlohmann::json& j) { j["views"][0]["cloud"] = "pairs.csv"; });
  refused({h, s[1], s[2]}, cat({json_of(h), ": views[0]: view 0: cloud \"pairs.csv\" is not view 0's file"}));
  // 4. A huge shard count: the refusal names the counts and a few missing shards, at once.
  h = one([](nlohmann::json& j) { j["shards"] = 1000000000; });
  refused({h}, "missing shard(s) 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20 (and 999999979 more) of "
               "1000000000 (1000000000 shards expected, 1 given)");
  // 5. A view count that is not the shards' entries (nothing is sized by it).
  std::vector<fs::path> set = all([](nlohmann::json& j) { j["dataset_views"] = std::uint64_t{1000000000000}; });
  refused(set, cat({json_of(set[0]), ": dataset_views is 1000000000000, but the 3 shards hold 5 view entries"}));
  // 8. Malformed entries and settings: synthreg::Error naming the shard.json, never a bare JSON error.
  h = one([](nlohmann::json& j) { j["views"][0]["index"] = "x"; });
  refused({h, s[1], s[2]}, cat({json_of(h), ": views[0]: index is \"x\", not a non-negative integer"}));
  h = one([](nlohmann::json& j) { j["views"][1].erase("T_world_camera"); });
  refused({h, s[1], s[2]}, cat({json_of(h), ": views[1]: view 3: [json.exception.out_of_range.403] key 'T_world_camera' not found"}));
  h = one([](nlohmann::json& j) { j["views"][1]["T_world_camera"] = {1, 2, 3}; });
  refused({h, s[1], s[2]}, cat({json_of(h), ": views[1]: view 3: T_world_camera needs 16 numbers"}));
  set = all([](nlohmann::json& j) { j["problem_spec"]["perturbations"] = -5; });
  refused(set, cat({json_of(set[0]), ": problems: --perturbations must be between 0 and 100000"}));
  set = all([](nlohmann::json& j) { j["manifest"].erase("seed"); });
  refused(set, cat({json_of(set[0]), ": "}));
  set = all([](nlohmann::json& j) { j["problem_spec"].erase("protocol"); });
  refused(set, cat({json_of(set[0]), ": "}));
  // 7. An EXR whose header declares another size (here 100000 x 100000: 40 GB of floats) is
  // refused from its header, before a pixel buffer is allocated.
  h = one([](nlohmann::json&) {}, true);
  std::string exr = read_text(h / "gt" / "depth" / "000000.exr");
  const std::string attr("dataWindow\0box2i\0", 17);
  const std::size_t at = exr.find(attr);
  ASSERT_NE(at, std::string::npos);
  const std::int32_t window[4] = {0, 0, 99999, 99999};  // xMin yMin xMax yMax, little-endian as on the test machines
  std::memcpy(&exr[at + attr.size() + 4], window, sizeof(window));
  test::write_text(h / "gt" / "depth" / "000000.exr", exr);
  refused({h, s[1], s[2]}, cat({(h / "gt" / "depth" / "000000.exr").string(), ": 100000x100000x1 declared, expected 40x30x1"}));
  // A shard index below 0 is no shard.
  GenerateOptions negative = opt;
  negative.shard_index = -1;
  negative.shard_count = 3;
  negative.output = dir / "negative";
  expect_refused([&] { (void)generate_dataset(negative); }, "is not a shard", dir / "negative");
  // 9. The output is a shard (a trailing slash, a symlink) or holds one: refused even with
  // --overwrite, and the shards are untouched.
  fs::create_directory_symlink(s[0], dir / "link");
  for (const fs::path& target : {fs::path(s[0].string() + "/"), dir / "link", dir.path()}) {
    MergeOptions m;
    m.output = target;
    m.overwrite = true;
    try {
      (void)merge_shards({s[0], s[1], s[2]}, m);
      ADD_FAILURE() << target << ": merged";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("the output folder is, or holds, the shard"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(fs::exists(s[0] / kShardManifestFile)) << target;
  }
  fs::remove(dir / "link");

  // SIGTERM during the merge (here: already pending at its first safe point, once the temporary
  // folder exists): synthreg::Interrupted, no dataset, no temporary folder.
  request_interrupt(SIGTERM);
  EXPECT_THROW((void)merge({s[0], s[1], s[2]}, out), Interrupted);
  request_interrupt(0);
  EXPECT_FALSE(fs::exists(out));
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".merged.tmp"), std::string::npos) << "temporary folder left: " << e.path();

  // The tool: exit 1 and the reason on stderr; the complete set merges; an existing output needs --overwrite.
  RunResult r = run("", kSynthgen, cat({"merge ", s[0].string(), " ", s[2].string(), " -o ", out.string()}), dir.path());
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("synthgen: error: merge: incomplete set: missing shard(s) 1 of 3"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out));
  (void)merge({s[2], s[0], s[1]}, out);
  EXPECT_THROW((void)merge({s[2], s[0], s[1]}, out), Error);
  // --overwrite replaces the dataset a merge wrote, and a shard re-rendered over its folder (a
  // failed task's re-run); a file synthgen did not write in either is refused, named and kept.
  MergeOptions again;
  again.output = out;
  again.overwrite = true;
  (void)merge_shards({s[2], s[0], s[1]}, again);
  test::write_text(out / "notes.txt", "mine");
  const std::string manifest = read_text(out / "dataset.json");
  try {
    (void)merge_shards({s[2], s[0], s[1]}, again);
    ADD_FAILURE() << "merged over a foreign file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(cat({(out / "notes.txt").string(), ", which synthgen did not write"})), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_text(out / "notes.txt"), "mine");
  EXPECT_EQ(read_text(out / "dataset.json"), manifest);
  GenerateOptions rerun = opt;  // s[1] is shard 1 of 3 (make_shards lists them in reverse)
  rerun.shard_index = 1;
  rerun.shard_count = 3;
  rerun.overwrite = true;
  const std::string shard_json = read_text(s[1] / kShardManifestFile);
  generate(rerun, s[1]);
  EXPECT_EQ(read_text(s[1] / kShardManifestFile), shard_json);
  test::write_text(s[1] / "notes.txt", "mine");
  EXPECT_THROW(generate(rerun, s[1]), Error);
  EXPECT_EQ(read_text(s[1] / "notes.txt"), "mine");
}

TEST(ShardOption, ParsesExplicitAndEnvironment) {
  using Env = std::map<std::string, std::string>;
  const auto from = [](Env env) {
    return [env](const std::string& name) -> std::optional<std::string> {
      const auto it = env.find(name);
      return it == env.end() ? std::nullopt : std::optional<std::string>(it->second);
    };
  };
  const auto expect_shard = [](const Shard& s, std::size_t i, std::size_t n) {
    EXPECT_EQ(s.index, i);
    EXPECT_EQ(s.count, n);
  };
  expect_shard(parse_shard("2/7", 0, from({})), 2, 7);
  expect_shard(parse_shard("0/1", 1, from({})), 0, 1);
  // Slurm: --array=3-6 gives ids 3..6, MIN 3, COUNT 4.
  expect_shard(parse_shard("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "5"}, {"SLURM_ARRAY_TASK_MIN", "3"}, {"SLURM_ARRAY_TASK_COUNT", "4"}})), 2, 4);
  expect_shard(parse_shard("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "0"}, {"SLURM_ARRAY_TASK_COUNT", "2"}, {"SLURM_ARRAY_TASK_STEP", "1"}})), 0, 2);
  // Kubernetes Indexed Job: the index from the Job controller, the count from the manifest.
  expect_shard(parse_shard("auto", 3, from({{"JOB_COMPLETION_INDEX", "1"}})), 1, 3);
  expect_shard(parse_shard("auto", 0, from({{"JOB_COMPLETION_INDEX", "4"}, {"SYNTHREG_SHARD_COUNT", "5"}})), 4, 5);
  const auto expect_error = [](const std::string& text, std::size_t count, const EnvLookup& env, const std::string& fragment) {
    try {
      (void)parse_shard(text, count, env);
      ADD_FAILURE() << text << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("3/3", 0, from({}), "not below the shard count");
  expect_error("1/0", 0, from({}), "at least 1");
  expect_error("x/3", 0, from({}), "not a non-negative integer");
  expect_error("2", 0, from({}), "expected I/N");
  expect_error("1/3", 4, from({}), "disagree");
  expect_error("auto", 0, from({}), "neither SLURM_ARRAY_TASK_ID");
  expect_error("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "1"}}), "SLURM_ARRAY_TASK_COUNT is not");
  expect_error("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "2"}}), "not below");
  expect_error("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_MIN", "3"}, {"SLURM_ARRAY_TASK_COUNT", "2"}}), "below SLURM_ARRAY_TASK_MIN");
  expect_error("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "4"}, {"SLURM_ARRAY_TASK_STEP", "2"}}), "contiguous");
  expect_error("auto", 0, from({{"JOB_COMPLETION_INDEX", "1"}}), "--shard-count N");
  expect_error("auto", 0, from({{"JOB_COMPLETION_INDEX", "1"}, {"SLURM_ARRAY_TASK_ID", "1"}}), "both");
  // The count is bounded (an int in GenerateOptions): 10^9 is refused, not wrapped to "no shard".
  expect_error("auto", 1000000000, from({{"JOB_COMPLETION_INDEX", "1"}}), "above 999999999");
  expect_error("auto", 0, from({{"JOB_COMPLETION_INDEX", "1"}, {"SYNTHREG_SHARD_COUNT", "1000000000"}}), "at most 999999999");
  expect_error("0/1000000000", 0, from({}), "at most 999999999");
  expect_shard(parse_shard("auto", 999999999, from({{"JOB_COMPLETION_INDEX", "7"}})), 7, 999999999);
  // A Slurm re-run of one failed task (`sbatch --array=5`: MIN 5, MAX 5, COUNT 1) with the shard
  // count given: the task id is the shard index.
  const Env rerun = {{"SLURM_ARRAY_TASK_ID", "5"}, {"SLURM_ARRAY_TASK_MIN", "5"}, {"SLURM_ARRAY_TASK_MAX", "5"}, {"SLURM_ARRAY_TASK_COUNT", "1"}};
  expect_shard(parse_shard("auto", 8, from(rerun)), 5, 8);
  Env rerun_env = rerun;
  rerun_env["SYNTHREG_SHARD_COUNT"] = "8";
  expect_shard(parse_shard("auto", 0, from(rerun_env)), 5, 8);
  expect_error("auto", 0, from(rerun), "give --shard-count N");  // as shard 0/1 it would render the whole dataset
  expect_error("auto", 5, from(rerun), "not below the shard count 5");
  expect_error("auto", 8, from({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_COUNT", "8"}}), "--array=0-7");
  // A list array (--array=0,2,5: COUNT 3, MAX 5) is not contiguous.
  expect_error("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_MAX", "5"}, {"SLURM_ARRAY_TASK_COUNT", "3"}}),
               "is not 3 contiguous tasks");
  expect_shard(parse_shard("auto", 0, from({{"SLURM_ARRAY_TASK_ID", "5"}, {"SLURM_ARRAY_TASK_MIN", "3"}, {"SLURM_ARRAY_TASK_MAX", "6"}, {"SLURM_ARRAY_TASK_COUNT", "4"}})), 2, 4);
}

// The tool end to end: shards named by Slurm and by Kubernetes are the shards of one run, their
// merge equals the one-machine command's output, dataset.json included (the recorded command
// line leaves --shard and --shard-count out); a missing environment is bad usage.
TEST(ShardOption, AutoFromTheEnvironmentOnTheCommandLine) {
  test::TempDir dir("shard_auto");
  const std::string base = "--views 3 --width 40 --height 30 --sensor tof -q";
  const auto shard_of = [&](const fs::path& d) { return nlohmann::json::parse(read_text(d / kShardManifestFile)); };
  const fs::path slurm = dir / "slurm", k8s = dir / "k8s";
  RunResult r = run("SLURM_ARRAY_TASK_ID=8 SLURM_ARRAY_TASK_MIN=7 SLURM_ARRAY_TASK_COUNT=2", kSynthgen,
                    cat({base, " --shard auto -o ", slurm.string()}), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(shard_of(slurm)["shard"], 1);
  EXPECT_EQ(shard_of(slurm)["shards"], 2);
  EXPECT_EQ(shard_of(slurm)["view_indices"], nlohmann::json({1}));
  r = run("JOB_COMPLETION_INDEX=0", kSynthgen, cat({base, " --shard=auto --shard-count 2 -o ", k8s.string()}), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(shard_of(k8s)["shard"], 0);
  EXPECT_EQ(shard_of(k8s)["view_indices"], nlohmann::json({0, 2}));
  r = run("", kSynthgen, cat({"merge ", slurm.string(), " ", k8s.string(), " -o ", (dir / "merged").string(), " -q"}), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  // The one-machine command `synthgen --views 3 --width 40 --height 30 --sensor tof -q -o …`.
  GenerateOptions whole = options(3, 40, 30, "tof");
  whole.command_line = {"synthgen", "--views", "3", "--width", "40", "--height", "30", "--sensor", "tof", "-q", "-o", "<elided>"};
  generate(whole, dir / "whole");
  expect_identical_trees(dir / "whole", dir / "merged");
  EXPECT_EQ(read_text(dir / "merged" / "dataset.json").find("--shard"), std::string::npos);

  r = run("", kSynthgen, cat({base, " --shard auto -o ", (dir / "none").string()}), dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_NE(r.out.find("neither SLURM_ARRAY_TASK_ID"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "none"));
  // --shard-count 10^12: bad usage (it used to wrap to a negative int and render everything).
  r = run("JOB_COMPLETION_INDEX=0", kSynthgen, cat({base, " --shard auto --shard-count 1000000000000 -o ", (dir / "none").string()}), dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_FALSE(fs::exists(dir / "none"));
}

TEST(ShardedRegrun, MergedShardsEqualTheUnshardedRunAndScoreTheSame) {
  test::TempDir dir("shard_regrun");
  const fs::path ds = dir / "ds";
  GenerateOptions opt = options(4, 80, 60, "gaussian");
  opt.problems.min_overlap = 0.1;
  opt.problems.rot_hi_deg = 5;
  opt.problems.t_hi = 0.05;
  generate(opt, ds);
  const std::string args =
      cat({ds.string(), " --methods icp_p2p,icp_p2l --param icp_p2p.max_iterations=5 --param icp_p2l.max_iterations=5 --problems 1-7 -j 2 -q"});
  ASSERT_EQ(run("", kRegrun, cat({args, " -o ", (dir / "whole").string()}), dir.path()).code, 0);
  // Two shards of a 7-problem selection: unequal (positions 0, 2, 4, 6 and 1, 3, 5 of the list).
  std::vector<fs::path> shards;
  for (int i = 1; i >= 0; --i) {
    shards.push_back(dir / cat({"r", std::to_string(i)}));
    const RunResult r = run("", kRegrun, cat({args, " --shard ", std::to_string(i), "/2 -o ", shards.back().string()}), dir.path());
    ASSERT_EQ(r.code, 0) << r.out;
  }
  RunResult r = run("", kRegeval, cat({"merge ", shards[0].string(), " ", shards[1].string(), " -o ", (dir / "merged").string()}), dir.path());
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* m : {"icp_p2p", "icp_p2l"}) {
    const fs::path a = dir / "whole" / m, b = dir / "merged" / m;
    EXPECT_EQ(test::without_runtime(a / "estimates.csv"), test::without_runtime(b / "estimates.csv")) << m;
    EXPECT_EQ(read_text(a / "iterations.csv"), read_text(b / "iterations.csv")) << m;
    EXPECT_EQ(read_text(a / "method.json"), read_text(b / "method.json")) << m;
  }
  EXPECT_EQ(test::read_csv(dir / "whole" / "icp_p2p" / "estimates.csv").size(), 7u);
  // The merged folders are the unsharded run's (but runtime_s), so regeval scores them the same:
  // it reads nothing else (docs/evaluation.md).

  // Refusals, nothing written: a missing shard, a duplicate, an unsharded run's folder.
  eval::MergeResultsOptions m;
  m.output = dir / "bad";
  const auto expect_refused = [&](const std::vector<fs::path>& dirs, const std::string& fragment) {
    try {
      (void)eval::merge_shard_results(dirs, m);
      ADD_FAILURE() << fragment << ": merged";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir / "bad"));
  };
  expect_refused({shards[0]}, "incomplete set: missing shard(s) 0 of 2 (2 shards expected, 1 given)");
  expect_refused({shards[0], shards[1], shards[0]}, "is given twice");
  expect_refused({dir / "whole"}, "not a shard's results");

  // Hostile or mismatched copies of shard r0 (shards[1]) and r1 (shards[0]); icp_p2l is read first.
  const auto copy_of = [&](const fs::path& from, const std::string& name) {
    fs::copy(from, dir / name, fs::copy_options::recursive);
    return dir / name;
  };
  const auto edit_meta = [](const fs::path& method_dir, const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = nlohmann::json::parse(read_text(method_dir / "method.json"));
    edit(j);
    test::write_text(method_dir / "method.json", j.dump(2) + "\n");
  };
  // 13. The shard record names the dataset's dataset.json and problems.csv; shards of another dataset are refused.
  const nlohmann::json shard_record = nlohmann::json::parse(read_text(shards[1] / "icp_p2l" / "method.json"))["shard"];
  EXPECT_EQ(shard_record["dataset_json_sha256"].get<std::string>().size(), 64u);
  EXPECT_EQ(shard_record["problems_csv_sha256"].get<std::string>().size(), 64u);
  const fs::path other_dataset = copy_of(shards[1], "other_dataset");
  edit_meta(other_dataset / "icp_p2l", [](nlohmann::json& j) { j["shard"]["dataset_json_sha256"] = std::string(64, '0'); });
  expect_refused({shards[0], other_dataset}, "(differs in: shard.dataset_json_sha256)");
  // 4. A huge shard count (the rows still fit: 3 of 2e9 + 2 problems for shard 1 of 1e9): refused at once.
  const fs::path huge = copy_of(shards[0], "huge");
  edit_meta(huge / "icp_p2l", [](nlohmann::json& j) {
    j["shard"]["count"] = 1000000000;
    j["shard"]["of_problems"] = std::uint64_t{2000000002};
  });
  expect_refused({huge}, "missing shard(s) 0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20 (and 999999979 more) of "
                         "1000000000 (1000000000 shards expected, 1 given)");
  // 14. Two estimates of one problem id.
  const fs::path twice = copy_of(shards[1], "twice");
  const std::vector<test::CsvRow> rows = test::read_csv(twice / "icp_p2l" / "estimates.csv");
  ASSERT_GE(rows.size(), 2u);
  std::string csv = read_text(twice / "icp_p2l" / "estimates.csv");
  const std::size_t second = csv.find(cat({"\n", rows[1].at("id"), ","}));
  ASSERT_NE(second, std::string::npos);
  csv.replace(second + 1, rows[1].at("id").size(), rows[0].at("id"));
  test::write_text(twice / "icp_p2l" / "estimates.csv", csv);
  expect_refused({shards[0], twice}, cat({"problem id ", rows[0].at("id"), " appears twice"}));
  // 9. The output is a shard: with a trailing slash or through a symlink, even with --overwrite.
  fs::create_directory_symlink(shards[0], dir / "link");
  for (const fs::path& target : {fs::path(shards[0].string() + "/"), dir / "link"}) {
    eval::MergeResultsOptions o;
    o.output = target;
    o.overwrite = true;
    try {
      (void)eval::merge_shard_results(shards, o);
      ADD_FAILURE() << target << ": merged";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("the output folder is one of the shards"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(fs::exists(shards[0] / "icp_p2l" / "method.json"));
  }
  // 15. A rename that fails part-way (icp_p2p's old folder cannot be set aside): icp_p2l, already
  // renamed, is put back; nothing else changes and no temporary folder is left.
  const fs::path merged = dir / "merged";
  test::write_text(merged / "icp_p2l" / "estimates.csv", "the previous folder");
  const fs::path blocker = merged / cat({".icp_p2p.old-", std::to_string(::getpid())});
  fs::create_directories(blocker / "full");
  eval::MergeResultsOptions o;
  o.output = merged;
  o.overwrite = true;
  try {
    (void)eval::merge_shard_results(shards, o);
    ADD_FAILURE() << "merged despite the blocked rename";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot set the existing folder aside"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_text(merged / "icp_p2l" / "estimates.csv"), "the previous folder");
  EXPECT_TRUE(fs::exists(merged / "icp_p2p" / "method.json"));
  fs::remove_all(blocker);
  for (const auto& e : fs::directory_iterator(merged))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << "temporary folder left: " << e.path();
  // A file regrun did not write in a method folder: --overwrite refuses (naming it) and nothing changes.
  test::write_text(merged / "icp_p2p" / "notes.txt", "mine");
  try {
    (void)eval::merge_shard_results(shards, o);
    ADD_FAILURE() << "merged over a foreign file";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(cat({(merged / "icp_p2p" / "notes.txt").string(), ", which regrun did not write"})), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(read_text(merged / "icp_p2l" / "estimates.csv"), "the previous folder");
  EXPECT_EQ(read_text(merged / "icp_p2p" / "notes.txt"), "mine");
  fs::remove(merged / "icp_p2p" / "notes.txt");
  (void)eval::merge_shard_results(shards, o);  // unblocked: the new folders replace the old ones
  EXPECT_NE(read_text(merged / "icp_p2l" / "estimates.csv"), "the previous folder");
  // --multiview needs every problem: bad usage with --shard.
  r = run("", kRegrun, cat({args, " --multiview --shard 0/2 -o ", (dir / "mv").string()}), dir.path());
  EXPECT_EQ(r.code, 2) << r.out;
}

}  // namespace
