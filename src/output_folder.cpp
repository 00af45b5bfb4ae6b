#include "synthreg/output_folder.hpp"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <system_error>
#include <vector>

#include "synthreg/error.hpp"

namespace synthreg {

namespace fs = std::filesystem;

namespace {

// A file whose JSON marks a folder as the tool's: every key must hold its value.
struct Manifest {
  const char* file;
  std::vector<std::pair<const char*, const char*>> fields;
};

// What a tool writes into one kind of output folder. Names are relative to the folder; in a
// pattern "NNNNNN" stands for six or more digits (a view or problem index, zero-padded to six)
// and "PID" for one or more (a process id). A folder is the tool's when it is a proper prefix of
// a pattern ("gt" and "gt/depth" of "gt/depth/NNNNNN.exr").
struct Kind {
  const char* tool;
  std::vector<Manifest> manifests;  // any one marks the folder
  std::vector<const char*> files;
};

// The table: what each tool writes (generator/generate.cpp and shard.cpp, registration/regrun_main.cpp,
// evaluator/report_write.cpp and results_merge.cpp), and nothing else.
const Kind& kind_of(OutputFolder kind) {
  static const Kind dataset{
      "synthgen",
      {{"dataset.json", {{"format", "synthreg-dataset"}, {"tool", "synthgen"}}}, {"shard.json", {{"format", "synthreg-shard"}}}},
      {// a dataset (images or scans)
       "dataset.json", "camera_intrinsic.json", "groundtruth.txt", "trajectory.log", "rgb.txt", "depth.txt", "associations.txt",
       "pairs.csv", "problems.csv", "rgb/NNNNNN.png", "depth/NNNNNN.png", "gt/depth/NNNNNN.exr", "gt/range/NNNNNN.exr",
       "gt/normal/NNNNNN.exr", "gt/instance/NNNNNN.png", "cloud/NNNNNN.ply", "scan/NNNNNN.ply",
       // --undistort; a colour camera other than ideal (its exact colour; --color-raw)
       "undistorted/rgb/NNNNNN.png", "undistorted/depth/NNNNNN.png", "gt/color/NNNNNN.exr", "raw/NNNNNN.png",
       // a shard folder: its manifest, the --problems-from copy, scan shards' exact points
       "shard.json", "problems_from.csv", "exact/NNNNNN.f32"}};
  static const Kind method{"regrun",
                           {{"method.json", {{"tool", "regrun"}}}},
                           {"estimates.csv", "iterations.csv", "method.json", "trajectory.txt", "fused.ply", "depth/NNNNNN.png"}};
  // Records are written atomically (write_file_atomic): a killed run can leave their hidden temporary files.
  static const Kind journal{"regrun",
                            {{"run.json", {{"format", "regrun-journal"}}}},
                            {"run.json", "NNNNNN.json", ".run.json.tmp-PID", ".NNNNNN.json.tmp-PID"}};
  static const Kind report{"regeval",
                           {{"summary.json", {{"format", "regeval-summary"}}}},
                           {"per_problem.csv", "summary.csv", "summary.json", "summary.md", "report.html", "trajectory.csv",
                            "recon.csv", "depth.csv"}};
  switch (kind) {
    case OutputFolder::dataset: return dataset;
    case OutputFolder::method: return method;
    case OutputFolder::journal: return journal;
    case OutputFolder::report: return report;
  }
  throw Error("check_output_folder: unknown output folder kind");
}

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// `name` matches `pattern` (its NNNNNN and PID placeholders above; every other character literally).
bool matches(std::string_view pattern, std::string_view name) {
  while (!pattern.empty()) {
    const bool index = pattern.starts_with("NNNNNN"), pid = !index && pattern.starts_with("PID");
    if (index || pid) {
      std::size_t digits = 0;
      while (digits < name.size() && is_digit(name[digits])) ++digits;
      if (digits < (index ? 6u : 1u)) return false;
      pattern.remove_prefix(index ? 6 : 3);
      name.remove_prefix(digits);
    } else {
      if (name.empty() || name.front() != pattern.front()) return false;
      pattern.remove_prefix(1);
      name.remove_prefix(1);
    }
  }
  return name.empty();
}

bool writes(const Kind& k, std::string_view relative, bool is_folder) {
  for (std::string_view pattern : k.files) {
    if (!is_folder) {
      if (matches(pattern, relative)) return true;
      continue;
    }
    for (std::size_t slash = pattern.find('/'); slash != std::string_view::npos; slash = pattern.find('/', slash + 1))
      if (matches(pattern.substr(0, slash), relative)) return true;
  }
  return false;
}

bool recognised(const fs::path& root, const Manifest& m) {
  const fs::path file = root / m.file;
  std::error_code ec;
  if (!fs::is_regular_file(fs::symlink_status(file, ec))) return false;
  std::ifstream in(file, std::ios::binary);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) return false;
  for (const auto& [key, value] : m.fields) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string() || it->get<std::string>() != value) return false;
  }
  return true;
}

// An entry as messages name it: under the folder as given, a folder with a trailing '/'.
std::string shown(const fs::path& folder, const std::string& relative, bool is_folder) {
  return (folder / relative).generic_string() + (is_folder ? "/" : "");
}

}  // namespace

bool output_folder_name(OutputFolder kind, std::string_view relative, bool is_folder) {
  return writes(kind_of(kind), relative, is_folder);
}

void check_output_folder(const fs::path& folder, OutputFolder kind, bool overwrite) {
  const Kind& k = kind_of(kind);
  const std::string name = folder.string();
  const fs::path root = folder.has_filename() ? folder : folder.parent_path();  // no trailing separator
  std::error_code ec;
  const fs::file_status status = fs::symlink_status(root, ec);
  if (status.type() == fs::file_type::not_found) return;
  if (ec) throw Error(name + ": cannot read: " + ec.message());
  if (!overwrite) throw Error(name + ": exists (use --overwrite to replace it)");
  const std::string refuse = name + ": --overwrite refuses to replace ";
  if (fs::is_symlink(status)) throw Error(refuse + "a symbolic link, not a folder " + k.tool + " wrote");
  if (!fs::is_directory(status)) throw Error(refuse + "a file, not a folder " + k.tool + " wrote");

  // The folder's own entries, by name; empty: nothing to lose. (An entry whose type cannot be
  // read counts as a file of no kind the tools write.)
  std::error_code entry_ec;
  std::vector<std::pair<std::string, fs::file_type>> top;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec))
    top.emplace_back(it->path().filename().string(), it->symlink_status(entry_ec).type());
  if (ec) throw Error(name + ": cannot read: " + ec.message());
  if (top.empty()) return;
  std::sort(top.begin(), top.end());

  if (std::none_of(k.manifests.begin(), k.manifests.end(), [&](const Manifest& m) { return recognised(root, m); })) {
    auto named = std::find_if(top.begin(), top.end(), [](const auto& e) { return e.second == fs::file_type::regular; });
    if (named == top.end()) named = top.begin();
    const std::string example = shown(folder, named->first, named->second == fs::file_type::directory);
    throw Error(refuse + "a folder " + k.tool + " did not write (it holds " + example + ")");
  }

  // The tool's folder: every entry must be one it writes. Foreign folders are named, not entered.
  std::vector<std::pair<std::string, bool>> foreign;  // relative name, is a folder
  fs::recursive_directory_iterator it(root, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const fs::file_status s = it->symlink_status(entry_ec);
    const std::string relative = it->path().lexically_relative(root).generic_string();
    const bool is_folder = fs::is_directory(s);
    if ((is_folder || fs::is_regular_file(s)) && writes(k, relative, is_folder)) continue;
    foreign.emplace_back(relative, is_folder);
    if (is_folder) it.disable_recursion_pending();
  }
  if (ec) throw Error(name + ": cannot read: " + ec.message());
  if (foreign.empty()) return;
  std::sort(foreign.begin(), foreign.end());
  std::string more;
  if (foreign.size() > 1) more = " (and " + std::to_string(foreign.size() - 1) + " more such entries)";
  throw Error(refuse + "it: it holds " + shown(folder, foreign.front().first, foreign.front().second) + ", which " + k.tool +
              " did not write" + more);
}

}  // namespace synthreg
