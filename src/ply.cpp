#include "synthreg/ply.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "synthreg/error.hpp"
#include "synthreg/file_write.hpp"

namespace synthreg {

static_assert(std::endian::native == std::endian::little, "PLY writer assumes a little-endian host");

void write_ply(const std::filesystem::path& path, const PointCloud& cloud) {
  const std::size_t n = cloud.size();
  const bool has_n = !cloud.normals.empty(), has_c = !cloud.colors.empty();
  if ((has_n && cloud.normals.size() != n) || (has_c && cloud.colors.size() != n))
    throw Error(path.string() + ": point cloud attributes do not match the point count");
  std::ostringstream out;
  out << "ply\nformat binary_little_endian 1.0\ncomment synthreg\nelement vertex " << n << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (has_n) out << "property float nx\nproperty float ny\nproperty float nz\n";
  if (has_c) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out << "end_header\n";
  const std::size_t stride = 12u + (has_n ? 12u : 0u) + (has_c ? 3u : 0u);
  std::vector<char> buffer(stride * n);
  for (std::size_t i = 0; i < n; ++i) {
    char* p = buffer.data() + i * stride;
    std::memcpy(p, cloud.points[i].data(), 12);
    if (has_n) std::memcpy(p + 12, cloud.normals[i].data(), 12);
    if (has_c) std::memcpy(p + (has_n ? 24 : 12), cloud.colors[i].data(), 3);
  }
  out.write(buffer.data(), static_cast<std::streamsize>(buffer.size()));
  write_file_checked(path, out.str());
}

namespace {

struct Property {
  std::string name;
  std::string type;
  std::size_t size = 0;
};

std::size_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

double read_binary(const char* p, const std::string& t) {
  auto get = [p]<class T>(T) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return get(std::int8_t{});
  if (t == "uchar" || t == "uint8") return get(std::uint8_t{});
  if (t == "short" || t == "int16") return get(std::int16_t{});
  if (t == "ushort" || t == "uint16") return get(std::uint16_t{});
  if (t == "int" || t == "int32") return get(std::int32_t{});
  if (t == "uint" || t == "uint32") return get(std::uint32_t{});
  if (t == "float" || t == "float32") return get(float{});
  return get(double{});
}

}  // namespace

PointCloud read_ply(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open");
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) throw Error(path.string() + ": not a PLY file");
  std::string format;
  std::size_t count = 0;
  bool in_vertex = false, seen_vertex = false;
  std::vector<Property> props;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string word;
    ss >> word;
    if (word == "format") {
      ss >> format;
    } else if (word == "element") {
      std::string name;
      long long c = -1;
      ss >> name >> c;
      if (in_vertex || (seen_vertex && name != "vertex")) break;  // only vertices are read; they come first
      in_vertex = name == "vertex";
      if (in_vertex) {
        if (c < 0 || c > (1LL << 32)) throw Error(path.string() + ": header: bad vertex count");
        count = static_cast<std::size_t>(c);
        seen_vertex = true;
      }
    } else if (word == "property" && in_vertex) {
      Property p;
      ss >> p.type;
      if (p.type == "list") throw Error(path.string() + ": header: list properties on vertices are not supported");
      ss >> p.name;
      p.size = type_size(p.type);
      if (p.size == 0) throw Error(path.string() + ": header: unknown property type '" + p.type + "'");
      props.push_back(p);
    } else if (word == "end_header") {
      break;
    }
  }
  if (line != "end_header") {
    while (line != "end_header" && std::getline(in, line))
      if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line != "end_header") throw Error(path.string() + ": header has no end_header");
  }
  if (!seen_vertex) throw Error(path.string() + ": header has no vertex element");
  auto find = [&](const char* name) -> int {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == name) return static_cast<int>(i);
    return -1;
  };
  const int ix = find("x"), iy = find("y"), iz = find("z");
  if (ix < 0 || iy < 0 || iz < 0) throw Error(path.string() + ": vertex element has no x y z");
  const int inx = find("nx"), iny = find("ny"), inz = find("nz");
  const int ir = find("red"), ig = find("green"), ib = find("blue");
  const bool has_n = inx >= 0 && iny >= 0 && inz >= 0, has_c = ir >= 0 && ig >= 0 && ib >= 0;
  PointCloud cloud;
  std::vector<double> values(props.size());
  std::size_t stride = 0;
  for (const Property& p : props) stride += p.size;
  std::vector<char> record(stride);
  for (std::size_t i = 0; i < count; ++i) {
    if (format == "ascii") {
      for (double& v : values)
        if (!(in >> v)) throw Error(path.string() + ": vertex " + std::to_string(i) + ": truncated or not a number");
    } else if (format == "binary_little_endian") {
      if (!in.read(record.data(), static_cast<std::streamsize>(stride)))
        throw Error(path.string() + ": vertex " + std::to_string(i) + ": file is truncated");
      std::size_t off = 0;
      for (std::size_t k = 0; k < props.size(); ++k) {
        values[k] = read_binary(record.data() + off, props[k].type);
        off += props[k].size;
      }
    } else {
      throw Error(path.string() + ": format '" + format + "' is not supported");
    }
    auto at = [&](int k) { return values[static_cast<std::size_t>(k)]; };
    cloud.points.emplace_back(static_cast<float>(at(ix)), static_cast<float>(at(iy)), static_cast<float>(at(iz)));
    if (has_n) cloud.normals.emplace_back(static_cast<float>(at(inx)), static_cast<float>(at(iny)), static_cast<float>(at(inz)));
    if (has_c) {
      auto byte = [&](int k) { return static_cast<std::uint8_t>(std::clamp(std::isfinite(at(k)) ? at(k) : 0.0, 0.0, 255.0)); };
      cloud.colors.push_back({byte(ir), byte(ig), byte(ib)});
    }
  }
  return cloud;
}

}  // namespace synthreg
