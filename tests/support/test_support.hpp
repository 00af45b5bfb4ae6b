#pragma once
// Helpers shared by the tests: temporary folders and small procedural scenes.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "synthreg/scene.hpp"

namespace synthreg::test {

/// A fresh empty folder under the system temp dir, removed when the object dies.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

using Bytes = std::vector<std::uint8_t>;
/// Standard base64 (RFC 4648) with padding, for data URIs.
[[nodiscard]] std::string base64(const Bytes& data);
[[nodiscard]] Bytes read_bytes(const std::filesystem::path& path);
/// The whole file as a string (binary mode); empty if it cannot be read.
[[nodiscard]] std::string read_text(const std::filesystem::path& path);
/// A results/<method>/estimates.csv without its runtime_s column, the one field that may differ
/// between two runs of the same problems (docs/regrun.md; regrun's determinism and --resume tests).
[[nodiscard]] std::string without_runtime(const std::filesystem::path& estimates_csv);
/// The message of the synthreg::Error that `f` throws; empty if it throws none.
[[nodiscard]] std::string error_of(const std::function<void()>& f);
/// Writes `text` byte for byte (binary mode).
void write_text(const std::filesystem::path& path, const std::string& text);

/// Every regular file under `root` (hidden ones included) as sorted relative paths.
[[nodiscard]] std::vector<std::string> files_under(const std::filesystem::path& root);

/// The exit code of a command line (-1 if it did not exit normally) and its output.
struct RunResult {
  int code = -1;
  std::string out;  ///< stdout and stderr, interleaved
};
/// Runs `command_line` through the shell with stdout and stderr redirected into `log`.
[[nodiscard]] RunResult run_command(const std::string& command_line, const std::filesystem::path& log);
/// Runs `command_line` through the shell as is; its exit code, -1 if it did not exit normally.
[[nodiscard]] int run_status(const std::string& command_line);

/// One row of a CSV file with a header line: column name → cell.
using CsvRow = std::map<std::string, std::string>;
/// The rows of a CSV file whose first non-comment line is the header ('#' lines and empty lines
/// skipped; a trailing comma is an empty last cell). Empty if the file cannot be read.
[[nodiscard]] std::vector<CsvRow> read_csv(const std::filesystem::path& path);

/// Expects load_scene(path) to throw synthreg::Error whose message names the file and holds `fragment`.
void expect_load_error(const std::filesystem::path& path, const std::string& fragment, const LoadOptions& options = {});
[[nodiscard]] bool has_warning(const Scene& scene, const std::string& fragment);

/// Axis-aligned quad z = `z` spanning [-half, half]^2 in x and y, facing -z, instance 1.
[[nodiscard]] Scene make_plane_scene(double z, double half);
/// UV sphere of radius r centred at c with `rings` x `segments` triangles, instance 1.
[[nodiscard]] Scene make_sphere_scene(const Vec3d& c, double r, int rings, int segments);

}  // namespace synthreg::test
