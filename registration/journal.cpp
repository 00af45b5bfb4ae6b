// The resume journal (journal.hpp).
#include "synthreg/registration/journal.hpp"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <optional>
#include <set>

#include "synthreg/file_write.hpp"
#include "synthreg/pose_io.hpp"

namespace fs = std::filesystem;

namespace synthreg::reg {

namespace {

std::string record_name(std::size_t index) {
  char name[32];
  std::snprintf(name, sizeof name, "%06zu.json", index);
  return name;
}

/// The double that `text` (written by exact_number) stands for, if it reads back to the same text.
std::optional<double> exact_value(const nlohmann::json& j) {
  if (!j.is_string()) return std::nullopt;
  const std::string text = j.get<std::string>();
  double x = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), x);
  if (ec != std::errc() || end != text.data() + text.size() || exact_number(x) != text) return std::nullopt;
  return x;
}

std::string record_json(std::size_t index, const Estimate& e, const std::vector<IterationRecord>& iterations) {
  nlohmann::json T = nlohmann::json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) T.push_back(exact_number(e.T_target_source(r, c)));
  nlohmann::json its = nlohmann::json::array();
  for (const IterationRecord& it : iterations) its.push_back({it.iteration, exact_number(it.rmse), exact_number(it.fitness)});
  const nlohmann::json j = {{"index", index},      {"id", e.id},         {"status", status_name(e.status)},    {"runtime_s", exact_number(e.runtime_s)},
                            {"T_target_source", T}, {"reason", e.reason}, {"iterations", its}};
  return j.dump() + "\n";
}

}  // namespace

nlohmann::json run_key(const nlohmann::json& meta, bool multiview, bool refine_depth) {
  nlohmann::json k = nlohmann::json::object();
  for (const char* f : {"name", "version", "tool", "parameters", "preprocess", "needs", "dataset", "problems", "problem_count", "timeout_s"})
    k[f] = meta.contains(f) ? meta[f] : nlohmann::json();
  // The identity's own hashes of dataset.json and problems.csv are in the key already (the
  // caller adds them); leaving it out keeps runs journaled before it was recorded resumable.
  if (k["dataset"].is_object()) k["dataset"].erase("identity");
  if (meta.contains("shard")) k["shard"] = meta["shard"];  // --shard I/N: only in sharded runs' keys
  k["multiview"] = multiview;
  k["refine_depth"] = refine_depth;
  return k;
}

std::string run_key_differences(const nlohmann::json& a, const nlohmann::json& b) {
  std::set<std::string> keys;
  for (const auto& [k, v] : a.items()) keys.insert(k);
  for (const auto& [k, v] : b.items()) keys.insert(k);
  std::string out;
  for (const std::string& k : keys) {
    const nlohmann::json va = a.contains(k) ? a[k] : nlohmann::json(), vb = b.contains(k) ? b[k] : nlohmann::json();
    if (va != vb) out += (out.empty() ? "" : ", ") + k;
  }
  return out.empty() ? "format" : out;
}

nlohmann::json Journal::key() const {
  std::ifstream in(dir_ / "run.json", std::ios::binary);
  if (!in) return nullptr;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("format") != "regrun-journal" || j.at("format_version") != kVersion) return nullptr;
    return j.at("run");
  } catch (const std::exception&) {
    return nullptr;
  }
}

std::size_t Journal::records() const {
  std::size_t n = 0;
  std::error_code ec;
  for (fs::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string f = it->path().filename().string();
    n += f != "run.json" && f[0] != '.' && it->path().extension() == ".json";
  }
  return n;
}

void Journal::start(const nlohmann::json& key) const {
  fs::remove_all(dir_);
  fs::create_directories(dir_);
  try {
    const nlohmann::json run = {{"format", "regrun-journal"}, {"format_version", kVersion}, {"run", key}};
    write_file_atomic(dir_ / "run.json", run.dump(2) + "\n");
  } catch (...) {
    std::error_code ec;  // a journal without its run.json could not be resumed: none at all
    fs::remove_all(dir_, ec);
    fs::remove(dir_.parent_path(), ec);
    throw;
  }
}

void Journal::remove_partial_writes() const {
  std::error_code ec;
  for (fs::directory_iterator it(dir_, ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string()[0] == '.') fs::remove(it->path(), ec);
}

void Journal::write(std::size_t index, const Estimate& estimate, const std::vector<IterationRecord>& iterations) const {
  write_file_atomic(dir_ / record_name(index), record_json(index, estimate, iterations));
}

bool Journal::read(std::size_t index, std::uint64_t id, Estimate& e, std::vector<IterationRecord>& iterations) const {
  std::ifstream in(dir_ / record_name(index), std::ios::binary);
  if (!in) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    if (j.at("index").get<std::size_t>() != index || j.at("id").get<std::uint64_t>() != id) return false;
    Estimate out;
    out.id = id;
    const std::optional<EstimateStatus> status = parse_status(j.at("status").get<std::string>());
    if (!status) return false;
    out.status = *status;
    out.reason = j.at("reason").get<std::string>();
    const auto runtime = exact_value(j.at("runtime_s"));
    const nlohmann::json& T = j.at("T_target_source");
    if (!runtime || !T.is_array() || T.size() != 12) return false;
    out.runtime_s = *runtime;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        const auto v = exact_value(T[static_cast<std::size_t>(4 * r + c)]);
        if (!v) return false;
        out.T_target_source(r, c) = *v;
      }
    std::vector<IterationRecord> its;
    for (const nlohmann::json& row : j.at("iterations")) {
      const auto rmse = exact_value(row.at(1)), fitness = exact_value(row.at(2));
      if (!rmse || !fitness) return false;
      its.push_back({id, row.at(0).get<int>(), *rmse, *fitness});
    }
    e = std::move(out);
    iterations = std::move(its);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace synthreg::reg
