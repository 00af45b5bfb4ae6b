#pragma once
// Replacing an output folder (--overwrite). A tool replaces only a folder that is empty or that it
// wrote itself and that holds nothing but the names it writes, so that a typo in -o (a home
// folder, a project root) or a note a user put into a dataset is never deleted. What each tool
// writes is one table in output_folder.cpp; docs/dataset_format.md, docs/regrun.md and
// docs/evaluation.md list the same names.
#include <filesystem>
#include <string_view>

namespace synthreg {

/// The folders the tools write as a whole (and replace with --overwrite), each recognised by its
/// manifest.
enum class OutputFolder {
  dataset,  ///< synthgen, synthgen merge: a dataset (dataset.json: "format": "synthreg-dataset",
            ///< "tool": "synthgen") or a shard folder (shard.json: "format": "synthreg-shard")
  method,   ///< regrun, regeval merge: results/<method>/ (method.json: "tool": "regrun")
  journal,  ///< regrun: results/.partial/<method>/ (run.json: "format": "regrun-journal")
  report,   ///< regeval: the report folder (summary.json: "format": "regeval-summary")
};

/// Whether a tool may write its output of `kind` at `folder`, replacing what is there. Returns
/// when nothing is there; when something is there and not `overwrite`, throws synthreg::Error
/// "<folder>: exists (use --overwrite to replace it)". With `overwrite` it returns for an empty
/// folder, and for a folder holding a manifest of `kind` and nothing but names the tool writes
/// (output_folder_name). Anything else is synthreg::Error naming `folder` and an entry the
/// replacement would destroy:
/// - not the tool's folder: "<folder>: --overwrite refuses to replace a folder synthgen did not
///   write (it holds <folder>/thesis.tex)" (the first entry by name, a file if there is one);
/// - the tool's folder with something else in it: "<folder>: --overwrite refuses to replace it: it
///   holds <folder>/notes.txt, which synthgen did not write" (the first such entry by name, and
///   how many more there are);
/// - a file or a symbolic link where the folder would go.
/// Only reads: entries are named without descending into folders the tool does not write. The
/// tools call it before they start and again just before the rename that replaces the folder.
void check_output_folder(const std::filesystem::path& folder, OutputFolder kind, bool overwrite);

/// Whether the tool writing `kind` writes `relative` (generic form, '/'-separated, relative to
/// the folder): a regular file when `is_folder` is false, else a folder.
[[nodiscard]] bool output_folder_name(OutputFolder kind, std::string_view relative, bool is_folder);

}  // namespace synthreg
