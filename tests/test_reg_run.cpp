// regrun's library (registration/run.hpp, journal.hpp) without a subprocess: the journal's
// records and run key, each method's plan from what the output folder holds, the option
// parsers, and a run that is interrupted by a timeout-free resume.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "synthreg/error.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/registration/journal.hpp"
#include "synthreg/registration/run.hpp"
#include "synthreg/results_io.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using namespace synthreg::reg;
using synthreg::test::error_of;

namespace {

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

nlohmann::json a_method_json() {
  return {{"name", "gicp"},      {"version", "x"},        {"tool", "regrun"},       {"parameters", {{"a", 1}}},
          {"preprocess", {}},    {"needs", {}},           {"dataset", {{"p", 1}}},  {"problems", "all"},
          {"problem_count", 3},  {"timeout_s", 0},        {"direction", "d"}};
}

}  // namespace

TEST(RegJournal, RecordsReadBackExactlyAndOnlyAsTheirProblem) {
  test::TempDir dir("reg_journal");
  const Journal journal(dir / ".partial" / "gicp");
  const nlohmann::json key = run_key(a_method_json(), false, false);
  EXPECT_TRUE(journal.key().is_null());  // none yet
  journal.start(key);
  EXPECT_EQ(journal.key(), key);
  EXPECT_EQ(journal.records(), 0u);
  Estimate e;
  e.id = 42;
  e.status = synthreg::EstimateStatus::failed;
  e.reason = "no correspondences, \"quoted\"";
  e.runtime_s = 0.1 + 0.2;
  e.T_target_source(0, 3) = 1e-300;
  e.T_target_source(1, 2) = -1.0 / 3.0;
  const std::vector<IterationRecord> its = {{42, 0, 0.1 + 0.2, 1.0 / 7.0}, {42, 1, 5e-324, 1.0}};
  journal.write(3, e, its);
  EXPECT_EQ(journal.records(), 1u);
  Estimate back;
  std::vector<IterationRecord> back_its;
  ASSERT_TRUE(journal.read(3, 42, back, back_its));
  EXPECT_EQ(back.status, e.status);
  EXPECT_EQ(back.reason, e.reason);
  EXPECT_EQ(back.runtime_s, e.runtime_s);
  EXPECT_TRUE(back.T_target_source == e.T_target_source);  // bit for bit
  ASSERT_EQ(back_its.size(), 2u);
  EXPECT_EQ(back_its[0].rmse, 0.1 + 0.2);
  EXPECT_EQ(back_its[0].fitness, 1.0 / 7.0);
  EXPECT_EQ(back_its[1].rmse, 5e-324);
  EXPECT_EQ(back_its[1].iteration, 1);
  // Another problem's position or id, a missing or broken record: run again.
  EXPECT_FALSE(journal.read(3, 41, back, back_its));
  EXPECT_FALSE(journal.read(4, 42, back, back_its));
  test::write_text(journal.dir() / "000005.json", "{\"index\": 5, ");
  EXPECT_FALSE(journal.read(5, 42, back, back_its));
  // What an interrupted atomic write leaves (a dot file) is removed before resuming.
  test::write_text(journal.dir() / ".000006.json.tmp", "x");
  journal.remove_partial_writes();
  EXPECT_FALSE(fs::exists(journal.dir() / ".000006.json.tmp"));
  EXPECT_TRUE(fs::exists(journal.dir() / "000003.json"));
  // A new start discards the old records.
  journal.start(key);
  EXPECT_EQ(journal.records(), 0u);
}

TEST(RegJournal, RunKeysAndTheirDifferences) {
  nlohmann::json a = a_method_json(), b = a_method_json();
  b["parameters"]["a"] = 2;
  b["timeout_s"] = 5;
  b["direction"] = "not part of the key";
  const nlohmann::json ka = run_key(a, false, false), kb = run_key(b, false, false);
  EXPECT_FALSE(ka.contains("direction"));
  EXPECT_EQ(run_key_differences(ka, kb), "parameters, timeout_s");
  EXPECT_EQ(run_key_differences(ka, run_key(a, true, false)), "multiview");
  EXPECT_EQ(run_key_differences(ka, ka), "format");
}

TEST(RegRunPlan, EachMethodsPlanFromWhatTheOutputHolds) {
  test::TempDir dir("reg_plan");
  RunOptions o;
  o.output = dir / "results";
  const nlohmann::json meta = a_method_json(), key = run_key(meta, false, false);
  EXPECT_EQ(plan_method(o, "gicp", meta, key), MethodPlan::fresh);  // nothing there
  // An interrupted run's journal: refused without --resume or --overwrite.
  const Journal journal(o.output / ".partial" / "gicp");
  journal.start(key);
  std::string e = error_of([&] { (void)plan_method(o, "gicp", meta, key); });
  EXPECT_TRUE(contains(e, "holds an interrupted run of gicp (0 problems done)")) << e;
  o.overwrite = true;
  EXPECT_EQ(plan_method(o, "gicp", meta, key), MethodPlan::fresh);
  o.overwrite = false;
  o.resume = true;
  EXPECT_EQ(plan_method(o, "gicp", meta, key), MethodPlan::resume);
  nlohmann::json other = meta;
  other["parameters"]["a"] = 2;
  e = error_of([&] { (void)plan_method(o, "gicp", other, run_key(other, false, false)); });
  EXPECT_TRUE(contains(e, "interrupted run with other settings (differing: parameters)")) << e;
  fs::remove_all(journal.dir());
  // A complete folder: kept by --resume if it is this run's, refused if not.
  fs::create_directories(o.output / "gicp");
  test::write_text(o.output / "gicp" / "method.json", meta.dump(2));
  EXPECT_EQ(plan_method(o, "gicp", meta, key), MethodPlan::finished);
  e = error_of([&] { (void)plan_method(o, "gicp", other, run_key(other, false, false)); });
  EXPECT_TRUE(contains(e, "holds the results of a run with other settings (differing: parameters)")) << e;
  test::write_text(o.output / "gicp" / "method.json", "{");
  e = error_of([&] { (void)plan_method(o, "gicp", meta, key); });
  EXPECT_TRUE(contains(e, "has no readable method.json")) << e;
}

TEST(RegRunOptions, ParsersAndChecks) {
  EXPECT_EQ(parse_problem_selection("1,4-6,10"), (std::set<std::uint64_t>{1, 4, 5, 6, 10}));
  EXPECT_TRUE(contains(error_of([] { (void)parse_problem_selection("3-1"); }), "range '3-1' is empty"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_problem_selection("a"); }), "'a' is not a problem id"));
  EXPECT_EQ(parse_method_list("gicp,,icp_p2l"), (std::vector<std::string>{"gicp", "icp_p2l"}));
  EXPECT_TRUE(contains(error_of([] { (void)parse_method_list("gicp,gicp"); }), "names 'gicp' twice"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_method_list(","); }), "--methods is empty"));
  const auto params = parse_method_params({"gicp.max_iterations=3", "gicp.preprocess.voxel_size=0.1"}, {"gicp"});
  EXPECT_EQ(params.at("gicp").at("max_iterations"), "3");
  EXPECT_EQ(params.at("gicp").at("preprocess.voxel_size"), "0.1");
  EXPECT_TRUE(contains(error_of([] { (void)parse_method_params({"nodot=1"}, {"gicp"}); }), "expects method.key=value"));
  EXPECT_TRUE(contains(error_of([] { (void)parse_method_params({"fgr.seed=1"}, {"gicp"}); }), "'fgr' is not in --methods"));
  RunOptions o;
  o.methods = {"ikcp_k10", "gicp"};
  o.refine_depth = true;
  EXPECT_TRUE(contains(error_of([&] { check_run_options(o); }), "method 'gicp' does not refine depth"));
  o.methods = {"ikcp_k10", "no_such_method"};
  EXPECT_TRUE(contains(error_of([&] { check_run_options(o); }), "method 'no_such_method' does not refine depth"));
  o.methods = {"ikcp_k10"};
  EXPECT_NO_THROW(check_run_options(o));
  o.shard = Shard{0, 2};
  EXPECT_TRUE(contains(error_of([&] { check_run_options(o); }), "run them unsharded"));
  o.shard.reset();
  o.resume = o.overwrite = true;
  EXPECT_TRUE(contains(error_of([&] { check_run_options(o); }), "give one of them"));
  o.overwrite = false;
  o.timeout_s = -1;
  EXPECT_TRUE(contains(error_of([&] { check_run_options(o); }), "must be >= 0"));
}

TEST(RegRun, AnUnknownMethodOrADatasetThatIsNotThereChangesNothing) {
  test::TempDir dir("reg_run");
  RunOptions o;
  o.output = dir / "results";
  o.dataset = dir / "missing";
  o.methods = {"no_such_method"};
  EXPECT_TRUE(contains(error_of([&] { run_methods(o); }), "unknown registration method 'no_such_method'"));
  o.methods = {"gicp"};
  o.params["gicp"] = {{"max_iterations", "2.5"}};
  EXPECT_TRUE(contains(error_of([&] { run_methods(o); }), "max_iterations must be an integer"));
  o.params.clear();
  EXPECT_THROW(run_methods(o), Error);  // no dataset
  EXPECT_FALSE(fs::exists(o.output));
}


TEST(RegRun, AnInterruptedRunResumedInProcessWritesTheSameResults) {
  test::TempDir dir("reg_run_resume");
  const fs::path ds = dir / "ds";
  const test::RunResult made = test::run_command(
      std::string(SYNTHREG_SYNTHGEN) + " " + (fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf").string() +
          " --views 6 --width 160 --height 120 --sensor ideal --protocol fontana --perturbations 1 --rot-range 0,10 "
          "--trans-range 0,0.2 --min-overlap 0.3 -q -o " +
          ds.string(),
      dir / "log.txt");
  ASSERT_EQ(made.code, 0) << made.out;
  RunOptions o;
  o.dataset = ds;
  o.methods = {"icp_p2l", "ikcp_k1"};
  o.params["ikcp_k1"] = {{"voxel_size", "0.05"}, {"max_iterations", "10"}};
  o.threads = 1;
  o.output = dir / "whole";
  std::vector<std::string> lines;
  RunEvents events;
  events.message = [&](const std::string& line) { lines.push_back(line); };
  run_methods(o, events);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_TRUE(contains(lines[0], "icp_p2l: ")) << lines[0];
  // The same run, interrupted after its second problem, then resumed.
  o.output = dir / "parts";
  std::size_t seen = 0;
  events.progress = [&](std::size_t done, std::size_t, const std::string&) {
    if (++seen == 2) request_interrupt(2);
    (void)done;
  };
  bool interrupted = false;
  try {
    run_methods(o, events);
  } catch (const Interrupted&) {
    interrupted = true;
  }
  request_interrupt(0);
  ASSERT_TRUE(interrupted);
  EXPECT_FALSE(fs::exists(o.output / "icp_p2l"));
  EXPECT_EQ(Journal(o.output / ".partial" / "icp_p2l").records(), 2u);
  // Without --resume the journal is refused; with it, the run continues.
  EXPECT_TRUE(contains(error_of([&] { run_methods(o); }), "holds an interrupted run of icp_p2l (2 problems done)"));
  o.resume = true;
  lines.clear();
  events.progress = nullptr;
  run_methods(o, events);
  ASSERT_FALSE(lines.empty());
  EXPECT_TRUE(contains(lines[0], "icp_p2l: resuming, 2/")) << lines[0];
  EXPECT_FALSE(fs::exists(o.output / ".partial"));
  for (const char* m : {"icp_p2l", "ikcp_k1"}) {
    EXPECT_EQ(test::without_runtime(dir / "whole" / m / "estimates.csv"), test::without_runtime(o.output / m / "estimates.csv"));
    EXPECT_EQ(test::read_text(dir / "whole" / m / "iterations.csv"), test::read_text(o.output / m / "iterations.csv"));
    EXPECT_EQ(test::read_text(dir / "whole" / m / "method.json"), test::read_text(o.output / m / "method.json"));
  }
  // Resumed again: both complete, kept.
  lines.clear();
  run_methods(o, events);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_TRUE(contains(lines[1], "ikcp_k1: complete in")) << lines[1];
}

TEST(RegJournal, StatusesAreTextOnlyInTheFiles) {
  for (const EstimateStatus s : {EstimateStatus::ok, EstimateStatus::failed, EstimateStatus::timeout, EstimateStatus::oom,
                                 EstimateStatus::invalid_output})
    EXPECT_EQ(parse_status(status_name(s)), s) << s;
  EXPECT_STREQ(status_name(EstimateStatus::missing), "missing");
  EXPECT_FALSE(parse_status("missing").has_value());  // regeval's, never a row's
  EXPECT_FALSE(parse_status("OK").has_value());
  // A journal record with a status regrun never writes is broken: the problem is run again.
  test::TempDir dir("reg_journal_status");
  const Journal journal(dir / "j");
  journal.start(nlohmann::json::object());
  Estimate e;
  e.id = 7;
  e.status = EstimateStatus::timeout;
  journal.write(0, e, {});
  Estimate back;
  std::vector<IterationRecord> its;
  ASSERT_TRUE(journal.read(0, 7, back, its));
  EXPECT_EQ(back.status, EstimateStatus::timeout);
  std::string text = test::read_text(journal.dir() / "000000.json");
  text.replace(text.find("\"timeout\""), 9, "\"late\"");
  test::write_text(journal.dir() / "000000.json", text);
  EXPECT_FALSE(journal.read(0, 7, back, its));
}
