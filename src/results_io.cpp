#include "synthreg/results_io.hpp"

#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"
#include "synthreg/pose_io.hpp"

namespace synthreg {

namespace {

// A reason may not break the CSV: commas and line breaks become spaces.
std::string csv_safe(std::string text) {
  for (char& c : text)
    if (c == ',' || c == '\n' || c == '\r') c = ' ';
  return text;
}

}  // namespace

const char* status_name(EstimateStatus status) {
  switch (status) {
    case EstimateStatus::ok: return "ok";
    case EstimateStatus::failed: return "failed";
    case EstimateStatus::timeout: return "timeout";
    case EstimateStatus::oom: return "oom";
    case EstimateStatus::invalid_output: return "invalid_output";
    case EstimateStatus::missing: break;
  }
  return "missing";
}

std::optional<EstimateStatus> parse_status(const std::string& text) {
  for (const EstimateStatus s : {EstimateStatus::ok, EstimateStatus::failed, EstimateStatus::timeout, EstimateStatus::oom,
                                 EstimateStatus::invalid_output})
    if (text == status_name(s)) return s;
  return std::nullopt;
}

void write_estimates_csv(const std::filesystem::path& path, const std::vector<Estimate>& estimates) {
  std::ostringstream out;
  out << "# estimates: t00..t23 is the row-major 3x4 of the full estimated source->target transform\n"
         "# (source-camera coordinates into target-camera coordinates), not a correction of the initial guess\n"
         "id,status,runtime_s,t00,t01,t02,t03,t10,t11,t12,t13,t20,t21,t22,t23,reason\n";
  for (const Estimate& e : estimates) {
    std::string row = std::to_string(e.id) + "," + status_name(e.status) + "," + exact_number(e.runtime_s);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) row.append(",").append(exact_number(e.T_target_source(r, c)));
    row.append(",").append(csv_safe(e.reason));
    out << row << '\n';
  }
  write_file_checked(path, out.str());
}

void write_iterations_csv(const std::filesystem::path& path, const std::vector<IterationRecord>& iterations) {
  std::ostringstream out;
  out << "id,iteration,rmse,fitness\n";
  for (const IterationRecord& r : iterations)
    out << r.id << ',' << r.iteration << ',' << exact_number(r.rmse) << ',' << exact_number(r.fitness) << '\n';
  write_file_checked(path, out.str());
}

}  // namespace synthreg

namespace synthreg {

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  for (char c : line) {
    if (c == ',') {
      cells.push_back(cell);
      cell.clear();
    } else {
      cell.push_back(c);
    }
  }
  cells.push_back(cell);
  for (std::string& s : cells) {
    const auto a = s.find_first_not_of(" \t");
    const auto b = s.find_last_not_of(" \t");
    s = a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  }
  return cells;
}

// A double that fills the whole cell ("nan" and "inf" parse, and are reported by the caller).
bool parse_double(const std::string& text, double& value) {
  if (text.empty()) return false;
  std::size_t used = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size();
}

bool parse_id(const std::string& text, std::uint64_t& id) {
  if (text.empty() || text.size() > 19) return false;
  for (char c : text)
    if (c < '0' || c > '9') return false;
  id = std::stoull(text);
  return true;
}

}  // namespace

EstimatesFile read_estimates_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  EstimatesFile file;
  std::vector<std::string> header;
  std::size_t col_id = 0, col_status = 0, col_runtime = 0, col_reason = 0;
  bool has_reason = false;
  std::size_t col_t[12] = {};
  std::string line;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const std::vector<std::string> cells = split_csv(line);
    const std::string at = "line " + std::to_string(line_no) + ": ";
    if (header.empty()) {
      header = cells;
      auto find = [&](const std::string& name, std::size_t& col) {
        for (std::size_t k = 0; k < header.size(); ++k)
          if (header[k] == name) {
            col = k;
            return true;
          }
        return false;
      };
      std::string missing;
      if (!find("id", col_id)) missing += " id";
      if (!find("status", col_status)) missing += " status";
      if (!find("runtime_s", col_runtime)) missing += " runtime_s";
      static const char* const kMatrix[12] = {"t00", "t01", "t02", "t03", "t10", "t11", "t12", "t13", "t20", "t21", "t22", "t23"};
      for (int k = 0; k < 12; ++k)
        if (!find(kMatrix[k], col_t[k])) missing.append(" ").append(kMatrix[k]);
      has_reason = find("reason", col_reason);
      if (!missing.empty()) {
        file.issues.push_back({line_no, "header lacks the column(s)" + missing + " (expected id,status,runtime_s,t00..t23)"});
        return file;
      }
      continue;
    }
    Estimate e;
    if (cells.empty() || !parse_id(cells[col_id < cells.size() ? col_id : 0], e.id)) {
      file.issues.push_back({line_no, at + "no readable id ('" + (cells.empty() ? std::string() : cells[0]) + "'), row ignored"});
      continue;
    }
    auto invalid = [&](const std::string& why) {
      e.status = EstimateStatus::invalid_output;
      e.reason = at + why;
      e.T_target_source = Mat4d::Constant(std::numeric_limits<double>::quiet_NaN());
    };
    const bool short_reason = has_reason && col_reason == header.size() - 1 && cells.size() == header.size() - 1;
    if (cells.size() != header.size() && !short_reason) {
      invalid("expected " + std::to_string(header.size()) + " columns, got " + std::to_string(cells.size()));
    } else {
      const std::optional<EstimateStatus> status = parse_status(cells[col_status]);
      if (has_reason && col_reason < cells.size()) e.reason = cells[col_reason];
      double runtime = 0;
      if (cells[col_runtime].empty()) {
        e.runtime_s = std::numeric_limits<double>::quiet_NaN();
      } else if (!parse_double(cells[col_runtime], runtime)) {
        e.runtime_s = std::numeric_limits<double>::quiet_NaN();
      } else {
        e.runtime_s = runtime;
      }
      if (!status) {
        invalid("unknown status '" + cells[col_status] + "' (ok|failed|timeout|oom|invalid_output)");
      } else if ((e.status = *status) == EstimateStatus::ok) {
        for (int k = 0; k < 12; ++k) {
          double v = 0;
          const std::string& cell = cells[col_t[k]];
          if (!parse_double(cell, v) || !std::isfinite(v)) {
            invalid("field " + header[col_t[k]] + ": '" + cell + "' is not a finite number");
            break;
          }
          e.T_target_source(k / 4, k % 4) = v;
        }
      }
    }
    file.rows.push_back(e);
    file.lines.push_back(line_no);
  }
  if (header.empty()) file.issues.push_back({0, "no header row (expected id,status,runtime_s,t00..t23)"});
  return file;
}

IterationsFile read_iterations_csv(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  IterationsFile file;
  bool header = false;
  std::string line;
  for (std::size_t line_no = 1; std::getline(in, line); ++line_no) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    const std::vector<std::string> cells = split_csv(line);
    if (!header) {
      if (cells.size() < 4 || cells[0] != "id" || cells[1] != "iteration" || cells[2] != "rmse" || cells[3] != "fitness") {
        file.issues.push_back({line_no, "header is not id,iteration,rmse,fitness"});
        return file;
      }
      header = true;
      continue;
    }
    IterationRecord r;
    double it = 0;
    if (cells.size() < 4 || !parse_id(cells[0], r.id) || !parse_double(cells[1], it) || it != std::floor(it) || it < 0 ||
        it > 1e9 || !parse_double(cells[2], r.rmse) || !parse_double(cells[3], r.fitness) || !std::isfinite(r.rmse) ||
        !std::isfinite(r.fitness)) {
      file.issues.push_back({line_no, "line " + std::to_string(line_no) + ": not id,iteration,rmse,fitness with finite numbers"});
      continue;
    }
    r.iteration = static_cast<int>(it);
    file.rows.push_back(r);
  }
  if (!header) file.issues.push_back({0, "no header row (expected id,iteration,rmse,fitness)"});
  return file;
}

}  // namespace synthreg
