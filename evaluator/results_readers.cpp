#include "synthreg/eval/readers.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/problem_selection.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg::eval {

namespace fs = std::filesystem;

namespace {

// Whitespace-separated numbers; false if a token is not a number.
bool numbers(const std::string& text, std::vector<double>& out) {
  out.clear();
  std::istringstream ss(text);
  for (std::string tok; ss >> tok;) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(tok, &used);
    } catch (const std::exception&) {
      return false;
    }
    if (used != tok.size()) return false;
    out.push_back(v);
  }
  return true;
}

bool blank_or_comment(const std::string& line) {
  const auto first = line.find_first_not_of(" \t\r");
  return first == std::string::npos || line[first] == '#';
}

bool as_index(double v, std::size_t& out) {
  if (!(v >= 0) || v != std::floor(v) || v > 1e15) return false;
  out = static_cast<std::size_t>(v);
  return true;
}

}  // namespace

LogPairFile read_pairwise_log(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  LogPairFile file;
  std::vector<std::pair<std::size_t, std::string>> lines;
  std::string line;
  for (std::size_t no = 1; std::getline(in, line); ++no)
    if (!blank_or_comment(line)) lines.emplace_back(no, line);
  std::vector<double> v;
  for (std::size_t k = 0; k < lines.size();) {
    const auto& [no, text] = lines[k];
    LogPairEntry e;
    e.line = no;
    if (!numbers(text, v) || v.size() != 3 || !as_index(v[0], e.i) || !as_index(v[1], e.j)) {
      file.issues.push_back({no, "line " + std::to_string(no) + ": expected a header 'i j N' of 3 integers; skipped"});
      ++k;
      continue;
    }
    ++k;
    for (int r = 0; r < 4; ++r, ++k) {
      if (k >= lines.size() || !numbers(lines[k].second, v) || v.size() != 4) {
        e.valid = false;
        e.reason = "line " + std::to_string(k < lines.size() ? lines[k].first : no) + ": expected 4 numbers of the matrix row " + std::to_string(r);
        break;
      }
      for (int c = 0; c < 4; ++c) e.T(r, c) = v[static_cast<std::size_t>(c)];
    }
    if (e.valid && !e.T.allFinite()) e.valid = false, e.reason = "line " + std::to_string(no) + ": the matrix has a non-finite entry";
    file.entries.push_back(e);
  }
  return file;
}

FontanaFile read_fontana_results(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  FontanaFile file;
  bool header = false;
  std::string line;
  std::vector<double> v;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    if (blank_or_comment(line)) continue;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ';');) cells.push_back(cell);
    if (!header) {
      header = true;
      if (cells.size() == 5 && cells[0].find("id") != std::string::npos) continue;
      file.issues.push_back({no, "line " + std::to_string(no) + ": expected the header id;initial_error;final_error;transformation;status_code"});
      return file;
    }
    FontanaRow r;
    r.line = no;
    std::string id = cells.empty() ? std::string() : cells[0];
    id.erase(0, id.find_first_not_of(" \t"));
    id.erase(id.find_last_not_of(" \t") + 1);
    if (id.empty() || id.size() > 19 || id.find_first_not_of("0123456789") != std::string::npos) {
      file.issues.push_back({no, "line " + std::to_string(no) + ": no readable id; row ignored"});
      continue;
    }
    r.id = std::stoull(id);
    const std::string at = "line " + std::to_string(no) + ": ";
    if (cells.size() != 5) {
      r.status = EstimateStatus::invalid_output, r.reason = at + "expected 5 ';'-separated fields, got " + std::to_string(cells.size());
    } else if (!numbers(cells[3], v) || v.size() != 16) {
      r.status = EstimateStatus::invalid_output, r.reason = at + "transformation is not 16 numbers";
    } else {
      for (int k = 0; k < 16; ++k) r.T_correction(k / 4, k % 4) = v[static_cast<std::size_t>(k)];
      std::string status = cells[4];
      status.erase(0, status.find_first_not_of(" \t"));
      status.erase(status.find_last_not_of(" \t") + 1);
      if (status == "ok") {
        if (!r.T_correction.allFinite()) r.status = EstimateStatus::invalid_output, r.reason = at + "transformation has a non-finite entry";
      } else if (status == "OOM") {
        r.status = EstimateStatus::oom, r.reason = "OOM";
      } else if (status == "runtime_error") {
        r.status = EstimateStatus::failed, r.reason = "runtime_error";
      } else {
        r.status = EstimateStatus::invalid_output, r.reason = at + "unknown status_code '" + status + "'";
      }
    }
    file.rows.push_back(r);
  }
  if (!header) file.issues.push_back({0, "empty file"});
  return file;
}

std::vector<std::optional<Mat4d>> read_trajectory(const fs::path& path, std::size_t views) {
  std::vector<std::optional<Mat4d>> out(views);
  auto put = [&](std::size_t index, const Mat4d& T, std::size_t no) {
    if (index >= views)
      throw Error(path.string() + ": line " + std::to_string(no) + ": view " + std::to_string(index) + " does not exist (" +
                  std::to_string(views) + " views)");
    out[index] = T;
  };
  if (path.extension() == ".log") {
    const std::vector<Mat4d> poses = read_log(path);
    for (std::size_t k = 0; k < poses.size(); ++k) put(k, poses[k], 0);
    return out;
  }
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  std::string line;
  std::vector<double> v;
  std::size_t kitti_row = 0;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    if (blank_or_comment(line)) continue;
    const std::string at = path.string() + ": line " + std::to_string(no);
    if (!numbers(line, v)) throw Error(at + ": not a line of numbers");
    for (double x : v)
      if (!std::isfinite(x)) throw Error(at + ": a value is not finite");
    Mat4d T = Mat4d::Identity();
    if (v.size() == 8) {  // TUM: stamp tx ty tz qx qy qz qw; stamp = view index
      std::size_t index = 0;
      if (!as_index(std::round(v[0]), index) || std::fabs(v[0] - std::round(v[0])) > 1e-6)
        throw Error(at + ": TUM timestamp " + std::to_string(v[0]) + " is not a view index");
      const double qn = std::sqrt(v[4] * v[4] + v[5] * v[5] + v[6] * v[6] + v[7] * v[7]);
      if (!(qn > 0.5 && qn < 2)) throw Error(at + ": the quaternion is far from unit length");
      T = make_pose(quaternion_xyzw_to_rotation(v[4] / qn, v[5] / qn, v[6] / qn, v[7] / qn), Vec3d(v[1], v[2], v[3]));
      put(index, T, no);
    } else if (v.size() == 12) {  // KITTI: row-major 3x4, line k = view k
      for (int k = 0; k < 12; ++k) T(k / 4, k % 4) = v[static_cast<std::size_t>(k)];
      put(kitti_row++, T, no);
    } else {
      throw Error(at + ": expected 8 (TUM) or 12 (KITTI) values, got " + std::to_string(v.size()));
    }
  }
  return out;
}

MethodInfo read_method_json(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(path.string() + ": cannot open");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path.string() + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(path.string() + ": not a JSON object");
  MethodInfo m;
  if (j.contains("name") && j["name"].is_string()) m.name = j["name"].get<std::string>();
  if (j.contains("version") && j["version"].is_string()) m.version = j["version"].get<std::string>();
  if (j.contains("depth_scale")) {
    if (!j["depth_scale"].is_number() || !(j["depth_scale"].get<double>() > 0)) throw Error(path.string() + ": field 'depth_scale' must be a positive number");
    m.depth_scale = j["depth_scale"].get<double>();
  }
  if (j.contains("dataset")) {
    const nlohmann::json& d = j["dataset"];
    std::string p;
    if (d.is_string()) {
      p = d.get<std::string>();
    } else if (d.is_object()) {
      if (d.contains("path")) {
        if (!d["path"].is_string()) throw Error(path.string() + ": field 'dataset.path' is not a string");
        p = d["path"].get<std::string>();
      }
      if (d.contains("sha256")) {
        if (!d["sha256"].is_string()) throw Error(path.string() + ": field 'dataset.sha256' is not a string");
        m.dataset_sha256 = d["sha256"].get<std::string>();
      }
    } else {
      throw Error(path.string() + ": field 'dataset' is neither a path nor an object {path, sha256}");
    }
    if (!p.empty()) m.dataset = fs::path(p).is_absolute() ? fs::path(p) : path.parent_path() / p;
    if (d.is_object() && d.contains("identity")) m.identity = DatasetIdentity::from_json(d["identity"], path.string() + ": field 'dataset.identity'");
  }
  if (j.contains("problems")) {
    if (!j["problems"].is_string()) throw Error(path.string() + ": field 'problems' must be \"all\" or a selection like \"0-3,7\"");
    const std::string text = j["problems"].get<std::string>();
    if (text != "all") m.selection = parse_problem_selection(text, path.string() + ": field 'problems'");
  }
  if (j.contains("shard")) {
    const nlohmann::json& s = j["shard"];
    const auto whole = [&](const char* key) {
      if (!s.is_object() || !s.contains(key) || !s[key].is_number_unsigned())
        throw Error(path.string() + ": field 'shard." + key + "' must be a whole number");
      return s[key].get<std::size_t>();
    };
    Shard shard{whole("index"), whole("count")};
    if (shard.count == 0 || shard.index >= shard.count) throw Error(path.string() + ": field 'shard' must have 0 <= index < count");
    m.shard = shard;
  }
  return m;
}

std::map<std::pair<std::size_t, std::size_t>, double> read_pair_overlaps(const fs::path& path) {
  std::map<std::pair<std::size_t, std::size_t>, double> out;
  std::ifstream in(path);
  if (!in) return out;
  std::string line;
  bool header = false;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    if (blank_or_comment(line)) continue;
    if (!header) {
      if (line.rfind("source,target,overlap", 0) != 0) throw Error(path.string() + ": line " + std::to_string(no) + ": expected a header source,target,overlap,...");
      header = true;
      continue;
    }
    std::stringstream ss(line);
    std::string a, b, c;
    std::getline(ss, a, ','), std::getline(ss, b, ','), std::getline(ss, c, ',');
    try {
      out[{static_cast<std::size_t>(std::stoull(a)), static_cast<std::size_t>(std::stoull(b))}] = std::stod(c);
    } catch (const std::exception&) {
      throw Error(path.string() + ": line " + std::to_string(no) + ": expected source,target,overlap numbers");
    }
  }
  return out;
}

}  // namespace synthreg::eval
