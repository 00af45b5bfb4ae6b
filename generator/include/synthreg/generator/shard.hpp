#pragma once
// Shard folders and their merge (docs/cluster.md, docs/dataset_format.md "shard.json").
// `synthgen --shard I/N` writes the views i with i % N == I, their files exactly as a whole run
// writes them, and shard.json; `merge_shards` checks that the folders are the N shards of one
// run, copies the view files and writes pairs.csv, problems.csv and the manifest with the same
// code as a whole run, from the stored exact depth (gt/depth, float32 EXR: lossless). The merged
// dataset is byte-identical to a one-machine run of the same command.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "synthreg/generator/generate.hpp"

namespace synthreg {

inline constexpr const char* kShardManifestFile = "shard.json";
inline constexpr const char* kShardProblemsFile = "problems_from.csv";  ///< a copy of --problems-from
/// Scan shards only: exact/NNNNNN.f32, the view's exact world points as raw little-endian float32
/// x y z triples (the overlap pass's input, bit for bit); not copied into the dataset.
inline constexpr const char* kShardExactFolder = "exact";
inline constexpr int kShardFormatVersion = 1;
/// A shard of a dataset that an older merge would assemble wrong (a lens: format 2; the optional
/// view files of --undistort or a colour camera other than ideal) is shard format 2; this build
/// reads both.
inline constexpr int kShardFormatVersionMax = 2;

/// shard.json.
struct ShardManifest {
  std::size_t index = 0, count = 1;
  std::size_t dataset_views = 0;        ///< views of the whole dataset
  nlohmann::json manifest;              ///< dataset.json of the whole run without "problems" and "views"
  nlohmann::json problem_spec;          ///< the ProblemSpec, every field
  nlohmann::json views;                 ///< this shard's dataset.json "views" entries, index order
  std::string problems_from_sha256;     ///< of problems_from.csv, empty without --problems-from
  /// Scan shards: {"per_sensor": n (cross-source; else 0), "views": [{index, exact_points,
  /// angular_spacing, centroid_sensor}]}; null for image shards.
  nlohmann::json scan;
  /// SHA-256 over the settings (manifest, problem_spec, problems_from_sha256, dataset_views):
  /// equal for every shard of one run, different when any setting or the seed differs.
  [[nodiscard]] std::string fingerprint() const;
};

void write_shard_manifest(const std::filesystem::path& dir, const ShardManifest& shard);
/// Throws synthreg::Error naming the folder when it is not a shard folder or shard.json is broken.
[[nodiscard]] ShardManifest read_shard_manifest(const std::filesystem::path& dir);

struct MergeOptions {
  std::filesystem::path output;
  bool overwrite = false;
  int threads = 0;  ///< the overlap pass; never changes the output
};

/// Assembles the N shard folders of one run into a dataset at options.output, atomically (temp
/// sibling + rename; interruptible like generate_dataset). Refuses (synthreg::Error naming the
/// folder and the reason, nothing written) a folder that is not a shard, shards of different
/// settings or shard counts, a shard given twice and a missing shard; and, naming the shard.json
/// and the key, an entry synthgen does not write: a view file name other than the view's own
/// (view_file), a dataset_views other than the entries held, a malformed pose or setting, a
/// problems_from.csv of another SHA-256, a depth EXR or exact-points file of another size.
/// The output may not be a shard or hold one (symlinks resolved).
GenerateSummary merge_shards(const std::vector<std::filesystem::path>& shards, const MergeOptions& options);

}  // namespace synthreg
