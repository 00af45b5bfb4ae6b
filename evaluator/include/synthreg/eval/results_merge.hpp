#pragma once
// `regeval merge`: the results folders of `regrun --shard I/N` runs back into one results folder
// (docs/cluster.md). Per method, estimates.csv and iterations.csv get their rows back in the
// order of the whole run's problem list (shard I ran positions p % N == I, so position p is row
// p / N of shard p % N), and method.json loses its "shard" record and counts every problem: the
// merged folder is byte-identical to an unsharded regrun's, except runtime_s, and scores the same
// but for the runtime statistics.
#include <filesystem>
#include <string>
#include <vector>

namespace synthreg::eval {

struct MergeResultsOptions {
  std::filesystem::path output;  ///< results folder; <output>/<method>/ per method
  bool overwrite = false;        ///< replace existing method folders
};

/// Merges; returns the merged method names. Throws synthreg::Error naming the folder and the
/// reason (nothing written) when the folders are not the complete shards of one run: a folder
/// without method folders, a method missing from a shard, a method.json without "shard", other
/// settings (the differing fields are named), a different shard count, a shard given twice, a
/// missing shard (at most 20 listed), a row count that does not fit the slicing, a problem id
/// twice, shards of different datasets (shard.dataset_json_sha256 / problems_csv_sha256), or an
/// output that is a shard or whose method folders are or hold one. Every method folder is first
/// written into a hidden temporary sibling (interruptible: synthreg::Interrupted), then all are
/// renamed into place; a failed rename restores the folders already replaced.
std::vector<std::string> merge_shard_results(const std::vector<std::filesystem::path>& shards, const MergeResultsOptions& options);

}  // namespace synthreg::eval
