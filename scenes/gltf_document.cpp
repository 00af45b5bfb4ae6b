#include "gltf_document.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

namespace author {
namespace {

using Json = nlohmann::ordered_json;

// glTF enums (glTF 2.0 specification, section 5).
constexpr int kFloat = 5126;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kArrayBuffer = 34962;
constexpr int kElementArrayBuffer = 34963;
constexpr int kNearest = 9728;
constexpr int kLinear = 9729;
constexpr int kLinearMipmapLinear = 9987;
constexpr int kRepeat = 10497;
constexpr int kClampToEdge = 33071;

/// The value as the float it is stored as, written with the shortest decimal that reads
/// back to that float (so 0.1 prints as 0.1, not 0.10000000149011612).
double json_float(double value) {
  if (!std::isfinite(value)) {
    throw std::runtime_error("non-finite number in glTF output");
  }
  const auto f = static_cast<float>(value);
  if (f == 0.0f) {
    return 0.0;  // never "-0.0"
  }
  std::array<char, 32> text{};
  const auto printed = std::to_chars(text.data(), text.data() + text.size(), f);
  double shortest = 0.0;
  std::from_chars(text.data(), printed.ptr, shortest);
  return shortest;
}

Json vec(const Vec3& v) { return Json::array({json_float(v.x), json_float(v.y), json_float(v.z)}); }

/// The binary buffer: little-endian data, each bufferView starting on a 4-byte boundary.
class Buffer {
 public:
  template <class T>
  std::size_t append(const std::vector<T>& values) {
    while (bytes_.size() % 4 != 0) {
      bytes_.push_back(0);
    }
    const std::size_t offset = bytes_.size();
    bytes_.resize(offset + values.size() * sizeof(T));
    std::memcpy(bytes_.data() + offset, values.data(), values.size() * sizeof(T));
    return offset;
  }
  void pad() {
    while (bytes_.size() % 4 != 0) {
      bytes_.push_back(0);
    }
  }
  [[nodiscard]] const std::vector<char>& bytes() const { return bytes_; }

 private:
  std::vector<char> bytes_;
};

void check_primitive(const std::string& mesh_name, std::size_t p, const MeshData& m) {
  const auto fail = [&](const std::string& what) {
    throw std::runtime_error("mesh '" + mesh_name + "' primitive " + std::to_string(p) + ": " + what);
  };
  const std::size_t n = m.positions.size();
  if (n == 0 || m.indices.empty() || m.indices.size() % 3 != 0) {
    fail("empty or not a triangle list");
  }
  if (m.normals.size() != n || m.uvs.size() != n || (!m.colors.empty() && m.colors.size() != n)) {
    fail("attribute counts differ");
  }
  for (const std::uint32_t i : m.indices) {
    if (i >= n) {
      fail("index out of range");
    }
  }
  for (const Vec3& normal : m.normals) {
    if (std::fabs(length(normal) - 1.0) > 1e-6) {
      fail("normal not unit length");
    }
  }
  // Counter-clockwise front faces: the geometric normal must agree with the shading normals.
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const std::uint32_t a = m.indices[t], b = m.indices[t + 1], c = m.indices[t + 2];
    const Vec3 face = cross(m.positions[b] - m.positions[a], m.positions[c] - m.positions[a]);
    if (length(face) < 1e-14) {
      fail("degenerate triangle " + std::to_string(t / 3));
    }
    if (dot(face, m.normals[a] + m.normals[b] + m.normals[c]) <= 0.0) {
      fail("triangle " + std::to_string(t / 3) + " winds against its normals");
    }
  }
}

template <class T>
std::vector<T> narrow(const std::vector<std::uint32_t>& indices) {
  std::vector<T> out;
  out.reserve(indices.size());
  for (const std::uint32_t i : indices) {
    out.push_back(static_cast<T>(i));
  }
  return out;
}

void write_file(const std::filesystem::path& path, const char* data, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data, static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    throw std::runtime_error("cannot write " + path.string());
  }
}

}  // namespace

Document::Document(std::string name) : name_(std::move(name)) {}

int Document::add_texture(const std::string& name, Image image, SamplerDesc sampler) {
  int s = -1;
  for (std::size_t i = 0; i < samplers_.size(); ++i) {
    if (samplers_[i].repeat == sampler.repeat && samplers_[i].nearest == sampler.nearest) {
      s = static_cast<int>(i);
    }
  }
  if (s < 0) {
    s = static_cast<int>(samplers_.size());
    samplers_.push_back(sampler);
  }
  textures_.push_back({name, std::move(image), s});
  return static_cast<int>(textures_.size() - 1);
}

int Document::add_material(const MaterialDesc& material) {
  if (material.texture >= static_cast<int>(textures_.size())) {
    throw std::runtime_error("material '" + material.name + "' names a missing texture");
  }
  materials_.push_back(material);
  return static_cast<int>(materials_.size() - 1);
}

int Document::add_mesh(const std::string& name, std::vector<Primitive> primitives) {
  for (std::size_t p = 0; p < primitives.size(); ++p) {
    check_primitive(name, p, primitives[p].mesh);
    if (primitives[p].material < 0 || primitives[p].material >= static_cast<int>(materials_.size())) {
      throw std::runtime_error("mesh '" + name + "' uses a missing material");
    }
  }
  meshes_.emplace_back(name, std::move(primitives));
  return static_cast<int>(meshes_.size() - 1);
}

int Document::add_node(const NodeDesc& node, int parent) {
  if (node.mesh >= static_cast<int>(meshes_.size()) || parent >= static_cast<int>(nodes_.size())) {
    throw std::runtime_error("node '" + node.name + "' names a missing mesh or parent");
  }
  nodes_.push_back({node, {}});
  const int index = static_cast<int>(nodes_.size() - 1);
  if (parent < 0) {
    roots_.push_back(index);
  } else {
    nodes_[static_cast<std::size_t>(parent)].children.push_back(index);
  }
  return index;
}

SceneStats Document::stats() const {
  SceneStats s;
  s.meshes = meshes_.size();
  s.nodes = nodes_.size();
  std::vector<std::size_t> mesh_triangles;
  for (const auto& mesh : meshes_) {
    std::size_t t = 0;
    for (const Primitive& p : mesh.second) {
      t += p.mesh.triangle_count();
    }
    mesh_triangles.push_back(t);
    s.unique_triangles += t;
  }
  for (const Node& node : nodes_) {
    if (node.desc.mesh >= 0) {
      ++s.mesh_nodes;
      s.triangles += mesh_triangles[static_cast<std::size_t>(node.desc.mesh)];
    }
  }
  return s;
}

std::vector<std::string> Document::write(const std::filesystem::path& directory) const {
  std::vector<std::string> written;
  Buffer buffer;
  Json views = Json::array();
  Json accessors = Json::array();

  const auto add_view = [&](std::size_t offset, std::size_t size, int target) {
    views.push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", size}, {"target", target}});
    return views.size() - 1;
  };
  const auto add_float_accessor = [&](const std::vector<float>& data, int components, bool bounds) {
    const std::size_t offset = buffer.append(data);
    const std::size_t view = add_view(offset, data.size() * sizeof(float), kArrayBuffer);
    const std::size_t count = data.size() / static_cast<std::size_t>(components);
    Json accessor = {{"bufferView", view},
                     {"componentType", kFloat},
                     {"count", count},
                     {"type", components == 2 ? "VEC2" : "VEC3"}};
    if (bounds) {
      std::array<float, 3> lo{}, hi{};
      lo.fill(std::numeric_limits<float>::max());
      hi.fill(std::numeric_limits<float>::lowest());
      for (std::size_t i = 0; i < data.size(); ++i) {
        const std::size_t c = i % static_cast<std::size_t>(components);
        lo[c] = std::min(lo[c], data[i]);
        hi[c] = std::max(hi[c], data[i]);
      }
      Json min = Json::array(), max = Json::array();
      for (std::size_t c = 0; c < static_cast<std::size_t>(components); ++c) {
        min.push_back(json_float(lo[c]));
        max.push_back(json_float(hi[c]));
      }
      accessor["min"] = min;
      accessor["max"] = max;
    }
    accessors.push_back(accessor);
    return accessors.size() - 1;
  };

  Json meshes = Json::array();
  for (const auto& [mesh_name, primitives] : meshes_) {
    Json json_primitives = Json::array();
    for (const Primitive& p : primitives) {
      const MeshData& m = p.mesh;
      std::vector<float> positions, normals, uvs, colors;
      for (std::size_t i = 0; i < m.positions.size(); ++i) {
        for (const double c : {m.positions[i].x, m.positions[i].y, m.positions[i].z}) {
          positions.push_back(static_cast<float>(c));
        }
        for (const double c : {m.normals[i].x, m.normals[i].y, m.normals[i].z}) {
          normals.push_back(static_cast<float>(c));
        }
        uvs.push_back(static_cast<float>(m.uvs[i].x));
        uvs.push_back(static_cast<float>(m.uvs[i].y));
        if (!m.colors.empty()) {
          for (const double c : {m.colors[i].x, m.colors[i].y, m.colors[i].z}) {
            colors.push_back(static_cast<float>(std::clamp(c, 0.0, 1.0)));
          }
        }
      }
      Json attributes = {{"POSITION", add_float_accessor(positions, 3, true)},
                         {"NORMAL", add_float_accessor(normals, 3, false)},
                         {"TEXCOORD_0", add_float_accessor(uvs, 2, false)}};
      if (!colors.empty()) {
        attributes["COLOR_0"] = add_float_accessor(colors, 3, false);
      }
      // 16-bit indices where they fit (every bundled mesh does), 32-bit otherwise.
      const bool wide = m.positions.size() > 65535;
      std::size_t offset = 0, size = 0;
      if (wide) {
        offset = buffer.append(m.indices);
        size = m.indices.size() * 4;
      } else {
        offset = buffer.append(narrow<std::uint16_t>(m.indices));
        size = m.indices.size() * 2;
      }
      const std::size_t view = add_view(offset, size, kElementArrayBuffer);
      accessors.push_back({{"bufferView", view},
                           {"componentType", wide ? kUnsignedInt : kUnsignedShort},
                           {"count", m.indices.size()},
                           {"type", "SCALAR"}});
      json_primitives.push_back(
          {{"attributes", attributes}, {"indices", accessors.size() - 1}, {"material", p.material}, {"mode", 4}});
    }
    meshes.push_back({{"name", mesh_name}, {"primitives", json_primitives}});
  }
  buffer.pad();

  Json nodes = Json::array();
  for (const Node& node : nodes_) {
    Json j = {{"name", node.desc.name}};
    if (node.desc.mesh >= 0) {
      j["mesh"] = node.desc.mesh;
    }
    if (!node.children.empty()) {
      j["children"] = node.children;
    }
    const Vec3& t = node.desc.translation;
    if (t.x != 0.0 || t.y != 0.0 || t.z != 0.0) {
      j["translation"] = vec(t);
    }
    const Quat& q = node.desc.rotation;
    if (!q.is_identity()) {
      const double n = std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);
      j["rotation"] = Json::array({json_float(q.x / n), json_float(q.y / n), json_float(q.z / n), json_float(q.w / n)});
    }
    const Vec3& s = node.desc.scale;
    if (s.x != 1.0 || s.y != 1.0 || s.z != 1.0) {
      j["scale"] = vec(s);
    }
    nodes.push_back(j);
  }

  Json materials = Json::array();
  for (const MaterialDesc& m : materials_) {
    Json pbr = {{"baseColorFactor",
                 Json::array({json_float(m.base_color.x), json_float(m.base_color.y), json_float(m.base_color.z), 1.0})}};
    if (m.texture >= 0) {
      pbr["baseColorTexture"] = {{"index", m.texture}};
    }
    pbr["metallicFactor"] = json_float(m.metallic);
    pbr["roughnessFactor"] = json_float(m.roughness);
    materials.push_back({{"name", m.name}, {"pbrMetallicRoughness", pbr}});
  }

  Json samplers = Json::array(), images = Json::array(), textures = Json::array();
  for (const SamplerDesc& s : samplers_) {
    samplers.push_back({{"magFilter", s.nearest ? kNearest : kLinear},
                        {"minFilter", s.nearest ? kNearest : kLinearMipmapLinear},
                        {"wrapS", s.repeat ? kRepeat : kClampToEdge},
                        {"wrapT", s.repeat ? kRepeat : kClampToEdge}});
  }
  for (std::size_t i = 0; i < textures_.size(); ++i) {
    const std::string file = name_ + "_" + textures_[i].name + ".png";
    if (!write_png(textures_[i].image, directory / file)) {
      throw std::runtime_error("cannot write " + (directory / file).string());
    }
    written.push_back(file);
    images.push_back({{"name", textures_[i].name}, {"uri", file}});
    textures.push_back({{"name", textures_[i].name}, {"sampler", textures_[i].sampler}, {"source", i}});
  }

  const std::string bin_file = name_ + ".bin";
  write_file(directory / bin_file, buffer.bytes().data(), buffer.bytes().size());
  written.push_back(bin_file);

  Json document = {
      {"asset", {{"version", "2.0"}, {"generator", "synthreg_author_scenes (SynthReg scenes/author_scenes.cpp)"}}},
      {"scene", 0},
      {"scenes", Json::array({{{"name", name_}, {"nodes", roots_}}})},
      {"nodes", nodes},
      {"meshes", meshes},
      {"materials", materials},
  };
  if (!textures_.empty()) {
    document["textures"] = textures;
    document["images"] = images;
    document["samplers"] = samplers;
  }
  document["accessors"] = accessors;
  document["bufferViews"] = views;
  document["buffers"] = Json::array({{{"byteLength", buffer.bytes().size()}, {"uri", bin_file}}});

  const std::string text = document.dump(1) + "\n";
  const std::string gltf_file = name_ + ".gltf";
  write_file(directory / gltf_file, text.data(), text.size());
  written.push_back(gltf_file);
  return written;
}

}  // namespace author
