#include "synthreg/dataset_identity.hpp"

#include <filesystem>

#include "synthreg/error.hpp"
#include "synthreg/sha256.hpp"

namespace synthreg {
namespace fs = std::filesystem;

namespace {

bool is_hex_digest(const std::string& s) {
  return s.size() == 64 && s.find_first_not_of("0123456789abcdef") == std::string::npos;
}

}  // namespace

nlohmann::json DatasetIdentity::to_json() const { return nlohmann::json(sha256); }

DatasetIdentity DatasetIdentity::from_json(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw Error(where + ": must be an object of file → sha256");
  DatasetIdentity id;
  for (const auto& [file, digest] : j.items()) {
    if (!digest.is_string() || !is_hex_digest(digest.get<std::string>()))
      throw Error(where + ": '" + file + "' is not a SHA-256 digest (64 lower-case hex digits)");
    id.sha256[file] = digest.get<std::string>();
  }
  return id;
}

std::string DatasetIdentity::first_difference(const DatasetIdentity& other) const {
  auto a = sha256.begin(), b = other.sha256.begin();
  while (a != sha256.end() || b != other.sha256.end()) {
    if (b == other.sha256.end() || (a != sha256.end() && a->first < b->first)) return a->first;
    if (a == sha256.end() || b->first < a->first) return b->first;
    if (a->second != b->second) return a->first;
    ++a, ++b;
  }
  return {};
}

DatasetIdentity dataset_identity(const Dataset& dataset) {
  DatasetIdentity id;
  const auto add = [&](const fs::path& file) {
    if (file.empty()) return;
    const fs::path inside = file.lexically_proximate(dataset.root);
    id.sha256[inside.generic_string()] = sha256_file(file);
  };
  add(dataset.root / "dataset.json");
  for (const char* optional : {"problems.csv", "pairs.csv"})
    if (fs::exists(dataset.root / optional)) add(dataset.root / optional);
  for (const DatasetView& v : dataset.views) {
    add(v.gt_depth);
    add(v.scan);
  }
  return id;
}

}  // namespace synthreg
