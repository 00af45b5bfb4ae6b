// Scenes from PLY meshes, read here rather than through assimp: scanned scenes (ScanNet,
// Replica, Matterport: millions of triangles with vertex colours) are PLY, and assimp 5.2 takes
// about six times as long as reading the bytes and keeps several copies. The file is memory-
// mapped and parsed in one pass (ply_format.hpp); the Scene is what assimp's import gave, under
// the same rules (scene_assimp.cpp): vertex colours are sRGB and become linear, v is flipped so
// that v = 0 is the top texel row, one white material (what the import gave, with or without
// vertex colours), polygons triangulated as fans (assimp ear-clips those of five corners or more:
// the same surface for the planar convex polygons scanners write). A PLY is never handed to
// assimp: its PLY reader corrupts its heap on malformed headers (a fuzzed input in
// fuzz/regressions/scene_ply/). So a texture a PLY names (`comment TextureFile …`) is not read:
// the mesh keeps its coordinates and vertex colours, and a warning says so.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "mapped_file.hpp"
#include "ply_format.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"

namespace synthreg {
namespace fs = std::filesystem;

namespace {

/// Which vertex property holds what, -1 where absent.
struct VertexSlots {
  int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, red = -1, green = -1, blue = -1, alpha = -1, u = -1, v = -1;
};

VertexSlots vertex_slots(const ply::Element& e, const std::string& file) {
  VertexSlots s;
  s.x = e.find("x"), s.y = e.find("y"), s.z = e.find("z");
  if (s.x < 0 || s.y < 0 || s.z < 0) throw file_error(file, "vertex element", "has no x, y and z properties");
  s.nx = e.find("nx"), s.ny = e.find("ny"), s.nz = e.find("nz");
  s.red = e.find("red"), s.green = e.find("green"), s.blue = e.find("blue"), s.alpha = e.find("alpha");
  for (const auto& [u, v] : {std::pair{"u", "v"}, {"s", "t"}, {"texture_u", "texture_v"}, {"texture_s", "texture_t"}})
    if (s.u < 0 && e.find(u) >= 0 && e.find(v) >= 0) s.u = e.find(u), s.v = e.find(v);
  for (const int k : {s.x, s.y, s.z, s.nx, s.ny, s.nz, s.red, s.green, s.blue, s.alpha, s.u, s.v})
    if (k >= 0 && e.properties[static_cast<std::size_t>(k)].is_list)
      throw file_error(file, "vertex property '" + e.properties[static_cast<std::size_t>(k)].name + "'", "is a list, not a value");
  return s;
}

/// An integer colour channel's full scale (uchar 255, ushort 65535, …); 1 for floats.
double colour_scale(ply::Type t) {
  switch (t) {
    case ply::Type::kInt8: return 127.0;
    case ply::Type::kUint8: return 255.0;
    case ply::Type::kInt16: return 32767.0;
    case ply::Type::kUint16: return 65535.0;
    case ply::Type::kInt32: return 2147483647.0;
    case ply::Type::kUint32: return 4294967295.0;
    default: return 1.0;
  }
}

/// At most this many records can follow in `remaining` bytes: a bound for reserve(), so that a
/// header claiming billions of vertices in a small file fails on truncation, not on allocation.
std::uint64_t plausible(std::uint64_t count, std::size_t remaining, std::size_t values_per_record) {
  return std::min<std::uint64_t>(count, remaining / std::max<std::size_t>(1, values_per_record));
}

class PlyMeshReader {
 public:
  PlyMeshReader(std::string_view body, const ply::Header& header, std::string file, Mesh& mesh, std::vector<std::string>& warnings)
      : reader_(body, header.format, file), body_size_(body.size()), file_(std::move(file)), mesh_(mesh), warnings_(warnings) {}

  void vertices(const ply::Element& e) {
    const VertexSlots s = vertex_slots(e, file_);
    scale_ = s.red >= 0 ? colour_scale(e.properties[static_cast<std::size_t>(s.red)].type) : 1.0;
    const bool has_normals = s.nx >= 0 && s.ny >= 0 && s.nz >= 0, has_colours = s.red >= 0 && s.green >= 0 && s.blue >= 0;
    const std::uint64_t reserve = plausible(e.count, body_size_, e.properties.size());
    mesh_.positions.reserve(reserve);
    if (has_normals) mesh_.normals.reserve(reserve);
    if (has_colours) mesh_.colors.reserve(reserve);
    if (s.u >= 0) mesh_.uv0.reserve(reserve);
    std::vector<double> values(e.properties.size());
    for (std::uint64_t i = 0; i < e.count; ++i) {
      record(e, i, values);
      add_vertex(s, values, i, has_normals, has_colours);
    }
    vertex_count_ = e.count;
    if (has_normals) check_normals();
  }

  void faces(const ply::Element& e) {
    int list = e.find("vertex_indices");
    if (list < 0) list = e.find("vertex_index");
    if (list < 0 || !e.properties[static_cast<std::size_t>(list)].is_list)
      throw file_error(file_, "face element", "has no 'vertex_indices' list");
    const ply::Property& indices = e.properties[static_cast<std::size_t>(list)];
    if (indices.type == ply::Type::kFloat32 || indices.type == ply::Type::kFloat64)
      throw file_error(file_, "face element", "'vertex_indices' holds floating-point values, not indices");
    mesh_.indices.reserve(3 * plausible(e.count, body_size_, 4));
    std::size_t skipped = 0;
    for (std::uint64_t f = 0; f < e.count; ++f) {
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const ply::Property& p = e.properties[k];
        if (static_cast<int>(k) == list)
          skipped += add_face(p, f) ? 0u : 1u;
        else
          skip_property(p, f);
      }
    }
    if (skipped > 0) warnings_.push_back(file_ + ": " + std::to_string(skipped) + " point or line faces skipped");
  }

  void skip(const ply::Element& e) {
    if (e.properties.empty()) return;  // records of no bytes: a count of 10^11 of them is nothing to read
    for (std::uint64_t i = 0; i < e.count; ++i) reader_.skip(e, i);
  }

  /// Checks the indices of faces read before the vertex element (rare, but PLY allows it).
  void check_late_indices() const {
    for (std::size_t t = 0; t < mesh_.indices.size(); ++t)
      if (mesh_.indices[t] >= vertex_count_)
        throw file_error(file_, "face of triangle " + std::to_string(t / 3),
                         "index " + std::to_string(mesh_.indices[t]) + " is out of range (" + std::to_string(vertex_count_) +
                             " vertices)");
  }

  [[nodiscard]] bool vertices_seen() const { return vertex_count_ != kUnknown; }

 private:
  static constexpr std::uint64_t kUnknown = std::numeric_limits<std::uint64_t>::max();

  void record(const ply::Element& e, std::uint64_t i, std::vector<double>& values) {
    for (std::size_t k = 0; k < e.properties.size(); ++k) {
      const ply::Property& p = e.properties[k];
      if (p.is_list)
        skip_property(p, i);
      else
        values[k] = reader_.value(p.type, "vertex", i);
    }
  }

  void skip_property(const ply::Property& p, std::uint64_t i) {
    const std::uint64_t n = p.is_list ? reader_.count(p.count_type, "record", i) : 1;
    for (std::uint64_t k = 0; k < n; ++k) (void)reader_.value(p.type, "record", i);
  }

  void add_vertex(const VertexSlots& s, const std::vector<double>& v, std::uint64_t i, bool normals, bool colours) {
    const auto at = [&v](int k) { return v[static_cast<std::size_t>(k)]; };
    const Vec3f p(static_cast<float>(at(s.x)), static_cast<float>(at(s.y)), static_cast<float>(at(s.z)));
    if (!p.allFinite()) throw file_error(file_, "vertex " + std::to_string(i), "has a non-finite position");
    mesh_.positions.push_back(p);
    if (normals) mesh_.normals.emplace_back(static_cast<float>(at(s.nx)), static_cast<float>(at(s.ny)), static_cast<float>(at(s.nz)));
    if (colours) {
      const auto channel = [&](int k) { return static_cast<float>(at(k) / scale_); };
      const Vec4f c(srgb_to_linear(channel(s.red)), srgb_to_linear(channel(s.green)), srgb_to_linear(channel(s.blue)),
                    s.alpha >= 0 ? channel(s.alpha) : 1.f);
      if (!c.allFinite()) throw file_error(file_, "vertex colour " + std::to_string(i), "is not finite");
      mesh_.colors.push_back(c);
    }
    if (s.u >= 0) {
      const Eigen::Vector2f uv(static_cast<float>(at(s.u)), 1.f - static_cast<float>(at(s.v)));
      if (!uv.allFinite()) throw file_error(file_, "vertex " + std::to_string(i), "has a non-finite texture coordinate");
      mesh_.uv0.push_back(uv);
    }
  }

  /// Normalises the normals; one that is zero or not finite drops them all (as scene_assimp.cpp).
  void check_normals() {
    for (std::size_t i = 0; i < mesh_.normals.size(); ++i) {
      Vec3f& n = mesh_.normals[i];
      const double length = n.cast<double>().norm();
      if (!std::isfinite(length) || length < 1e-12) {
        warnings_.push_back(file_ + ": normal " + std::to_string(i) + " is zero or not finite; the mesh's normals are dropped");
        mesh_.normals.clear();
        mesh_.normals.shrink_to_fit();
        return;
      }
      n = (n.cast<double>() / length).cast<float>();
    }
  }

  /// Reads one face's index list and appends its fan of triangles; false for a point or line.
  bool add_face(const ply::Property& p, std::uint64_t f) {
    const std::uint64_t n = reader_.count(p.count_type, "face", f);
    if (n < 3) {
      for (std::uint64_t k = 0; k < n; ++k) (void)reader_.value(p.type, "face", f);
      return false;
    }
    const std::uint32_t first = index(p, f), second = index(p, f);
    std::uint32_t previous = second;
    for (std::uint64_t k = 2; k < n; ++k) {
      const std::uint32_t next = index(p, f);
      mesh_.indices.insert(mesh_.indices.end(), {first, previous, next});
      previous = next;
    }
    return true;
  }

  std::uint32_t index(const ply::Property& p, std::uint64_t f) {
    const double i = reader_.value(p.type, "face", f);
    const double limit = vertex_count_ == kUnknown ? 4294967295.0 : static_cast<double>(vertex_count_);
    if (!(i >= 0 && i < limit))
      throw file_error(file_, "face " + std::to_string(f),
                       "index " + std::to_string(static_cast<long long>(i)) + " is out of range (" +
                           (vertex_count_ == kUnknown ? std::string("negative or too large") : std::to_string(vertex_count_) + " vertices") +
                           ")");
    return static_cast<std::uint32_t>(i);
  }

  ply::BodyReader reader_;
  std::size_t body_size_;
  std::string file_;
  Mesh& mesh_;
  std::vector<std::string>& warnings_;
  std::uint64_t vertex_count_ = kUnknown;
  double scale_ = 1.0;
};

bool names_a_texture(const ply::Header& header) {
  for (const std::string& c : header.comments)
    if (c.rfind("TextureFile", 0) == 0) return true;
  return false;
}

}  // namespace

Scene load_ply(const std::filesystem::path& path, const LoadOptions& /*options: only textures use them, and a PLY names none we read*/) {
  const std::string file = path.string();
  const MappedFile map(path);
  const ply::Header header = ply::parse_header(map.bytes(), file);
  Scene scene;
  if (names_a_texture(header))
    scene.warnings.push_back(file + ": the texture its 'TextureFile' comment names is not read (PLY textures are not supported); "
                                    "the mesh keeps its vertex colours, or white");
  for (const std::size_t line : header.unknown_lines)
    scene.warnings.push_back(file + ": PLY header line " + std::to_string(line) + " is not a PLY keyword; skipped");
  Mesh mesh;
  PlyMeshReader reader(map.bytes().substr(header.body_offset), header, file, mesh, scene.warnings);
  bool faces_first = false;
  for (const ply::Element& e : header.elements) {
    if (e.name == "vertex" && !reader.vertices_seen()) {
      reader.vertices(e);
    } else if (e.name == "face") {
      faces_first = faces_first || !reader.vertices_seen();
      reader.faces(e);
    } else {
      reader.skip(e);
    }
  }
  if (!reader.vertices_seen()) throw file_error(file, "PLY header", "has no vertex element");
  if (faces_first) reader.check_late_indices();
  if (mesh.indices.empty()) throw file_error(file, "", "has no triangles (a PLY point cloud is not a scene)");
  Material material;
  material.name = "DefaultMaterial";
  scene.materials.push_back(material);
  mesh.material = 0;
  // The names assimp's import gave (its root node), so dataset.json's `instances` stay as they were.
  mesh.name = "node[0]/mesh[0]";
  mesh.instance_id = 1;
  scene.instance_names.emplace_back("node[0]");
  scene.meshes.push_back(std::move(mesh));
  return scene;
}

}  // namespace synthreg
