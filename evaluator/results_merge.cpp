#include "synthreg/eval/results_merge.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/output_folder.hpp"
#include "synthreg/shard.hpp"

namespace synthreg::eval {

namespace fs = std::filesystem;

namespace {

// What regrun writes per method in a shard run; anything else (trajectory.txt, fused.ply,
// depth/) comes only from unsharded runs and is refused.
const std::set<std::string> kShardFiles = {"estimates.csv", "iterations.csv", "method.json"};

std::string read_all(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A CSV split into its head (comment lines and the header row) and its data rows, each row
// with its id (the first field). Lines are kept as written, so the merge changes no byte.
struct CsvLines {
  std::string head;
  std::vector<std::string> rows;
  std::vector<std::string> ids;
};

CsvLines split_csv(const fs::path& path) {
  CsvLines out;
  std::istringstream in(read_all(path));
  bool header_seen = false;
  for (std::string line; std::getline(in, line);) {
    if (!header_seen) {
      out.head += line + "\n";
      if (!line.empty() && line[0] != '#') header_seen = true;
      continue;
    }
    out.ids.push_back(line.substr(0, line.find(',')));
    out.rows.push_back(line);
  }
  return out;
}

std::vector<std::string> method_folders(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir.string() + ": not a folder");
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_directory() || name.empty() || name[0] == '.' || name == "report") continue;
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  if (names.empty()) throw Error(dir.string() + ": no method folders (expected the output of regrun --shard I/N)");
  return names;
}

// "parameters, shard.dataset_json_sha256": the differing fields, the shard record's by name.
std::string differing_fields(const nlohmann::json& a, const nlohmann::json& b, const std::string& prefix = "") {
  std::set<std::string> keys;
  for (const auto& [k, v] : a.items()) keys.insert(k);
  for (const auto& [k, v] : b.items()) keys.insert(k);
  std::string out;
  for (const std::string& k : keys) {
    if (a.contains(k) && b.contains(k) && a[k] == b[k]) continue;
    const std::string inner = k == "shard" && a.contains(k) && b.contains(k) && a[k].is_object() && b[k].is_object()
                                  ? differing_fields(a[k], b[k], prefix + k + ".")
                                  : prefix + k;
    out += (out.empty() ? "" : ", ") + inner;
  }
  return out;
}




// One method folder of one shard.
struct ShardMethod {
  fs::path dir;
  nlohmann::json meta;
  std::size_t index = 0, count = 0, of_problems = 0;
  CsvLines estimates, iterations;
};

ShardMethod read_shard_method(const fs::path& dir) {
  ShardMethod m;
  m.dir = dir;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name[0] != '.' && !kShardFiles.count(name))
      throw Error(dir.string() + ": holds " + name + ", which regrun --shard does not write (--multiview / --refine-depth runs cannot be merged)");
  }
  const fs::path meta_file = dir / "method.json";
  try {
    m.meta = nlohmann::json::parse(read_all(meta_file));
  } catch (const nlohmann::json::exception& e) {
    throw Error(meta_file.string() + ": not valid JSON: " + e.what());
  }
  if (!m.meta.is_object() || !m.meta.contains("shard"))
    throw Error(meta_file.string() + ": not a shard's results (no \"shard\": run regrun --shard I/N)");
  try {
    const nlohmann::json& shard = m.meta.at("shard");
    for (const char* key : {"index", "count", "of_problems"})
      if (!shard.at(key).is_number_unsigned() && !(shard.at(key).is_number_integer() && shard.at(key).get<std::int64_t>() >= 0))
        throw Error(meta_file.string() + ": shard." + key + " is " + shard.at(key).dump() + ", not a non-negative integer");
    m.index = shard.at("index").get<std::size_t>();
    m.count = shard.at("count").get<std::size_t>();
    m.of_problems = shard.at("of_problems").get<std::size_t>();
    // The dataset the shard ran on: shards of one run ran on the same dataset.json and problems.csv.
    for (const char* key : {"dataset_json_sha256", "problems_csv_sha256"})
      if (!shard.at(key).is_string())
        throw Error(meta_file.string() + ": shard." + key + " is not a string");
  } catch (const nlohmann::json::exception& e) {
    throw Error(meta_file.string() + ": shard: " + e.what());
  }
  if (m.count == 0 || m.index >= m.count) throw Error(meta_file.string() + ": shard " + m.meta["shard"].dump() + " is out of range");
  m.estimates = split_csv(dir / "estimates.csv");
  if (fs::exists(dir / "iterations.csv")) m.iterations = split_csv(dir / "iterations.csv");
  // Shard I of N over M problems ran the positions I, I + N, ...: ceil((M - I) / N) of them.
  const std::size_t expected = m.of_problems > m.index ? (m.of_problems - m.index + m.count - 1) / m.count : 0;
  if (m.estimates.rows.size() != expected)
    throw Error((dir / "estimates.csv").string() + ": " + std::to_string(m.estimates.rows.size()) + " rows, but shard " +
                std::to_string(m.index) + "/" + std::to_string(m.count) + " of " + std::to_string(m.of_problems) + " problems has " +
                std::to_string(expected));
  // A problem's iteration rows are found by its id: two estimates of one id cannot be told apart.
  std::map<std::string, std::size_t> rows_of_id;
  for (std::size_t r = 0; r < m.estimates.ids.size(); ++r)
    if (const auto [it, fresh] = rows_of_id.emplace(m.estimates.ids[r], r); !fresh)
      throw Error((dir / "estimates.csv").string() + ": problem id " + m.estimates.ids[r] + " appears twice (data rows " +
                  std::to_string(it->second + 1) + " and " + std::to_string(r + 1) + ")");
  return m;
}

// The settings that must agree between shards: method.json without the shard's own fields.
nlohmann::json settings(const nlohmann::json& meta) {
  nlohmann::json s = meta;
  s.erase("problem_count");
  s["shard"].erase("index");
  return s;
}

// A hidden sibling of `dir`. (Built with append: GCC 12 warns falsely, -Wrestrict, on chained
// `"." + string + ...`.)
fs::path hidden_sibling(const fs::path& dir, const char* tag) {
  std::string name = ".";
  name.append(dir.filename().string()).append(tag).append(std::to_string(::getpid()));
  return dir.parent_path() / name;
}

// Every method folder is written into its hidden temporary sibling (staged) before any is renamed
// into place, and a failed rename puts back what was moved: the output holds the previous
// folders or all the new ones, and no temporary folder (as synthgen's move_into_place).
class StagedFolders {
 public:
  ~StagedFolders() {
    std::error_code ec;
    for (const Folder& f : folders_) fs::remove_all(f.tmp, ec);
  }
  void stage(const fs::path& final_dir, const std::map<std::string, std::string>& files) {
    Folder f{final_dir, hidden_sibling(final_dir, ".tmp-"), hidden_sibling(final_dir, ".old-")};
    std::error_code ec;
    fs::remove_all(f.tmp, ec);
    folders_.push_back(f);
    fs::create_directories(f.tmp, ec);
    if (ec) throw Error(f.tmp.string() + ": cannot create folder: " + ec.message());
    for (const auto& [name, bytes] : files) {
      check_interrupted();
      write_file_checked(f.tmp / name, bytes);
    }
  }
  /// Renames every staged folder into place; an existing one is set aside until all are in place.
  void commit() {
    std::size_t done = 0;
    std::vector<char> set_aside(folders_.size(), 0);
    std::error_code ec;
    for (; done < folders_.size(); ++done) {
      const Folder& f = folders_[done];
      std::string failure;
      if (fs::exists(f.final_dir, ec)) {
        fs::rename(f.final_dir, f.old, ec);
        if (ec) failure = "cannot set the existing folder aside as " + f.old.string() + ": " + ec.message();
        else set_aside[done] = 1;
      }
      if (failure.empty()) {
        fs::rename(f.tmp, f.final_dir, ec);
        if (ec) failure = "cannot move the merged folder into place: " + ec.message();
      }
      if (!failure.empty()) {
        // Back to the previous state: this folder's and every earlier one's.
        std::error_code ignored;
        for (std::size_t j = done + 1; j-- > 0;) {
          const Folder& g = folders_[j];
          if (j < done) fs::rename(g.final_dir, g.tmp, ignored);
          if (set_aside[j]) fs::rename(g.old, g.final_dir, ignored);
        }
        throw Error(f.final_dir.string() + ": " + failure + " (no method folder was changed)");
      }
    }
    for (std::size_t j = 0; j < folders_.size(); ++j)
      if (set_aside[j]) fs::remove_all(folders_[j].old, ec);
  }

 private:
  struct Folder {
    fs::path final_dir, tmp, old;
  };
  std::vector<Folder> folders_;
};

}  // namespace

std::vector<std::string> merge_shard_results(const std::vector<fs::path>& shards, const MergeResultsOptions& options) {
  if (shards.empty()) throw Error("no shard results folders given");
  if (options.output.empty()) throw Error("no output folder given (-o)");
  const std::vector<std::string> methods = method_folders(shards[0]);
  for (std::size_t k = 1; k < shards.size(); ++k)
    if (method_folders(shards[k]) != methods)
      throw Error(shards[k].string() + ": holds other methods than " + shards[0].string() + " (every shard must run the same --methods)");
  fs::path out = fs::absolute(options.output).lexically_normal();
  while (!out.has_filename() && out.has_relative_path()) out = out.parent_path();
  // The output is no shard, and the method folders it replaces hold none (--overwrite would delete it).
  const fs::path resolved_out = resolved_folder(out);
  for (const fs::path& s : shards) {
    const fs::path shard = resolved_folder(s);
    if (shard == resolved_out) throw Error(out.string() + ": the output folder is one of the shards (" + s.string() + ")");
    for (const std::string& m : methods)
      if (is_same_or_inside(shard, resolved_folder(out / m)))
        throw Error((out / m).string() + ": this output method folder is, or holds, the shard " + s.string());
  }

  // Everything is read and checked before anything is written.
  std::vector<std::map<std::string, std::string>> merged(methods.size());
  for (std::size_t mi = 0; mi < methods.size(); ++mi) {
    std::vector<ShardMethod> parts;
    for (const fs::path& s : shards) parts.push_back(read_shard_method(s / methods[mi]));
    const ShardMethod& first = parts[0];
    std::map<std::size_t, std::size_t> by_index;
    for (std::size_t k = 0; k < parts.size(); ++k) {
      const ShardMethod& p = parts[k];
      if (p.count != first.count)
        throw Error(p.dir.string() + ": shard " + std::to_string(p.index) + " of " + std::to_string(p.count) + ", but " +
                    first.dir.string() + " is a shard of " + std::to_string(first.count));
      if (settings(p.meta) != settings(first.meta))
        throw Error(p.dir.string() + ": run with other settings than " + first.dir.string() + " (differs in: " +
                    differing_fields(settings(first.meta), settings(p.meta)) + ")");
      if (p.estimates.head != first.estimates.head || p.iterations.head != first.iterations.head)
        throw Error(p.dir.string() + ": its CSV headers differ from " + first.dir.string() + "'s");
      if (const auto [it, fresh] = by_index.emplace(p.index, k); !fresh)
        throw Error(p.dir.string() + ": shard " + std::to_string(p.index) + "/" + std::to_string(p.count) + " is given twice (also " +
                    parts[it->second].dir.string() + ")");
    }
    if (by_index.size() != first.count)
      throw Error(methods[mi] + ": incomplete set: missing shard(s) " + missing_shard_list(by_index, first.count) + " of " +
                  std::to_string(first.count) + " (" + std::to_string(first.count) + " shards expected, " +
                  std::to_string(parts.size()) + " given)");

    // Position p of the whole run is row p / N of shard p % N; a problem's iteration rows
    // follow its estimate in the same order (consecutive rows with its id).
    std::string estimates = first.estimates.head, iterations = first.iterations.head;
    std::vector<std::size_t> cursor(parts.size(), 0);
    std::set<std::string> ids;
    for (std::size_t p = 0; p < first.of_problems; ++p) {
      check_interrupted();
      const std::size_t k = by_index.at(p % first.count);
      const ShardMethod& s = parts[k];
      const std::size_t row = p / first.count;
      if (!ids.insert(s.estimates.ids[row]).second)
        throw Error((s.dir / "estimates.csv").string() + ": problem id " + s.estimates.ids[row] + " is also another shard's");
      estimates += s.estimates.rows[row] + "\n";
      while (cursor[k] < s.iterations.rows.size() && s.iterations.ids[cursor[k]] == s.estimates.ids[row])
        iterations += s.iterations.rows[cursor[k]++] + "\n";
    }
    for (std::size_t k = 0; k < parts.size(); ++k)
      if (cursor[k] != parts[k].iterations.rows.size())
        throw Error((parts[k].dir / "iterations.csv").string() + ": row " + std::to_string(cursor[k] + 1) +
                    " does not follow the problem order of estimates.csv");
    nlohmann::json meta = first.meta;
    meta.erase("shard");
    meta["problem_count"] = first.of_problems;
    merged[mi]["estimates.csv"] = estimates;
    if (fs::exists(first.dir / "iterations.csv")) merged[mi]["iterations.csv"] = iterations;
    merged[mi]["method.json"] = meta.dump(2) + "\n";  // as regrun writes it
  }

  for (std::size_t mi = 0; mi < methods.size(); ++mi) check_output_folder(out / methods[mi], OutputFolder::method, options.overwrite);
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw Error(out.string() + ": cannot create folder: " + ec.message());
  StagedFolders staged;
  for (std::size_t mi = 0; mi < methods.size(); ++mi) staged.stage(out / methods[mi], merged[mi]);
  check_interrupted();  // the last safe point: after the renames the folders are complete
  staged.commit();
  return methods;
}

}  // namespace synthreg::eval
