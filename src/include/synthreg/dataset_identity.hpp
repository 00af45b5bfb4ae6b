#pragma once
// A dataset's identity: the SHA-256 of every file its scores depend on (dataset.json,
// problems.csv, pairs.csv and each view's exact truth: gt/depth/*.exr, or scan/*.ply with their
// exact ranges), keyed by the path inside the dataset. regrun records it in method.json, so that
// regeval scores results against any copy or move of the dataset that has the same identity,
// and names the first file that differs when it has not (docs/evaluation.md).
#include <map>
#include <nlohmann/json.hpp>
#include <string>

#include "synthreg/dataset.hpp"

namespace synthreg {

struct DatasetIdentity {
  std::map<std::string, std::string> sha256;  ///< path inside the dataset ('/'-separated) → hex digest

  [[nodiscard]] nlohmann::json to_json() const;
  /// Throws synthreg::Error naming `where` when `j` is not an object of path → 64-hex-digit strings.
  [[nodiscard]] static DatasetIdentity from_json(const nlohmann::json& j, const std::string& where);
  /// The first file (in path order) that one has and the other lacks or hashes differently;
  /// empty when they are the same.
  [[nodiscard]] std::string first_difference(const DatasetIdentity& other) const;
};

/// Hashes the files of an opened dataset (a missing problems.csv or pairs.csv is left out).
[[nodiscard]] DatasetIdentity dataset_identity(const Dataset& dataset);

}  // namespace synthreg
