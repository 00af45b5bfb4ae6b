#include "synthreg/scan_ply.hpp"

#include <bit>
#include <cstring>
#include <fstream>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"

namespace synthreg {
namespace {

static_assert(std::endian::native == std::endian::little, "scan PLY I/O assumes a little-endian host");

struct Property {
  const char* name;
  const char* type;
};
constexpr Property kProperties[] = {{"x", "float"},        {"y", "float"},     {"z", "float"},        {"intensity", "float"},
                                    {"ring", "ushort"},    {"azimuth", "float"}, {"time", "float"},  {"range_gt", "float"},
                                    {"range", "float"},    {"instance", "ushort"}};
constexpr std::size_t kRecordBytes = 8 * 4 + 2 * 2;  // packed, no padding

void put(char*& out, const void* value, std::size_t bytes) {
  std::memcpy(out, value, bytes);
  out += bytes;
}
void get(const char*& in, void* value, std::size_t bytes) {
  std::memcpy(value, in, bytes);
  in += bytes;
}

}  // namespace

Vec3d Scan::exact_point(std::size_t i) const {
  const ScanPoint& p = points[i];
  return p.point.cast<double>() * (double(p.range_gt) / double(p.range));
}

void write_scan_ply(const std::filesystem::path& path, const Scan& scan, const std::vector<std::string>& comments) {
  std::string header = "ply\nformat binary_little_endian 1.0\n";
  for (const std::string& c : comments) {
    if (c.find('\n') != std::string::npos) throw Error(path.string() + ": PLY comment must be one line");
    header += "comment " + c + "\n";
  }
  header += "element vertex " + std::to_string(scan.points.size()) + "\n";
  for (const Property& p : kProperties) header += std::string("property ") + p.type + " " + p.name + "\n";
  header += "end_header\n";
  std::vector<char> body(scan.points.size() * kRecordBytes);
  char* out = body.data();
  for (const ScanPoint& p : scan.points) {
    put(out, p.point.data(), 12);
    put(out, &p.intensity, 4);
    put(out, &p.ring, 2);
    put(out, &p.azimuth, 4);
    put(out, &p.time, 4);
    put(out, &p.range_gt, 4);
    put(out, &p.range, 4);
    put(out, &p.instance, 2);
  }
  write_file_checked(path, header + std::string(body.data(), body.size()));
}

Scan read_scan_ply(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path.string() + ": cannot open");
  const std::string file = path.string();
  std::string line;
  if (!std::getline(f, line) || line != "ply") throw file_error(file, "header", "not a PLY file");
  std::size_t count = 0, prop = 0;
  bool have_format = false, have_vertex = false;
  while (true) {
    if (!std::getline(f, line)) throw file_error(file, "header", "ends before end_header");
    if (line == "end_header") break;
    std::istringstream s(line);
    std::string word;
    s >> word;
    if (word == "comment" || word == "obj_info") continue;
    if (word == "format") {
      std::string fmt;
      s >> fmt;
      if (fmt != "binary_little_endian") throw file_error(file, "format", "'" + fmt + "' is not binary_little_endian");
      have_format = true;
    } else if (word == "element") {
      std::string name;
      long long n = -1;
      s >> name >> n;
      if (name != "vertex" || have_vertex || n < 0) throw file_error(file, "element " + name, "expected one 'element vertex N'");
      count = static_cast<std::size_t>(n);
      have_vertex = true;
    } else if (word == "property") {
      std::string type, name;
      s >> type >> name;
      if (!have_vertex) throw file_error(file, "property " + name, "before the vertex element");
      if (prop >= std::size(kProperties) || name != kProperties[prop].name || type != kProperties[prop].type) {
        const std::string want = prop < std::size(kProperties)
                                     ? std::string(kProperties[prop].type) + " " + kProperties[prop].name
                                     : std::string("no more properties");
        throw file_error(file, "property " + std::to_string(prop), "'" + type + " " + name + "', expected '" + want + "'");
      }
      ++prop;
    } else {
      throw file_error(file, "header", "unexpected line '" + line + "'");
    }
  }
  if (!have_format) throw file_error(file, "header", "no format line");
  if (!have_vertex) throw file_error(file, "header", "no vertex element");
  if (prop != std::size(kProperties)) throw file_error(file, "header", "has " + std::to_string(prop) + " of the 10 scan properties");
  // The header's count is checked against the bytes that follow before anything is allocated:
  // a corrupt count must be a "truncated" error, not an allocation of count × 36 bytes (or an overflow).
  const std::streamoff body_start = f.tellg();
  f.seekg(0, std::ios::end);
  const std::streamoff file_end = f.tellg();
  f.seekg(body_start);
  if (body_start < 0 || file_end < body_start ||
      count > static_cast<std::size_t>(file_end - body_start) / kRecordBytes)
    throw file_error(file, "vertex data", "truncated: expected " + std::to_string(count) + " points");
  std::vector<char> body(count * kRecordBytes);
  f.read(body.data(), static_cast<std::streamsize>(body.size()));
  if (static_cast<std::size_t>(f.gcount()) != body.size())
    throw file_error(file, "vertex data", "truncated: expected " + std::to_string(count) + " points");
  Scan scan;
  scan.points.resize(count);
  const char* in = body.data();
  for (std::size_t i = 0; i < count; ++i) {
    ScanPoint& p = scan.points[i];
    get(in, p.point.data(), 12);
    get(in, &p.intensity, 4);
    get(in, &p.ring, 2);
    get(in, &p.azimuth, 4);
    get(in, &p.time, 4);
    get(in, &p.range_gt, 4);
    get(in, &p.range, 4);
    get(in, &p.instance, 2);
  }
  return scan;
}

}  // namespace synthreg
