#include "synthreg/generator/shard.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/sha256.hpp"
#include "synthreg/shard.hpp"

#include "dataset_writer.hpp"

namespace synthreg {

namespace fs = std::filesystem;

namespace {

std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw Error(path.string() + ": read error");
  return s.str();
}

// The files of a view entry (dataset.json "views"), relative to the dataset folder.
const std::vector<const char*> kImageFileKeys = {"rgb", "depth", "gt_depth", "gt_range", "gt_normal", "gt_instance", "cloud"};
const std::vector<const char*> kScanFileKeys = {"scan"};


// A merge holds every view's exact data and an overlap matrix of views²: twice the rig's
// 100000 views (cross-source scans) is beyond any machine already.
constexpr std::size_t kMaxMergeViews = 200000;

// An unsigned integer field (nlohmann would turn -1 into a huge size_t and 1.5 into 1).
std::size_t unsigned_field(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = j.at(key);
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0))
    throw Error(std::string(key) + " is " + v.dump() + ", not a non-negative integer");
  return v.get<std::size_t>();
}

template <int N>
Eigen::Matrix<double, N, 1> finite_numbers(const nlohmann::json& j, const char* key) {
  const auto v = j.at(key).get<std::vector<double>>();
  if (v.size() != static_cast<std::size_t>(N)) throw Error(std::string(key) + " needs " + std::to_string(N) + " numbers");
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) {
    if (!std::isfinite(v[static_cast<std::size_t>(i)])) throw Error(std::string(key) + " holds a number that is not finite");
    out[i] = v[static_cast<std::size_t>(i)];
  }
  return out;
}

Mat4d pose_from(const nlohmann::json& view, const char* key) {
  const Eigen::Matrix<double, 16, 1> v = finite_numbers<16>(view, key);
  Mat4d T;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
  return T;
}

std::vector<Vec3f> read_exact_points(const fs::path& path, std::size_t expected) {
  const std::string bytes = read_bytes(path);
  constexpr std::size_t kPointBytes = 3 * sizeof(float);
  // Divided, not multiplied: `expected` comes from shard.json and expected * 12 can wrap.
  if (bytes.size() % kPointBytes != 0 || bytes.size() / kPointBytes != expected)
    throw Error(path.string() + ": " + std::to_string(bytes.size()) + " bytes, expected " + std::to_string(expected) + " points of 12");
  std::vector<Vec3f> points(expected);
  for (std::size_t i = 0; i < expected; ++i)
    for (int c = 0; c < 3; ++c) {
      float v = 0.f;
      std::memcpy(&v, &bytes[(3 * i + static_cast<std::size_t>(c)) * sizeof(float)], sizeof(float));
      points[i][c] = v;
    }
  return points;
}

// The header of an OpenEXR file (openexr.com, "OpenEXR File Layout"): the magic number, the
// version field, then attributes (name, type, size, value) up to an empty name. Checked before
// the pixels are read, since the reader allocates what dataWindow and channels declare.
void check_exr_header(const fs::path& path, int width, int height, int channels) {
  constexpr std::size_t kMaxHeader = std::size_t{1} << 20;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::string head(kMaxHeader, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  const auto fail = [&](const std::string& why) { throw Error(path.string() + ": " + why); };
  std::size_t pos = 0;
  const auto int32_at = [&](std::size_t at) {
    if (at + 4 > head.size()) fail("truncated EXR header");
    std::uint32_t u = 0;
    for (int b = 3; b >= 0; --b) u = (u << 8) | static_cast<unsigned char>(head[at + static_cast<std::size_t>(b)]);
    return static_cast<std::int32_t>(u);
  };
  const auto text = [&]() {
    const std::size_t zero = head.find('\0', pos);
    if (zero == std::string::npos || zero - pos > 255) fail("truncated or malformed EXR header");
    std::string t = head.substr(pos, zero - pos);
    pos = zero + 1;
    return t;
  };
  if (head.size() < 8 || int32_at(0) != 20000630) fail("not an OpenEXR file");
  const std::int32_t version = int32_at(4);
  if ((version & 0xff) != 2 || (version & 0x1800) != 0) fail("not a single-part, flat OpenEXR file (as synthgen writes)");
  pos = 8;
  std::optional<std::array<std::int32_t, 4>> window;
  std::optional<int> n_channels;
  for (std::string name = text(); !name.empty(); name = text()) {
    const std::string type = text();
    const std::int32_t size = int32_at(pos);
    pos += 4;
    if (size < 0 || pos + static_cast<std::size_t>(size) > head.size()) fail("truncated or malformed EXR header");
    if (name == "dataWindow" && type == "box2i" && size == 16)
      window = std::array<std::int32_t, 4>{int32_at(pos), int32_at(pos + 4), int32_at(pos + 8), int32_at(pos + 12)};
    if (name == "channels" && type == "chlist") {
      int n = 0;  // entries: name, then pixel type, pLinear, reserved, x and y sampling (16 bytes)
      for (std::size_t at = pos; at < pos + static_cast<std::size_t>(size) && head[at] != '\0'; ++n) {
        const std::size_t zero = head.find('\0', at);
        if (zero == std::string::npos) fail("malformed EXR channel list");
        at = zero + 1 + 16;
      }
      n_channels = n;
    }
    pos += static_cast<std::size_t>(size);
  }
  if (!window || !n_channels) fail("EXR header without dataWindow or channels");
  const std::int64_t w = std::int64_t{(*window)[2]} - (*window)[0] + 1, h = std::int64_t{(*window)[3]} - (*window)[1] + 1;
  if (w != width || h != height || *n_channels != channels)
    fail(std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(*n_channels) + " declared, expected " +
         std::to_string(width) + "x" + std::to_string(height) + "x" + std::to_string(channels));
}

// The top-level manifest keys whose values differ: what a refusal names.
std::string differing_keys(const nlohmann::json& a, const nlohmann::json& b) {
  std::string out;
  for (auto it = a.begin(); it != a.end(); ++it)
    if (!b.contains(it.key()) || b.at(it.key()) != it.value()) out += (out.empty() ? "" : ", ") + it.key();
  for (auto it = b.begin(); it != b.end(); ++it)
    if (!a.contains(it.key())) out += (out.empty() ? "" : ", ") + it.key();
  return out;
}

// A view's file as shard.json names it: only the name the writer gives view `index`
// (view_file), so no entry can leave the shard folder or overwrite another file of the dataset.
fs::path entry_file(const nlohmann::json& view, const char* key, std::size_t index) {
  const nlohmann::json& v = view.at(key);
  const std::string expected = detail::view_file(key, index);
  if (!v.is_string() || v.get<std::string>() != expected)
    throw Error(std::string(key) + " " + v.dump() + " is not view " + std::to_string(index) + "'s file \"" + expected + "\"");
  return expected;
}



// One view of a shard, parsed and checked.
struct ShardView {
  std::size_t shard = 0;   ///< position in the merge's folder list
  nlohmann::json entry;    ///< its dataset.json "views" entry, as the shard wrote it
  Mat4d pose;              ///< T_world_camera (images) or T_world_sensor (scans)
  std::size_t points = 0;  ///< scans: returns (exact_points holds as many)
  double angular_spacing = 0.0;
  Vec3d centroid_sensor = Vec3d::Zero();
  bool scan_seen = false;
};

}  // namespace

std::string ShardManifest::fingerprint() const {
  return sha256_text(manifest.dump() + "\n" + problem_spec.dump() + "\n" + problems_from_sha256 + "\n" + std::to_string(dataset_views));
}

void write_shard_manifest(const fs::path& dir, const ShardManifest& shard) {
  const bool newer = shard.manifest.value("format_version", 1) > 1 || shard.manifest.contains("undistorted") ||
                     shard.manifest.contains("color_camera");
  const nlohmann::json j = {{"format", "synthreg-shard"},
                            {"format_version", newer ? kShardFormatVersionMax : kShardFormatVersion},
                            {"shard", shard.index},
                            {"shards", shard.count},
                            {"slicing", "views i with i % shards == shard"},
                            {"dataset_views", shard.dataset_views},
                            {"view_indices", [&] {
                               std::vector<std::size_t> v;
                               for (const auto& e : shard.views) v.push_back(e.at("index").get<std::size_t>());
                               return v;
                             }()},
                            {"fingerprint", shard.fingerprint()},
                            {"manifest", shard.manifest},
                            {"problem_spec", shard.problem_spec},
                            {"problems_from_sha256", shard.problems_from_sha256},
                            {"views", shard.views},
                            {"scan", shard.scan}};
  check_interrupted();
  write_file_checked(dir / kShardManifestFile, j.dump(2) + "\n");
}

ShardManifest read_shard_manifest(const fs::path& dir) {
  const fs::path file = dir / kShardManifestFile;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Error(dir.string() + ": not a folder");
  if (!fs::is_regular_file(file, ec))
    throw Error(dir.string() + ": not a synthgen shard folder (no shard.json; write shards with synthgen --shard I/N)");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_bytes(file));
  } catch (const nlohmann::json::exception& e) {
    throw Error(file.string() + ": not valid JSON: " + e.what());
  }
  try {
    if (j.at("format").get<std::string>() != "synthreg-shard") throw Error(file.string() + ": format is not \"synthreg-shard\"");
    const int version = j.at("format_version").get<int>();
    if (version < kShardFormatVersion || version > kShardFormatVersionMax)
      throw Error(file.string() + ": shard format version " + j.at("format_version").dump() + " (this synthgen reads " +
                  std::to_string(kShardFormatVersion) + " to " + std::to_string(kShardFormatVersionMax) + ")");
    ShardManifest s;
    s.index = unsigned_field(j, "shard");
    s.count = unsigned_field(j, "shards");
    s.dataset_views = unsigned_field(j, "dataset_views");
    s.manifest = j.at("manifest");
    s.problem_spec = j.at("problem_spec");
    s.problems_from_sha256 = j.at("problems_from_sha256").get<std::string>();
    s.views = j.at("views");
    s.scan = j.value("scan", nlohmann::json());
    if (s.count == 0 || s.index >= s.count) throw Error(file.string() + ": shard " + std::to_string(s.index) + " of " + std::to_string(s.count) + " is out of range");
    if (!s.views.is_array()) throw Error(file.string() + ": views is not an array");
    if (!s.manifest.is_object() || !s.problem_spec.is_object()) throw Error(file.string() + ": manifest and problem_spec must be objects");
    if (j.at("fingerprint").get<std::string>() != s.fingerprint())
      throw Error(file.string() + ": fingerprint does not match the settings it records (the file was edited or damaged)");
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw Error(file.string() + ": " + e.what());
  } catch (const Error& e) {
    if (std::string(e.what()).rfind(file.string(), 0) == 0) throw;
    throw Error(file.string() + ": " + e.what());
  }
}

GenerateSummary merge_shards(const std::vector<fs::path>& shard_dirs, const MergeOptions& options) {
  GenerateSummary summary;
  if (shard_dirs.empty()) throw Error("no shard folders given");
  if (options.output.empty()) throw Error("no output folder given (-o)");
  if (options.threads < 0) throw Error("--threads must be >= 0");

  // 1. Every folder is a shard of the same run, each shard once, none missing.
  std::vector<ShardManifest> shards;
  for (const fs::path& dir : shard_dirs) shards.push_back(read_shard_manifest(dir));
  const ShardManifest& first = shards.front();
  const std::string fingerprint = first.fingerprint();
  std::map<std::size_t, std::size_t> by_index;  // shard index -> position in shard_dirs
  for (std::size_t k = 0; k < shards.size(); ++k) {
    const ShardManifest& s = shards[k];
    const std::string name = shard_dirs[k].string();
    if (s.count != first.count)
      throw Error(name + ": shard " + std::to_string(s.index) + " of " + std::to_string(s.count) + ", but " + shard_dirs[0].string() +
                  " is a shard of " + std::to_string(first.count) + " (shards of different splits)");
    if (s.fingerprint() != fingerprint) {
      std::string what = differing_keys(first.manifest, s.manifest);
      if (s.problem_spec != first.problem_spec) what += (what.empty() ? "" : ", ") + std::string("problem settings");
      if (s.problems_from_sha256 != first.problems_from_sha256) what += (what.empty() ? "" : ", ") + std::string("--problems-from file");
      if (s.dataset_views != first.dataset_views) what += (what.empty() ? "" : ", ") + std::string("view count");
      throw Error(name + ": made with other settings than " + shard_dirs[0].string() + " (differs in: " + what + ")");
    }
    if (const auto [it, fresh] = by_index.emplace(s.index, k); !fresh)
      throw Error(name + ": shard " + std::to_string(s.index) + "/" + std::to_string(s.count) + " is given twice (also " +
                  shard_dirs[it->second].string() + ")");
  }
  if (by_index.size() != first.count)
    throw Error("incomplete set: missing shard(s) " + missing_shard_list(by_index, first.count) + " of " + std::to_string(first.count) +
                " (" + std::to_string(first.count) + " shards expected, " + std::to_string(shards.size()) + " given)");

  // 2. The settings, from the first shard (every shard has the same: the fingerprints agree).
  const fs::path first_json = shard_dirs[0] / kShardManifestFile;
  // Runs `parse`; its JSON errors and refusals become synthreg::Error "<prefix><reason>".
  const auto in_file = [](const std::string& prefix, const auto& parse) {
    try {
      return parse();
    } catch (const nlohmann::json::exception& e) {
      throw Error(prefix + e.what());
    } catch (const Error& e) {
      throw Error(prefix + e.what());
    }
  };
  const std::string first_at = first_json.string() + ": ";
  const bool scan = in_file(first_at, [&] { return first.manifest.value("output", std::string()) == "scan"; });
  const ProblemSpec spec = in_file(first_at, [&] {
    ProblemSpec ps = detail::problem_spec_from_json(first.problem_spec);
    ps.validate();
    return ps;
  });
  if (spec.from.empty() != first.problems_from_sha256.empty())
    throw Error(first_json.string() + ": problem_spec.from and problems_from_sha256 disagree about a --problems-from list");
  const auto seed = in_file(first_at, [&] { return first.manifest.at("seed").get<std::uint64_t>(); });
  PinholeIntrinsics k;
  std::size_t per_sensor = 0;
  const std::size_t n_views = first.dataset_views;
  in_file(first_at, [&] {
    if (scan) {
      if (!first.scan.is_object()) throw Error("a scan shard without its \"scan\" record");
      per_sensor = unsigned_field(first.scan, "per_sensor");
      if (per_sensor != 0 && 2 * per_sensor != n_views)
        throw Error("scan.per_sensor " + std::to_string(per_sensor) + " is not half of the " + std::to_string(n_views) + " views");
    } else {
      k = intrinsics_from_json(first.manifest.at("intrinsics"), "manifest.intrinsics");
    }
    return 0;
  });

  // 3. Every view exactly once, from the shard that renders it; the view count is the entries'
  // (checked before anything is sized by it).
  std::size_t entries_total = 0;
  for (const ShardManifest& s : shards) entries_total += s.views.size();
  if (n_views != entries_total || n_views > kMaxMergeViews)
    throw Error(first_json.string() + ": dataset_views is " + std::to_string(n_views) + ", but the " + std::to_string(shards.size()) +
                " shards hold " + std::to_string(entries_total) + " view entries" +
                (n_views > kMaxMergeViews ? " (a merge takes at most " + std::to_string(kMaxMergeViews) + " views)" : ""));
  // The optional view files (kOptionalViewFiles) are those of the first view entry of any shard.
  nlohmann::json first_entry = nlohmann::json::object();
  for (const ShardManifest& s : shards)
    if (!s.views.empty()) {
      first_entry = s.views.front();
      break;
    }
  std::vector<std::string> optional_files;
  for (const char* key : detail::kOptionalViewFiles)
    if (!scan && first_entry.is_object() && first_entry.contains(key)) optional_files.emplace_back(key);
  std::vector<ShardView> views(n_views);
  std::vector<char> have(n_views, 0);
  for (std::size_t s = 0; s < shards.size(); ++s) {
    const fs::path shard_json = shard_dirs[s] / kShardManifestFile;
    for (std::size_t e = 0; e < shards[s].views.size(); ++e) {
      check_interrupted();
      const nlohmann::json& v = shards[s].views[e];
      const std::string where = shard_json.string() + ": views[" + std::to_string(e) + "]: ";
      const std::size_t i = in_file(where, [&] { return unsigned_field(v, "index"); });
      if (i >= n_views || i % first.count != shards[s].index || have[i])
        throw Error(where + "view " + std::to_string(i) + " does not belong to shard " + std::to_string(shards[s].index) + "/" +
                    std::to_string(first.count));
      have[i] = 1;
      ShardView& view = views[i];
      view.shard = s;
      view.entry = v;
      in_file(where + "view " + std::to_string(i) + ": ", [&] {
        for (const char* key : scan ? kScanFileKeys : kImageFileKeys) (void)entry_file(v, key, i);
        // An optional file (--undistort, a colour camera) is in every view's entry or in none.
        for (const char* key : detail::kOptionalViewFiles) {
          if (scan) break;
          if (v.contains(key) != first_entry.contains(key))
            throw Error(std::string(key) + (v.contains(key) ? " in this view but not in the first view's entry"
                                                            : " missing here but in the first view's entry"));
          if (v.contains(key)) (void)entry_file(v, key, i);
        }
        view.pose = pose_from(v, scan ? "T_world_sensor" : "T_world_camera");
        if (scan) view.points = unsigned_field(v, "points");
        return 0;
      });
    }
  }
  // (No view is missing: n_views entries, each of a distinct view below n_views.)
  if (scan)
    for (std::size_t s = 0; s < shards.size(); ++s) {
      const std::string shard_at = (shard_dirs[s] / kShardManifestFile).string() + ": ";
      const nlohmann::json& list = in_file(shard_at, [&]() -> const nlohmann::json& {
        if (!shards[s].scan.is_object()) throw Error("a scan shard without its \"scan\" record");
        const nlohmann::json& l = shards[s].scan.at("views");
        if (!l.is_array()) throw Error("scan.views is not an array");
        return l;
      });
      for (std::size_t e = 0; e < list.size(); ++e) {
        const nlohmann::json& v = list[e];
        const std::string where = shard_at + "scan.views[" + std::to_string(e) + "]: ";
        const std::size_t i = in_file(where, [&] { return unsigned_field(v, "index"); });
        if (i >= n_views || views[i].shard != s || views[i].scan_seen)
          throw Error(where + "view " + std::to_string(i) + " is not one of this shard's");
        ShardView& view = views[i];
        view.scan_seen = true;
        in_file(where + "view " + std::to_string(i) + ": ", [&] {
          (void)entry_file(v, "exact_points", i);
          view.angular_spacing = v.at("angular_spacing").get<double>();
          if (!(std::isfinite(view.angular_spacing) && view.angular_spacing > 0.0))
            throw Error("angular_spacing must be finite and positive");
          view.centroid_sensor = finite_numbers<3>(v, "centroid_sensor");
          return 0;
        });
      }
    }
  for (std::size_t i = 0; i < n_views; ++i)
    if (scan && !views[i].scan_seen)
      throw Error((shard_dirs[views[i].shard] / kShardManifestFile).string() + ": scan.views: view " + std::to_string(i) + " is missing");

  // 4. The output: never a shard, nor a folder holding one (--overwrite would delete it); then
  // an existing one only with --overwrite, and only if synthgen wrote it.
  const fs::path resolved_target = resolved_folder(detail::target_folder(options.output));
  for (const fs::path& dir : shard_dirs)
    if (is_same_or_inside(resolved_folder(dir), resolved_target))
      throw Error(detail::target_folder(options.output).string() + ": the output folder is, or holds, the shard " + dir.string());
  const fs::path target = detail::checked_target(options.output, options.overwrite);

  // 5. The --problems-from list each shard carries, as its shard.json recorded it.
  std::vector<Problem> problems_from;
  if (!spec.from.empty()) {
    for (std::size_t s = 0; s < shards.size(); ++s) {
      const fs::path file = shard_dirs[s] / kShardProblemsFile;
      if (sha256_file(file) != shards[s].problems_from_sha256)
        throw Error(file.string() + ": its sha256 is not the problems_from_sha256 of " + (shard_dirs[s] / kShardManifestFile).string() +
                    " (the file was edited or damaged)");
    }
    problems_from = read_problems_csv(shard_dirs[0] / kShardProblemsFile);
  }

  // 6. The dataset in a temporary sibling: view files copied, the rest written by the same code
  // as a whole run, from the exact data the shards stored bit for bit.
  const fs::path tmp = detail::sibling(target, ".tmp-");
  std::error_code ec;
  fs::remove_all(tmp, ec);
  detail::FolderGuard guard(tmp);
  if (scan) {
    fs::create_directories(tmp / "scan", ec);
    if (ec) throw Error((tmp / "scan").string() + ": cannot create folder: " + ec.message());
  } else {
    detail::create_image_folders(tmp, optional_files);
  }
  nlohmann::json entries = nlohmann::json::array();
  for (std::size_t i = 0; i < n_views; ++i) {
    const fs::path& dir = shard_dirs[views[i].shard];
    std::vector<const char*> keys = scan ? kScanFileKeys : kImageFileKeys;
    for (const std::string& key : optional_files) keys.push_back(key.c_str());
    for (const char* key : keys) {
      check_interrupted();
      const std::string rel = detail::view_file(key, i);
      write_file_checked(tmp / rel, read_bytes(dir / rel));
    }
    entries.push_back(views[i].entry);
  }

  if (scan) {
    detail::ScanDatasetParts parts;
    for (std::size_t i = 0; i < n_views; ++i) {
      check_interrupted();
      const ShardView& v = views[i];
      parts.T_world_sensor.push_back(v.pose);
      parts.exact_world.push_back(read_exact_points(shard_dirs[v.shard] / detail::view_file("exact_points", i), v.points));
      parts.angular_spacing.push_back(v.angular_spacing);
      parts.centroid_sensor.push_back(v.centroid_sensor);
    }
    parts.per_sensor = per_sensor;
    parts.problems = spec;
    parts.problems_from = std::move(problems_from);
    parts.seed = seed;
    parts.manifest = first.manifest;
    parts.views = std::move(entries);
    summary.problems = detail::write_scan_dataset_tail(tmp, std::move(parts), options.threads);
  } else {
    detail::ImageDatasetParts parts;
    parts.intrinsics = k;
    for (std::size_t i = 0; i < n_views; ++i) {
      check_interrupted();
      // The exact depth as the whole run held it: float32 EXR (ZIP) keeps every bit. Its header
      // is checked first: the reader allocates the size it declares.
      const fs::path depth_file = shard_dirs[views[i].shard] / detail::view_file("gt_depth", i);
      check_exr_header(depth_file, k.width, k.height, 1);
      ImageData<float> depth = read_image_float(depth_file);
      if (depth.width != k.width || depth.height != k.height || depth.channels != 1)
        throw Error(depth_file.string() + ": " + std::to_string(depth.width) + "x" + std::to_string(depth.height) + "x" +
                    std::to_string(depth.channels) + ", expected " + std::to_string(k.width) + "x" + std::to_string(k.height) + "x1");
      parts.exact_depth.push_back(std::move(depth.pixels));
      parts.T_world_camera.push_back(views[i].pose);
    }
    parts.problems = spec;
    parts.problems_from = std::move(problems_from);
    parts.seed = seed;
    parts.manifest = first.manifest;
    parts.views = std::move(entries);
    summary.problems = detail::write_image_dataset_tail(tmp, std::move(parts), options.threads);
  }
  summary.scan = scan;

  check_interrupted();  // the last safe point: after the rename the dataset is complete
  detail::move_into_place(tmp, target, options.overwrite);
  guard.release();
  summary.output = target;
  summary.views = static_cast<int>(n_views);
  return summary;
}

}  // namespace synthreg
