#pragma once
// Checked whole-file writes: every write(2) and the final close(2) are checked, so a full disk
// (ENOSPC), a file-size limit (EFBIG) or an I/O error is an error naming the file and the
// reason, never a silently truncated file. (std::ofstream only reports a failed final flush if
// the caller checks the stream after close(); files under its buffer size are written there.)
#include <filesystem>
#include <string_view>

namespace synthreg {

/// Writes `bytes` to `path` (created or truncated). Throws synthreg::Error
/// "<path>: write failed: <reason>" (e.g. "No space left on device") and removes the partial file.
void write_file_checked(const std::filesystem::path& path, std::string_view bytes);

/// As write_file_checked, into a hidden sibling "<path>.tmp-<pid>" renamed over `path` at the end:
/// a reader (or a later run) sees the previous file, the whole new one, or none. Protects against
/// the process dying (signals, crashes), not against power loss (no fsync).
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

}  // namespace synthreg
