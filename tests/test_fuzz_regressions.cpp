// Every committed fuzz input goes through the same entry function as its libFuzzer program
// (fuzz/targets.hpp): the seed corpus (fuzz/corpus/<target>/) and the inputs that once crashed a
// parser (fuzz/regressions/<target>/). Each must be accepted or rejected with synthreg::Error;
// under the sanitizer build (scripts/test --sanitize) a crash, leak or UB also fails here.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include "targets.hpp"

namespace {

namespace fs = std::filesystem;
using synthreg::fuzz::Target;

const fs::path kFuzzDir = SYNTHREG_FUZZ_DIR;

std::vector<fs::path> inputs_of(const std::string& target) {
  std::vector<fs::path> files;
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = kFuzzDir / kind / target;
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.is_regular_file()) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::uint8_t> bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class FuzzInputs : public ::testing::TestWithParam<Target> {};

TEST_P(FuzzInputs, EveryCommittedInputIsAcceptedOrRejectedWithError) {
  const Target& target = GetParam();
  const std::vector<fs::path> files = inputs_of(target.name);
  EXPECT_FALSE(files.empty()) << "no seed corpus in " << (kFuzzDir / "corpus" / target.name);
  for (const fs::path& file : files) {
    SCOPED_TRACE(file.string());
    const std::vector<std::uint8_t> data = bytes_of(file);
    int result = -1;
    EXPECT_NO_THROW(result = target.entry(data.data(), data.size())) << "an exception other than synthreg::Error";
    EXPECT_TRUE(result == 0 || result == 1);
  }
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzInputs, ::testing::ValuesIn(synthreg::fuzz::targets()),
                         [](const ::testing::TestParamInfo<Target>& param_info) { return std::string(param_info.param.name); });

// The seeds are real files our tools write, so each target's parser accepts at least one of them;
// a seed corpus that is all rejections would only fuzz the first check.
TEST(FuzzCorpus, EveryTargetAcceptsSomeSeed) {
  for (const Target& target : synthreg::fuzz::targets()) {
    int accepted = 0;
    const fs::path dir = kFuzzDir / "corpus" / target.name;
    if (!fs::is_directory(dir)) {
      ADD_FAILURE() << target.name << ": no seed folder " << dir;
      continue;
    }
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::vector<std::uint8_t> data = bytes_of(entry.path());
      if (target.entry(data.data(), data.size()) == 0) ++accepted;
    }
    EXPECT_GT(accepted, 0) << target.name << ": no seed in " << dir << " parses";
  }
}

// A folder under fuzz/corpus/ or fuzz/regressions/ that names no target would never be run.
TEST(FuzzCorpus, EveryFolderNamesATarget) {
  std::set<std::string> names;
  for (const Target& target : synthreg::fuzz::targets()) names.insert(target.name);
  for (const char* kind : {"corpus", "regressions"}) {
    const fs::path dir = kFuzzDir / kind;
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (entry.is_directory()) {
        EXPECT_TRUE(names.count(entry.path().filename().string())) << entry.path();
      }
    }
  }
}

}  // namespace
