#pragma once
// Readers for the other result formats regeval accepts (docs/evaluation.md "Inputs"), all
// tolerant in the sense of docs/evaluation.md: a broken entry becomes an issue or an invalid_output
// row with its reason. estimates.csv and iterations.csv are read by synthreg/results_io.hpp.
#include <optional>
#include <set>

#include "synthreg/dataset_identity.hpp"
#include "synthreg/shard.hpp"
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "synthreg/geometry.hpp"
#include "synthreg/results_io.hpp"

namespace synthreg::eval {

/// One entry of a 3DMatch / Redwood registration .log: header "i j N", then T (4×4) that maps
/// fragment j into fragment i — in our terms source = j, target = i, T = T_target_source.
struct LogPairEntry {
  std::size_t i = 0, j = 0;
  Mat4d T = Mat4d::Identity();
  bool valid = true;
  std::string reason;
  std::size_t line = 0;
};
struct LogPairFile {
  std::vector<LogPairEntry> entries;
  std::vector<ReadIssue> issues;
};
[[nodiscard]] LogPairFile read_pairwise_log(const std::filesystem::path& path);

/// One row of a Fontana et al. `*_result.txt`: `id;initial_error;final_error;transformation;status_code`,
/// transformation = 16 numbers, row-major, separated by any run of spaces: the correction
/// applied after the initial misplacement.
struct FontanaRow {
  std::uint64_t id = 0;
  Mat4d T_correction = Mat4d::Identity();
  EstimateStatus status = EstimateStatus::ok;  ///< ok | oom | failed (runtime_error) | invalid_output
  std::string reason;
  std::size_t line = 0;
};
struct FontanaFile {
  std::vector<FontanaRow> rows;
  std::vector<ReadIssue> issues;
};
[[nodiscard]] FontanaFile read_fontana_results(const std::filesystem::path& path);

/// A camera-to-world trajectory indexed by view: TUM (timestamp = view index), KITTI
/// (12 numbers per line, line k = view k) or Redwood .log (entry k = view k). The format is
/// told by the extension (.log) or the column count (8 TUM, 12 KITTI). Views the file does not
/// list are std::nullopt. Throws synthreg::Error naming the file and line.
[[nodiscard]] std::vector<std::optional<Mat4d>> read_trajectory(const std::filesystem::path& path, std::size_t views);

/// method.json: what regeval uses of it.
struct MethodInfo {
  std::string name, version;
  std::filesystem::path dataset;      ///< resolved against the method folder; empty if not given
  std::string dataset_sha256;         ///< sha256 of the dataset's dataset.json, if given
  double depth_scale = 0;             ///< PNG units per metre of depth/*.png, 0 = the dataset's
  std::optional<DatasetIdentity> identity;  ///< dataset.identity: the hashes regrun recorded
  std::set<std::uint64_t> selection;  ///< `problems`: the ids regrun was asked for; empty = all
  std::optional<Shard> shard;         ///< `shard`: the slice of the selection this folder holds
};
/// Throws synthreg::Error naming the file and field.
[[nodiscard]] MethodInfo read_method_json(const std::filesystem::path& path);

/// pairs.csv: overlap of every ordered pair (source, target).
[[nodiscard]] std::map<std::pair<std::size_t, std::size_t>, double> read_pair_overlaps(const std::filesystem::path& path);

}  // namespace synthreg::eval
