#pragma once
// regrun's resume journal (docs/regrun.md "Interruption and resume"):
// <output>/.partial/<method>/run.json names the run (run_key: everything that decides its
// results); <output>/.partial/<method>/NNNNNN.json is problem NNNNNN's (its position in the run's
// problem list) estimate and iterations, written atomically when it finishes. Numbers are stored
// as exact_number text, which reads back to the same double, so a resumed run writes the same
// bytes as an uninterrupted one.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "synthreg/results_io.hpp"

namespace synthreg::reg {

/// The fields of a method.json that decide a method's results (what --resume must find unchanged):
/// name, version, tool, parameters, preprocess, needs, dataset, problems, problem_count,
/// timeout_s and shard, plus whether the run merges views and refines depth.
[[nodiscard]] nlohmann::json run_key(const nlohmann::json& method_json, bool multiview, bool refine_depth);

/// "parameters, dataset": the top-level fields in which two run keys differ ("format" if none).
[[nodiscard]] std::string run_key_differences(const nlohmann::json& a, const nlohmann::json& b);

class Journal {
 public:
  static constexpr int kVersion = 1;
  /// The journal of one method: the folder <output>/.partial/<method>.
  explicit Journal(std::filesystem::path dir) : dir_(std::move(dir)) {}
  [[nodiscard]] const std::filesystem::path& dir() const { return dir_; }
  /// The run key recorded in run.json; null if there is none or it cannot be read.
  [[nodiscard]] nlohmann::json key() const;
  /// How many problems the journal holds (NNNNNN.json files).
  [[nodiscard]] std::size_t records() const;
  /// Starts an empty journal of the run `key` (an old journal in its place is removed). If
  /// run.json cannot be written, no journal is left (and .partial/ is removed if empty).
  void start(const nlohmann::json& key) const;
  /// Removes what an interrupted write left half-done (dot files), before a resumed run.
  void remove_partial_writes() const;
  /// Records problem `index`'s estimate and iterations (atomically).
  void write(std::size_t index, const Estimate& estimate, const std::vector<IterationRecord>& iterations) const;
  /// Problem `index`'s record: false (it is run again) if it is missing, broken or not problem `id`'s.
  [[nodiscard]] bool read(std::size_t index, std::uint64_t id, Estimate& estimate, std::vector<IterationRecord>& iterations) const;

 private:
  std::filesystem::path dir_;
};

}  // namespace synthreg::reg
