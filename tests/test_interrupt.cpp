// Interruption and disk faults, as a user meets them: SIGINT / SIGTERM sent to synthgen, regrun
// and regeval while they work (exit 130 / 143, no dataset / results / report and no temporary
// folder left), regrun --resume ending byte-identical to an uninterrupted run (runtime_s
// excluded, as in test_regrun's determinism tests) and refusing a run with other settings, and a
// full disk simulated without privileges by RLIMIT_FSIZE (writes fail with EFBIG, SIGXFSZ ignored).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <fcntl.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "synthreg/error.hpp"
#include "synthreg/eval/report.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/interrupt.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;
using test::read_text;

namespace {

using Clock = std::chrono::steady_clock;
const fs::path kRoom = fs::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf";

/// Starts `args` (args[0] is the program) with stdout and stderr into `log`, SIGINT and SIGTERM
/// at their default actions (a test runner may have them ignored), and, if `fsize_limit` is
/// given, RLIMIT_FSIZE at that many bytes with SIGXFSZ ignored: a write past it fails with EFBIG.
pid_t spawn(const std::vector<std::string>& args, const fs::path& log, rlim_t fsize_limit = RLIM_INFINITY) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string log_path = log.string();
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  // Child: only async-signal-safe calls until exec.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigaction(SIGINT, &dfl, nullptr);
  sigaction(SIGTERM, &dfl, nullptr);
  sigset_t none;
  sigemptyset(&none);
  sigprocmask(SIG_SETMASK, &none, nullptr);
  if (fsize_limit != RLIM_INFINITY) {
    struct sigaction ign {};
    ign.sa_handler = SIG_IGN;
    sigaction(SIGXFSZ, &ign, nullptr);
    const rlimit limit{fsize_limit, fsize_limit};
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
  }
  ::execv(argv[0], argv.data());
  ::_exit(127);
}

/// The child's exit code, -N if signal N killed it, -1000 if it was still running after
/// `seconds` (it is then killed).
int wait_exit(pid_t pid, double seconds) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (true) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? -WTERMSIG(status) : -999;
    if (r < 0) return -998;
    if (Clock::now() > end) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1000;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

int run(const std::vector<std::string>& args, const fs::path& log, rlim_t fsize_limit = RLIM_INFINITY) {
  return wait_exit(spawn(args, log, fsize_limit), 300);
}

/// The process has installed its SIGINT and SIGTERM handlers (/proc/PID/status SigCgt).
bool handlers_installed(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("SigCgt:", 0) == 0) {
      const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
      return (mask & (1ull << (SIGINT - 1))) && (mask & (1ull << (SIGTERM - 1)));
    }
  return false;
}

/// Polls `ready` every millisecond for up to `seconds` (generous: the machine may be loaded).
bool wait_for(const std::function<bool()>& ready, double seconds = 60) {
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    if (ready()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

/// Names in `dir`, hidden ones included, sorted.
std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) names.push_back(it->path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

/// A hidden temporary sibling ".<name>.tmp-PID" of dir/name, if one exists.
std::optional<fs::path> tmp_sibling(const fs::path& dir, const std::string& name) {
  for (const std::string& e : entries(dir))
    if (e.rfind("." + name + ".tmp-", 0) == 0) return dir / e;
  return std::nullopt;
}


/// runtime_s of each data row of estimates.csv, in file order.
std::vector<std::string> runtimes(const fs::path& p) {
  std::vector<std::string> out;
  for (const test::CsvRow& row : test::read_csv(p)) out.push_back(row.at("runtime_s"));
  return out;
}

/// A small ideal-sensor room dataset (12 problems at 160x120, icp_p2l ~0.1 s each on one
/// thread: long enough to interrupt between problems) and, on demand, regrun results over it.
/// (ctest runs every test in its own process: each builds only what it uses.)
struct Fixture {
  test::TempDir dir{"interrupt_fixture"};
  fs::path ds = dir / "ds";
  Fixture() {
    const int g = run({SYNTHREG_SYNTHGEN, kRoom.string(), "--views", "6", "--width", "160", "--height", "120", "--sensor", "ideal",
                       "--protocol", "fontana", "--perturbations", "1", "--rot-range", "0,10", "--trans-range", "0,0.2",
                       "--min-overlap", "0.3", "-q", "-o", ds.string()},
                      dir / "synthgen.log");
    EXPECT_EQ(g, 0) << read_text(dir / "synthgen.log");
  }
  /// An uninterrupted regrun of icp_p2l over every problem, one thread.
  const fs::path& reference() const {
    static const fs::path out = [this] {
      const fs::path r = dir / "reference";
      const int code = run({SYNTHREG_REGRUN, ds.string(), "--methods", "icp_p2l", "-j", "1", "-q", "-o", r.string()}, dir / "regrun.log");
      EXPECT_EQ(code, 0) << read_text(dir / "regrun.log");
      return r;
    }();
    return out;
  }
  /// icp_p2l over the first two problems only (what regeval needs to have something to score).
  const fs::path& small_results() const {
    static const fs::path out = [this] {
      const fs::path r = dir / "small";
      const std::vector<test::CsvRow> problems = test::read_csv(ds / "problems.csv");
      EXPECT_GE(problems.size(), 2u);
      const std::string ids = problems.at(0).at("id") + "," + problems.at(1).at("id");
      const int code = run({SYNTHREG_REGRUN, ds.string(), "--methods", "icp_p2l", "--problems", ids, "-q", "-o", r.string()},
                           dir / "regrun_small.log");
      EXPECT_EQ(code, 0) << read_text(dir / "regrun_small.log");
      return r;
    }();
    return out;
  }
};
const Fixture& fixture() {
  static const Fixture f;
  return f;
}

std::vector<std::string> regrun_args(const fs::path& ds, const fs::path& out, std::vector<std::string> extra = {}) {
  std::vector<std::string> a{SYNTHREG_REGRUN, ds.string(), "--methods", "icp_p2l", "-j", "1", "-o", out.string()};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

/// synthgen on a job far longer than the test (400 views): signalled once its temporary dataset
/// folder holds a view, it must stop within seconds and leave nothing.
void synthgen_interrupted_by(int signo) {
  test::TempDir dir("interrupt_synthgen");
  const fs::path work = dir / "work";
  fs::create_directories(work);
  const pid_t pid = spawn({SYNTHREG_SYNTHGEN, kRoom.string(), "--views", "400", "--width", "64", "--height", "48", "--sensor", "ideal",
                           "-j", "2", "-q", "-o", (work / "ds").string()},
                          dir / "log.txt");
  const bool started = wait_for([&] {
    const auto tmp = tmp_sibling(work, "ds");
    return handlers_installed(pid) && tmp && fs::exists(*tmp / "rgb" / "000000.png");
  });
  ASSERT_TRUE(started) << "synthgen did not start writing views: " << read_text(dir / "log.txt");
  const auto t0 = Clock::now();
  ::kill(pid, signo);
  const int code = wait_exit(pid, 60);
  const double stop_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(code, 128 + signo) << read_text(dir / "log.txt");
  EXPECT_LT(stop_s, 10.0) << "synthgen took " << stop_s << " s to stop";
  EXPECT_EQ(entries(work), std::vector<std::string>{}) << "a dataset or temporary folder was left behind";
  EXPECT_NE(read_text(dir / "log.txt").find("interrupted"), std::string::npos) << read_text(dir / "log.txt");
}

}  // namespace

TEST(Interrupt, SynthgenSigintLeavesNoDataset) { synthgen_interrupted_by(SIGINT); }
TEST(Interrupt, SynthgenSigtermLeavesNoDataset) { synthgen_interrupted_by(SIGTERM); }

// regrun interrupted between problems: exit 143, no results/icp_p2l and no temporary folder,
// only the journal; a run without --resume or with other settings is refused and changes nothing;
// --resume runs only the rest and ends with the uninterrupted run's files.
TEST(Interrupt, RegrunResumeMatchesAnUninterruptedRun) {
  const Fixture& f = fixture();
  test::TempDir dir("interrupt_regrun");
  const fs::path out = dir / "results", journal = out / ".partial" / "icp_p2l";
  const std::size_t problems = test::read_csv(f.reference() / "icp_p2l" / "estimates.csv").size();
  ASSERT_GE(problems, 6u);

  const pid_t pid = spawn(regrun_args(f.ds, out, {"-q"}), dir / "log.txt");
  ASSERT_TRUE(wait_for([&] { return handlers_installed(pid) && fs::exists(journal / "000000.json"); }))
      << "regrun journaled no problem: " << read_text(dir / "log.txt");
  ::kill(pid, SIGTERM);
  ASSERT_EQ(wait_exit(pid, 60), 143) << read_text(dir / "log.txt");
  EXPECT_EQ(entries(out), std::vector<std::string>{".partial"}) << "only the journal may remain";
  std::map<std::size_t, std::string> journaled;  // problem position -> runtime_s of its record
  for (const std::string& name : entries(journal)) {
    if (name == "run.json") continue;
    ASSERT_EQ(name.size(), 11u) << "unexpected journal entry " << name;
    const auto j = nlohmann::json::parse(read_text(journal / name));
    journaled[j.at("index").get<std::size_t>()] = j.at("runtime_s").get<std::string>();
  }
  ASSERT_GE(journaled.size(), 1u);
  EXPECT_LT(journaled.size(), problems) << "the run was not interrupted before its last problem";

  // Refusals: nothing changes.
  const fs::path copy = dir / "ds_copy";
  fs::copy(f.ds, copy, fs::copy_options::recursive);
  struct Refusal {
    std::vector<std::string> extra;
    fs::path dataset;
    int code;
    std::string says;
  };
  for (const Refusal& r : {Refusal{{}, f.ds, 1, "--resume"},
                           Refusal{{"--resume", "--param", "icp_p2l.max_iterations=7"}, f.ds, 1, "differing: parameters"},
                           Refusal{{"--resume"}, copy, 1, "differing: dataset"}}) {
    const fs::path log = dir / "refusal.log";
    fs::remove(log);
    EXPECT_EQ(run(regrun_args(r.dataset, out, r.extra), log), r.code) << read_text(log);
    EXPECT_NE(read_text(log).find(r.says), std::string::npos) << read_text(log);
    EXPECT_EQ(entries(out), std::vector<std::string>{".partial"});
    EXPECT_EQ(entries(journal).size(), journaled.size() + 1);
  }

  // --resume: the rest of the problems, then the same files as the uninterrupted run.
  const fs::path log = dir / "resume.log";
  ASSERT_EQ(run(regrun_args(f.ds, out, {"--resume"}), log), 0) << read_text(log);
  EXPECT_NE(read_text(log).find("resuming, " + std::to_string(journaled.size()) + "/" + std::to_string(problems)), std::string::npos)
      << read_text(log);
  ASSERT_EQ(test::files_under(out), test::files_under(f.reference()));  // the journal is gone, nothing else is new
  for (const std::string& file : test::files_under(f.reference())) {
    if (fs::path(file).filename() == "estimates.csv")
      EXPECT_EQ(test::without_runtime(out / file), test::without_runtime(f.reference() / file)) << file;
    else
      EXPECT_EQ(read_text(out / file), read_text(f.reference() / file)) << file;
  }
  // The journaled problems were not run again: their runtime_s is the interrupted run's.
  const std::vector<std::string> resumed = runtimes(out / "icp_p2l" / "estimates.csv");
  ASSERT_EQ(resumed.size(), problems);
  for (const auto& [index, runtime] : journaled) EXPECT_EQ(resumed[index], runtime) << "problem at position " << index;

  // --resume of a complete run keeps it.
  EXPECT_EQ(run(regrun_args(f.ds, out, {"--resume"}), log), 0) << read_text(log);
  EXPECT_NE(read_text(log).find("kept (--resume)"), std::string::npos) << read_text(log);
  EXPECT_EQ(runtimes(out / "icp_p2l" / "estimates.csv"), resumed);
}

// regeval signalled as soon as its handlers are installed (it then reads and scores): 130, and
// neither a report nor its temporary folder.
TEST(Interrupt, RegevalSigintLeavesNoReport) {
  const Fixture& f = fixture();
  test::TempDir dir("interrupt_regeval");
  const fs::path results = dir / "results";
  fs::copy(f.small_results(), results, fs::copy_options::recursive);
  const pid_t pid = spawn({SYNTHREG_REGEVAL, results.string(), "--dataset", f.ds.string(), "-q"}, dir / "log.txt");
  ASSERT_TRUE(wait_for([&] { return handlers_installed(pid); })) << read_text(dir / "log.txt");
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid, 60), 130) << read_text(dir / "log.txt");
  EXPECT_EQ(entries(results), std::vector<std::string>{"icp_p2l"});
}

// The report writer, interrupted once its temporary folder exists, removes it and writes nothing.
TEST(Interrupt, ReportWriterRemovesItsTemporaryFolder) {
  test::TempDir dir("interrupt_report");
  request_interrupt(SIGINT);
  EXPECT_THROW(eval::write_report(eval::Evaluation{}, {}, dir / "report"), Interrupted);
  request_interrupt(0);
  EXPECT_EQ(entries(dir.path()), std::vector<std::string>{});
  try {
    request_interrupt(SIGTERM);
    check_interrupted();
    FAIL() << "check_interrupted() did not throw";
  } catch (const Interrupted& e) {
    EXPECT_EQ(e.exit_code(), 143);
    EXPECT_EQ(e.what(), "interrupted (SIGTERM)");
  }
  request_interrupt(0);
  EXPECT_NO_THROW(check_interrupted());
}

// ---- Full disk: RLIMIT_FSIZE makes every write past the limit fail (EFBIG, "File too large"). ----

// Image writers report a failed write (OIIO's PNG writer alone does not: it gave a truncated
// file and no error) and leave no partial file; so does the checked text writer.
TEST(DiskFull, WritersNameTheFileAndTheReason) {
  test::TempDir dir("diskfull_writers");
  for (const std::string name : {"a.png", "a.exr", "a.txt"}) {
    const fs::path file = dir / name;
    const pid_t pid = ::fork();
    if (pid == 0) {
      struct sigaction ign {};
      ign.sa_handler = SIG_IGN;
      sigaction(SIGXFSZ, &ign, nullptr);
      const rlimit limit{1000, 1000};
      setrlimit(RLIMIT_FSIZE, &limit);
      std::vector<std::uint8_t> rgb(3 * 160 * 120);
      for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>((i * 7919) % 251);
      std::vector<float> depth(160 * 120);
      for (std::size_t i = 0; i < depth.size(); ++i) depth[i] = 1.0f + static_cast<float>((i * 7919) % 251) / 251.f;
      try {
        if (name == "a.png") write_png_u8(file, 160, 120, 3, rgb);
        if (name == "a.exr") write_exr(file, 160, 120, {"Y"}, depth);
        if (name == "a.txt") write_file_checked(file, std::string(5000, 'x'));
      } catch (const Error& e) {
        const std::string what = e.what();
        ::_exit(what.find(file.string()) != std::string::npos && what.find("File too large") != std::string::npos ? 0 : 3);
      }
      ::_exit(4);  // no error
    }
    int status = 0;
    ::waitpid(pid, &status, 0);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0) << name << (WEXITSTATUS(status) == 4 ? ": the write failure was not reported" : ": wrong message");
    EXPECT_FALSE(fs::exists(file)) << name << ": a partial file was left";
  }
}

TEST(DiskFull, SynthgenFailsCleanly) {
  test::TempDir dir("diskfull_synthgen");
  const fs::path work = dir / "work";
  fs::create_directories(work);
  const int code = run({SYNTHREG_SYNTHGEN, kRoom.string(), "--views", "4", "--width", "64", "--height", "48", "--sensor", "ideal", "-q",
                        "-o", (work / "ds").string()},
                       dir / "log.txt", 4000);
  const std::string log = read_text(dir / "log.txt");
  EXPECT_EQ(code, 1) << log;
  EXPECT_NE(log.find("synthgen: error: "), std::string::npos) << log;
  EXPECT_NE(log.find("/rgb/"), std::string::npos) << log;  // every view's first file, 6-7 kB
  EXPECT_NE(log.find("File too large"), std::string::npos) << log;
  EXPECT_EQ(entries(work), std::vector<std::string>{});
}

// regrun: the results folder fails (iterations.csv is over the limit, the journal is not): exit 1,
// no results/<method>/, the journal complete; --resume with room on the disk then runs nothing
// again and ends with the uninterrupted run's files. A journal that cannot even be started leaves nothing.
TEST(DiskFull, RegrunFailsCleanlyAndResumes) {
  const Fixture& f = fixture();
  test::TempDir dir("diskfull_regrun");
  const fs::path out = dir / "results";
  ASSERT_GT(fs::file_size(f.reference() / "icp_p2l" / "iterations.csv"), 6000u);
  int code = run(regrun_args(f.ds, out, {"-q"}), dir / "log.txt", 6000);
  std::string log = read_text(dir / "log.txt");
  EXPECT_EQ(code, 1) << log;
  EXPECT_NE(log.find("iterations.csv: write failed"), std::string::npos) << log;
  EXPECT_EQ(entries(out), std::vector<std::string>{".partial"});
  ASSERT_EQ(run(regrun_args(f.ds, out, {"--resume"}), dir / "resume.log"), 0) << read_text(dir / "resume.log");
  const std::size_t problems = test::read_csv(f.reference() / "icp_p2l" / "estimates.csv").size();
  EXPECT_NE(read_text(dir / "resume.log").find("resuming, " + std::to_string(problems) + "/" + std::to_string(problems)), std::string::npos);
  ASSERT_EQ(test::files_under(out), test::files_under(f.reference()));
  for (const std::string& file : test::files_under(f.reference())) {
    if (fs::path(file).filename() != "estimates.csv") {
      EXPECT_EQ(read_text(out / file), read_text(f.reference() / file)) << file;
    }
  }
  EXPECT_EQ(test::without_runtime(out / "icp_p2l" / "estimates.csv"), test::without_runtime(f.reference() / "icp_p2l" / "estimates.csv"));

  const fs::path out2 = dir / "results2";
  code = run(regrun_args(f.ds, out2, {"-q"}), dir / "log2.txt", 300);
  log = read_text(dir / "log2.txt");
  EXPECT_EQ(code, 1) << log;
  EXPECT_NE(log.find("run.json: write failed: File too large"), std::string::npos) << log;
  EXPECT_EQ(entries(out2), std::vector<std::string>{});
}

TEST(DiskFull, RegevalFailsCleanly) {
  const Fixture& f = fixture();
  test::TempDir dir("diskfull_regeval");
  const fs::path results = dir / "results";
  fs::copy(f.small_results(), results, fs::copy_options::recursive);
  const int code = run({SYNTHREG_REGEVAL, results.string(), "--dataset", f.ds.string(), "-q"}, dir / "log.txt", 500);
  const std::string log = read_text(dir / "log.txt");
  EXPECT_EQ(code, 1) << log;
  EXPECT_NE(log.find("per_problem.csv: write failed: File too large"), std::string::npos) << log;
  EXPECT_EQ(entries(results), std::vector<std::string>{"icp_p2l"});
}
