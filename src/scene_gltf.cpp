// glTF 2.0 scenes (.gltf and .glb) through tinygltf 2.7.
//
// tinygltf is a prebuilt library that trusts parts of its input: it silently defaults
// mistyped properties, indexes image bufferViews without a range check and reads past a GLB
// whose chunk lengths lie. So the container and the JSON are checked here first, and tinygltf
// only ever parses a document whose references and byte ranges are known to be in range.
// Images are taken out of that document and read here, so that a missing or undecodable
// texture is decided by LoadOptions::allow_missing_textures rather than by tinygltf.
//
// Contracts (scene.hpp): positions and normals come out in the world frame. Normals go through
// the inverse-transpose of the node transform and are renormalised; a primitive with any
// normal that is zero or non-finite (before or after the transform) keeps no normals at all,
// a warning says so, and it is shaded with geometric normals. A transform with a negative
// determinant flips the winding so that front faces stay front faces. COLOR_0 and
// baseColorFactor are linear, as glTF defines them; texels stay 8-bit sRGB. Metallic and
// roughness factors and texture are kept for `--shading pbr`, and KHR_lights_punctual lights are
// placed by their nodes (scene_gltf_lights.cpp).
#include <dlfcn.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "scene_gltf_lights.hpp"
#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"
#include "synthreg/scene_references.hpp"

namespace synthreg {

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using Bytes = std::vector<std::uint8_t>;

// ---------------------------------------------------------------------------------------------
// Small helpers

// glTF binary data is little-endian whatever the host is; bytes are assembled one by one so
// that unaligned accessors are not undefined behaviour either.
std::uint16_t load_u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t load_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) | (static_cast<std::uint32_t>(p[2]) << 16) |
         (static_cast<std::uint32_t>(p[3]) << 24);
}
void store_u32(Bytes& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

/// Library messages may quote raw file bytes; keep them printable and one line long enough.
std::string printable(const std::string& text, std::size_t max_length = 400) {
  std::string out;
  for (const char c : text) {
    if (out.size() >= max_length) {
      out += "...";
      break;
    }
    const auto u = static_cast<unsigned char>(c);
    if (c == '\n' || c == '\r') {
      if (!out.empty() && out.back() != ' ') out += "; ";
    } else {
      out += (u < 0x20 || u == 0x7f) ? '?' : c;
    }
  }
  while (!out.empty() && (out.back() == ' ' || out.back() == ';')) out.pop_back();
  return out;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!printable(line).empty()) lines.push_back(printable(line));
  return lines;
}

/// "mesh 3 'Box'" or "mesh 3": the index always, the name when the file has one.
std::string describe(const char* kind, std::size_t index, const std::string& name) {
  std::string s = std::string(kind) + " " + std::to_string(index);
  if (!name.empty()) s += " '" + printable(name, 80) + "'";
  return s;
}

/// Strict RFC 4648 base64 (no whitespace, '=' only as padding). Returns false on any other byte.
bool base64_decode(const std::string& text, std::size_t begin, Bytes* out, std::size_t* decoded_size) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::size_t end = text.size();
  while (end > begin && text[end - 1] == '=' && text.size() - end < 2) --end;
  const std::size_t n = end - begin;
  if (n % 4 == 1) return false;
  for (std::size_t i = begin; i < end; ++i)
    if (value(text[i]) < 0) return false;
  *decoded_size = n / 4 * 3 + (n % 4 == 0 ? 0 : n % 4 - 1);
  if (out == nullptr) return true;
  out->clear();
  out->reserve(*decoded_size);
  std::uint32_t acc = 0;
  int bits = 0;
  for (std::size_t i = begin; i < end; ++i) {
    acc = (acc << 6) | static_cast<std::uint32_t>(value(text[i]));
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out->push_back(static_cast<std::uint8_t>((acc >> bits) & 0xffu));
    }
  }
  return true;
}

/// Percent-decoding of a relative URI reference (RFC 3986); '+' stays a '+'.
std::string percent_decode(const std::string& uri) {
  auto hex = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
  };
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && hex(uri[i + 1]) >= 0 && hex(uri[i + 2]) >= 0) {
      out += static_cast<char>(hex(uri[i + 1]) * 16 + hex(uri[i + 2]));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

/// tinygltf url-decodes external URIs itself (and turns '+' into ' '), so a path handed to it
/// must be escaped for exactly that decoder.
std::string escape_for_tinygltf(const std::string& path) {
  std::string out;
  for (const char c : path) {
    if (c == '%')
      out += "%25";
    else if (c == '+')
      out += "%2B";
    else
      out += c;
  }
  return out;
}

bool has_uri_scheme(const std::string& uri) { return uri.find("://") != std::string::npos; }

std::optional<Bytes> read_whole_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  Bytes bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return std::nullopt;
  return bytes;
}

// ---------------------------------------------------------------------------------------------
// Container: .gltf text or .glb chunks

constexpr std::uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr std::uint32_t kChunkBin = 0x004E4942;   // "BIN\0"

struct Document {
  Json json;
  Bytes bin;  ///< the GLB BIN chunk, empty for .gltf
  bool binary = false;
};

Json parse_json(const std::uint8_t* begin, const std::uint8_t* end, const std::string& file) {
  try {
    Json json = Json::parse(begin, end);
    if (!json.is_object()) throw file_error(file, "", "the glTF document is not a JSON object");
    return json;
  } catch (const Json::exception& e) {
    throw file_error(file, "", "not valid glTF JSON: " + printable(e.what()));
  }
}

Document parse_glb(const Bytes& bytes, const std::string& file) {
  const std::size_t size = bytes.size();
  if (size < 12)
    throw file_error(file, "GLB header", "truncated: the file has " + std::to_string(size) + " bytes, the header alone needs 12");
  if (load_u32(bytes.data()) != kGlbMagic) throw file_error(file, "GLB header", "not a binary glTF file (bad magic)");
  const std::uint32_t version = load_u32(bytes.data() + 4);
  if (version != 2) throw file_error(file, "GLB header", "GLB version " + std::to_string(version) + " is not supported (2 only)");
  const std::size_t length = load_u32(bytes.data() + 8);
  if (length > size)
    throw file_error(file, "GLB header",
                     "truncated: the header says " + std::to_string(length) + " bytes, the file has " + std::to_string(size));
  Document doc;
  doc.binary = true;
  bool have_json = false, have_bin = false;
  std::size_t offset = 12;
  for (int chunk = 0; offset + 8 <= length; ++chunk) {
    const std::size_t chunk_length = load_u32(bytes.data() + offset);
    const std::uint32_t type = load_u32(bytes.data() + offset + 4);
    const std::string element = "GLB chunk " + std::to_string(chunk);
    if (chunk_length > length - offset - 8)
      throw file_error(file, element,
                       "truncated: the chunk needs " + std::to_string(chunk_length) + " bytes, " +
                           std::to_string(length - offset - 8) + " are left");
    const std::uint8_t* data = bytes.data() + offset + 8;
    if (chunk == 0) {
      if (type != kChunkJson) throw file_error(file, element, "the first chunk must be JSON");
      doc.json = parse_json(data, data + chunk_length, file);
      have_json = true;
    } else if (type == kChunkBin && !have_bin) {
      doc.bin.assign(data, data + chunk_length);
      have_bin = true;
    }  // further chunks: the spec says to ignore unknown ones
    offset += 8 + chunk_length;
  }
  if (!have_json) throw file_error(file, "GLB", "truncated: no JSON chunk");
  return doc;
}

/// tinygltf needs a GLB whose chunks are 4-byte aligned; the document is re-serialised after
/// the images have been taken out of it.
Bytes make_glb(std::string json_text, const Bytes& bin) {
  while (json_text.size() % 4 != 0) json_text += ' ';
  Bytes padded_bin = bin;
  while (padded_bin.size() % 4 != 0) padded_bin.push_back(0);
  Bytes out;
  const std::size_t total = 12 + 8 + json_text.size() + (padded_bin.empty() ? 0 : 8 + padded_bin.size());
  out.reserve(total);
  store_u32(out, kGlbMagic);
  store_u32(out, 2);
  store_u32(out, static_cast<std::uint32_t>(total));
  store_u32(out, static_cast<std::uint32_t>(json_text.size()));
  store_u32(out, kChunkJson);
  out.insert(out.end(), json_text.begin(), json_text.end());
  if (!padded_bin.empty()) {
    store_u32(out, static_cast<std::uint32_t>(padded_bin.size()));
    store_u32(out, kChunkBin);
    out.insert(out.end(), padded_bin.begin(), padded_bin.end());
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Document check: types and references, before tinygltf sees anything

class DocumentChecker {
 public:
  DocumentChecker(const Json& root, std::string file, fs::path dir, const Document& doc, bool allow_outside_references)
      : root_(root), file_(std::move(file)), dir_(std::move(dir)), doc_(doc), allow_outside_(allow_outside_references) {}

  /// Throws on the first problem. Returns the absolute path of every external buffer.
  std::map<std::size_t, fs::path> run(std::vector<std::string>& warnings) {
    check_asset();
    check_extensions(warnings);
    for (const char* key : {"scenes", "nodes", "meshes", "accessors", "bufferViews", "buffers", "materials", "textures", "images",
                            "samplers", "cameras", "skins", "animations"})
      check_array_of_objects(key);
    check_scenes();
    check_nodes();
    check_meshes();
    check_accessors();
    check_buffers();
    check_buffer_views();
    check_materials();
    check_textures();
    check_images();
    check_samplers();
    check_buffer_sources();  // last: the only check that touches other files
    return buffer_paths_;
  }

 private:
  static bool is_uint(const Json& j) { return j.is_number_unsigned() || (j.is_number_integer() && j.get<std::int64_t>() >= 0); }

  [[noreturn]] void fail(const std::string& element, const std::string& reason) const {
    throw file_error(file_, element, reason);
  }

  const Json& array(const char* key) const {
    static const Json empty = Json::array();
    const auto it = root_.find(key);
    return it == root_.end() ? empty : *it;
  }
  std::size_t count(const char* key) const { return array(key).size(); }

  std::string element_name(const char* kind, std::size_t i, const Json& obj) const {
    const auto it = obj.find("name");
    return describe(kind, i, it != obj.end() && it->is_string() ? it->get<std::string>() : std::string());
  }

  void check_array_of_objects(const char* key) const {
    const auto it = root_.find(key);
    if (it == root_.end()) return;
    if (!it->is_array()) fail(key, "must be an array, got " + std::string(it->type_name()));
    for (std::size_t i = 0; i < it->size(); ++i) {
      const Json& obj = (*it)[i];
      if (!obj.is_object())
        fail(std::string(key) + "[" + std::to_string(i) + "]", "must be an object, got " + std::string(obj.type_name()));
      const auto name = obj.find("name");
      if (name != obj.end() && !name->is_string())
        fail(std::string(key) + "[" + std::to_string(i) + "]", "'name' must be a string, got " + std::string(name->type_name()));
    }
  }

  std::optional<std::uint64_t> get_uint(const Json& obj, const char* key, const std::string& element, bool required) const {
    const auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) fail(element, std::string("required property '") + key + "' is missing");
      return std::nullopt;
    }
    if (!is_uint(*it))
      fail(element, std::string("'") + key + "' must be a non-negative integer, got " + printable(it->dump(), 40));
    return it->get<std::uint64_t>();
  }

  /// A reference to element `value` of the top-level array `target` (e.g. "accessors").
  void check_ref(std::uint64_t value, const char* target, const std::string& element, const std::string& what) const {
    if (value >= count(target))
      fail(element, what + " = " + std::to_string(value) + " refers to a missing entry of '" + target + "' (the file has " +
                        std::to_string(count(target)) + ")");
  }
  std::optional<std::uint64_t> check_index(const Json& obj, const char* key, const char* target, const std::string& element,
                                           bool required = false) const {
    const auto v = get_uint(obj, key, element, required);
    if (v) check_ref(*v, target, element, std::string("'") + key + "'");
    return v;
  }
  void check_index_array(const Json& obj, const char* key, const char* target, const std::string& element) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return;
    if (!it->is_array()) fail(element, std::string("'") + key + "' must be an array, got " + std::string(it->type_name()));
    for (std::size_t i = 0; i < it->size(); ++i) {
      const Json& v = (*it)[i];
      const std::string what = std::string("'") + key + "'[" + std::to_string(i) + "]";
      if (!is_uint(v)) fail(element, what + " must be a non-negative integer, got " + printable(v.dump(), 40));
      check_ref(v.get<std::uint64_t>(), target, element, what);
    }
  }
  void check_numbers(const Json& obj, const char* key, std::size_t size, const std::string& element) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return;
    if (!it->is_array() || it->size() != size)
      fail(element, std::string("'") + key + "' must be an array of " + std::to_string(size) + " numbers");
    for (const Json& v : *it)
      if (!v.is_number()) fail(element, std::string("'") + key + "' must be an array of " + std::to_string(size) + " numbers");
  }
  void check_type(const Json& obj, const char* key, Json::value_t type, const char* type_label,
                  const std::string& element) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return;
    const bool ok = type == Json::value_t::number_float ? it->is_number() : it->type() == type;
    if (!ok) fail(element, std::string("'") + key + "' must be " + type_label + ", got " + std::string(it->type_name()));
  }

  void check_asset() const {
    const auto asset = root_.find("asset");
    if (asset == root_.end() || !asset->is_object()) fail("asset", "missing: this is not a glTF 2.0 document");
    const auto version = asset->find("version");
    if (version == asset->end() || !version->is_string()) fail("asset", "'version' is missing: this is not a glTF 2.0 document");
    const std::string v = version->get<std::string>();
    if (v.rfind("2.", 0) != 0) fail("asset", "glTF version '" + printable(v, 20) + "' is not supported (2.x only)");
  }

  void check_extensions(std::vector<std::string>& warnings) const {
    for (const char* key : {"extensionsUsed", "extensionsRequired"}) {
      const auto it = root_.find(key);
      if (it == root_.end()) continue;
      if (!it->is_array()) fail(key, "must be an array of strings");
      for (const Json& e : *it) {
        if (!e.is_string()) fail(key, "must be an array of strings");
        const std::string name = e.get<std::string>();
        const bool required = std::string(key) == "extensionsRequired";
        // Material extensions only refine the metallic-roughness model that is read; the
        // punctual lights are read (scene_gltf_lights.cpp).
        const bool harmless = name.rfind("KHR_materials_", 0) == 0 || name == "KHR_lights_punctual";
        if (required && !harmless) fail(key, "the file requires extension '" + printable(name, 80) + "', which is not supported");
        if (!required && name == "KHR_texture_transform")
          warnings.push_back(file_ + ": KHR_texture_transform is ignored: texture coordinates are used untransformed");
      }
    }
  }

  void check_buffers() const {
    const Json& buffers = array("buffers");
    for (std::size_t i = 0; i < buffers.size(); ++i) {
      const Json& b = buffers[i];
      const std::string element = element_name("buffer", i, b);
      const std::uint64_t length = *get_uint(b, "byteLength", element, true);
      if (length == 0) fail(element, "'byteLength' must be at least 1");
      check_type(b, "uri", Json::value_t::string, "a string", element);
      if (b.contains("uri")) continue;
      if (!doc_.binary) fail(element, "has no 'uri' (only a .glb may embed its buffer)");
      if (i != 0) fail(element, "has no 'uri' (only buffer 0 may refer to the GLB binary chunk)");
      if (doc_.bin.size() < length)
        fail(element, "'byteLength' is " + std::to_string(length) + " but the GLB binary chunk has " +
                          std::to_string(doc_.bin.size()) + " bytes");
    }
  }

  /// Data URIs must decode to exactly byteLength bytes and files must exist with that size,
  /// which is what tinygltf demands too; here the message can name the buffer.
  void check_buffer_sources() {
    const Json& buffers = array("buffers");
    for (std::size_t i = 0; i < buffers.size(); ++i) {
      const Json& b = buffers[i];
      if (!b.contains("uri")) continue;
      const std::string element = element_name("buffer", i, b);
      const std::uint64_t length = b.at("byteLength").get<std::uint64_t>();
      const std::string uri = b.at("uri").get<std::string>();
      if (uri.rfind("data:", 0) == 0) {
        static const std::array<std::string, 2> kHeaders = {"data:application/octet-stream;base64,",
                                                            "data:application/gltf-buffer;base64,"};
        const auto header =
            std::find_if(kHeaders.begin(), kHeaders.end(), [&](const std::string& h) { return uri.rfind(h, 0) == 0; });
        if (header == kHeaders.end()) fail(element, "data URI must be 'data:application/octet-stream;base64,...'");
        std::size_t decoded = 0;
        if (!base64_decode(uri, header->size(), nullptr, &decoded)) fail(element, "data URI is not valid base64");
        if (decoded != length)
          fail(element, "data URI holds " + std::to_string(decoded) + " bytes but 'byteLength' is " + std::to_string(length));
        continue;
      }
      if (has_uri_scheme(uri)) fail(element, "URI '" + printable(uri, 120) + "' is not a relative file reference");
      std::string refused;
      const std::optional<fs::path> resolved = resolve_reference({dir_, allow_outside_}, percent_decode(uri), refused);
      if (!resolved) fail(element, refused + outside_reference_hint());
      const fs::path& path = *resolved;
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) fail(element, "file '" + path.string() + "' not found");
      const std::uintmax_t size = fs::file_size(path, ec);
      if (ec) fail(element, "cannot read file '" + path.string() + "'");
      if (size != length)
        fail(element,
             "file '" + path.string() + "' has " + std::to_string(size) + " bytes but 'byteLength' is " + std::to_string(length));
      buffer_paths_[i] = path;
    }
  }

  void check_buffer_views() const {
    const Json& views = array("bufferViews");
    const Json& buffers = array("buffers");
    for (std::size_t i = 0; i < views.size(); ++i) {
      const Json& v = views[i];
      const std::string element = element_name("bufferView", i, v);
      const std::uint64_t buffer = *check_index(v, "buffer", "buffers", element, true);
      const std::uint64_t length = *get_uint(v, "byteLength", element, true);
      if (length == 0) fail(element, "'byteLength' must be at least 1");
      const std::uint64_t offset = get_uint(v, "byteOffset", element, false).value_or(0);
      if (const auto stride = get_uint(v, "byteStride", element, false);
          stride && (*stride < 4 || *stride > 252 || *stride % 4 != 0))
        fail(element, "'byteStride' " + std::to_string(*stride) + " must be a multiple of 4 in [4, 252]");
      const std::uint64_t buffer_length = buffers.at(buffer).at("byteLength").get<std::uint64_t>();
      if (offset > buffer_length || length > buffer_length - offset)
        fail(element, "bytes [" + std::to_string(offset) + ", " + std::to_string(offset + length) +
                          ") extend past the end of buffer " + std::to_string(buffer) + " (" + std::to_string(buffer_length) +
                          " bytes)");
    }
  }

  void check_accessors() const {
    const Json& accessors = array("accessors");
    for (std::size_t i = 0; i < accessors.size(); ++i) {
      const Json& a = accessors[i];
      const std::string element = element_name("accessor", i, a);
      check_index(a, "bufferView", "bufferViews", element);
      get_uint(a, "byteOffset", element, false);
      const std::uint64_t type = *get_uint(a, "componentType", element, true);
      if (type != TINYGLTF_COMPONENT_TYPE_BYTE && type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
          type != TINYGLTF_COMPONENT_TYPE_SHORT && type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
          type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT && type != TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail(element, "'componentType' " + std::to_string(type) + " is not a glTF component type");
      if (*get_uint(a, "count", element, true) == 0) fail(element, "'count' must be at least 1");
      const auto kind = a.find("type");
      static const std::array<const char*, 7> kTypes = {"SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4"};
      if (kind == a.end() || !kind->is_string() ||
          std::none_of(kTypes.begin(), kTypes.end(), [&](const char* t) { return kind->get<std::string>() == t; }))
        fail(element, "'type' must be one of SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3, MAT4");
      check_type(a, "normalized", Json::value_t::boolean, "a boolean", element);
      check_type(a, "sparse", Json::value_t::object, "an object", element);
    }
  }

  void check_meshes() const {
    const Json& meshes = array("meshes");
    for (std::size_t m = 0; m < meshes.size(); ++m) {
      const std::string element = element_name("mesh", m, meshes[m]);
      const auto prims = meshes[m].find("primitives");
      if (prims == meshes[m].end() || !prims->is_array() || prims->empty())
        fail(element, "'primitives' must be a non-empty array");
      for (std::size_t p = 0; p < prims->size(); ++p) {
        const Json& prim = (*prims)[p];
        const std::string pe = element + " primitive " + std::to_string(p);
        if (!prim.is_object()) fail(pe, "must be an object");
        const auto attributes = prim.find("attributes");
        if (attributes == prim.end() || !attributes->is_object()) fail(pe, "'attributes' must be an object");
        for (auto it = attributes->begin(); it != attributes->end(); ++it) {
          if (!is_uint(it.value())) fail(pe, "attribute " + printable(it.key(), 40) + " must be an accessor index");
          check_ref(it.value().get<std::uint64_t>(), "accessors", pe, "attribute " + printable(it.key(), 40));
        }
        check_index(prim, "indices", "accessors", pe);
        check_index(prim, "material", "materials", pe);
        if (const auto mode = get_uint(prim, "mode", pe, false); mode && *mode > 6)
          fail(pe, "'mode' " + std::to_string(*mode) + " is not a glTF primitive mode");
      }
    }
  }

  void check_nodes() const {
    const Json& nodes = array("nodes");
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const Json& n = nodes[i];
      const std::string element = element_name("node", i, n);
      check_index_array(n, "children", "nodes", element);
      check_index(n, "mesh", "meshes", element);
      check_index(n, "camera", "cameras", element);
      check_index(n, "skin", "skins", element);
      check_numbers(n, "matrix", 16, element);
      check_numbers(n, "translation", 3, element);
      check_numbers(n, "rotation", 4, element);
      check_numbers(n, "scale", 3, element);
    }
  }

  void check_scenes() const {
    const Json& scenes = array("scenes");
    for (std::size_t i = 0; i < scenes.size(); ++i)
      check_index_array(scenes[i], "nodes", "nodes", element_name("scene", i, scenes[i]));
    check_index(root_, "scene", "scenes", "document");
  }

  void check_texture_info(const Json& owner, const char* key, const std::string& element) const {
    const auto it = owner.find(key);
    if (it == owner.end()) return;
    const std::string te = element + " " + key;
    if (!it->is_object()) fail(te, "must be an object, got " + std::string(it->type_name()));
    check_index(*it, "index", "textures", te, true);
    get_uint(*it, "texCoord", te, false);
    check_type(*it, "scale", Json::value_t::number_float, "a number", te);
    check_type(*it, "strength", Json::value_t::number_float, "a number", te);
    check_type(*it, "extensions", Json::value_t::object, "an object", te);
  }

  void check_materials() const {
    const Json& materials = array("materials");
    for (std::size_t i = 0; i < materials.size(); ++i) {
      const Json& m = materials[i];
      const std::string element = element_name("material", i, m);
      for (const char* key : {"normalTexture", "occlusionTexture", "emissiveTexture"}) check_texture_info(m, key, element);
      const auto pbr = m.find("pbrMetallicRoughness");
      if (pbr == m.end()) continue;
      if (!pbr->is_object()) fail(element, "'pbrMetallicRoughness' must be an object, got " + std::string(pbr->type_name()));
      check_numbers(*pbr, "baseColorFactor", 4, element);
      check_texture_info(*pbr, "baseColorTexture", element);
      check_texture_info(*pbr, "metallicRoughnessTexture", element);
    }
  }

  void check_textures() const {
    const Json& textures = array("textures");
    for (std::size_t i = 0; i < textures.size(); ++i) {
      const std::string element = element_name("texture", i, textures[i]);
      check_index(textures[i], "source", "images", element);
      check_index(textures[i], "sampler", "samplers", element);
    }
  }

  void check_images() const {
    const Json& images = array("images");
    for (std::size_t i = 0; i < images.size(); ++i) {
      const Json& im = images[i];
      const std::string element = element_name("image", i, im);
      const bool has_uri = im.contains("uri"), has_view = im.contains("bufferView");
      if (has_uri == has_view) fail(element, "must have exactly one of 'uri' and 'bufferView'");
      check_type(im, "uri", Json::value_t::string, "a string", element);
      check_type(im, "mimeType", Json::value_t::string, "a string", element);
      check_index(im, "bufferView", "bufferViews", element);
    }
  }

  void check_samplers() const {
    const Json& samplers = array("samplers");
    for (std::size_t i = 0; i < samplers.size(); ++i) {
      const std::string element = element_name("sampler", i, samplers[i]);
      for (const char* key : {"magFilter", "minFilter", "wrapS", "wrapT"}) get_uint(samplers[i], key, element, false);
    }
  }

  const Json& root_;
  std::string file_;
  fs::path dir_;
  const Document& doc_;
  bool allow_outside_;
  std::map<std::size_t, fs::path> buffer_paths_;
};

// ---------------------------------------------------------------------------------------------
// tinygltf

/// Debian's libdraco (a dependency of assimp) carries its own, ABI-incompatible copy of
/// tinygltf with the same exported names, and libtinygltf calls even its own functions through
/// the PLT. Whichever library comes first in the link order then serves every tinygltf call,
/// and with libdraco first tinygltf corrupts the heap. synthreg_core must link TinyGLTF before
/// assimp; this turns a wrong order into an error instead of a crash.
std::string tinygltf_shadowed_by() {
  static const std::string culprit = []() -> std::string {
    Dl_info self{};
    const bool have_self = dladdr(reinterpret_cast<void*>(&printable), &self) != 0 && self.dli_fname != nullptr;
    for (const char* symbol :
         {"_ZN8tinygltf8TinyGLTF14LoadFromStringEPNS_5ModelEPNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEES9_PKcjRKS8_j",
          "_ZN8tinygltf8TinyGLTF19LoadASCIIFromStringEPNS_5ModelEPNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEES9_"
          "PKcjRKS8_j",
          "_ZN8tinygltf8TinyGLTF20LoadBinaryFromMemoryEPNS_5ModelEPNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEES9_"
          "PKhjRKS8_j",
          "_ZN8tinygltf13LoadImageDataEPNS_5ImageEiPNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEES8_iiPKhiPv"}) {
      void* address = dlsym(RTLD_DEFAULT, symbol);
      Dl_info info{};
      if (address == nullptr || dladdr(address, &info) == 0 || info.dli_fname == nullptr) continue;
      const std::string object = info.dli_fname;
      const bool ours = have_self && object == self.dli_fname;  // tinygltf linked statically
      if (!ours && fs::path(object).filename().string().find("tinygltf") == std::string::npos) return object;
    }
    return {};
  }();
  return culprit;
}

bool refuse_image(tinygltf::Image*, const int, std::string* err, std::string*, int, int, const unsigned char*, int, void*) {
  if (err) *err += "images are read by synthreg, not by tinygltf\n";
  return false;
}

/// Parses the checked document. `json` has no "images" and absolute, escaped buffer URIs.
tinygltf::Model run_tinygltf(const Json& json, const Document& doc, const std::string& file, std::vector<std::string>& warnings) {
  if (const std::string culprit = tinygltf_shadowed_by(); !culprit.empty())
    throw file_error(file, "",
                     "tinygltf is shadowed by the incompatible copy inside " + culprit +
                         " (link synthreg_core with TinyGLTF::TinyGLTF before assimp::assimp)");
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&refuse_image, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const std::string text = json.dump();
  bool ok = false;
  // Buffer URIs are absolute already, so no base directory: tinygltf must not search for files.
  if (doc.binary) {
    const Bytes glb = make_glb(text, doc.bin);
    if (glb.size() > std::numeric_limits<unsigned int>::max())
      throw file_error(file, "", "files of 4 GiB or more are not supported");
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, glb.data(), static_cast<unsigned int>(glb.size()), "");
  } else {
    if (text.size() > std::numeric_limits<unsigned int>::max())
      throw file_error(file, "", "files of 4 GiB or more are not supported");
    ok = loader.LoadASCIIFromString(&model, &err, &warn, text.data(), static_cast<unsigned int>(text.size()), "");
  }
  if (!ok) {
    std::string reason = "tinygltf: " + (err.empty() ? std::string("load failed") : printable(err));
    if (!warn.empty()) reason += " (warnings: " + printable(warn) + ")";
    throw file_error(file, "", reason);
  }
  for (const std::string& line : split_lines(warn)) warnings.push_back(file + ": tinygltf: " + line);
  return model;
}

// ---------------------------------------------------------------------------------------------
// Accessors

std::size_t component_size(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
      return 8;
    default:
      return 0;
  }
}

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
    case TINYGLTF_TYPE_MAT2:
      return 4;
    case TINYGLTF_TYPE_MAT3:
      return 9;
    case TINYGLTF_TYPE_MAT4:
      return 16;
    default:
      return 0;
  }
}

std::string component_type_name(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return "BYTE";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return "UNSIGNED_BYTE";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return "SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return "UNSIGNED_INT";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return "FLOAT";
    default:
      return "component type " + std::to_string(type);
  }
}

std::string type_name(int components) { return components == 1 ? "SCALAR" : "VEC" + std::to_string(components); }

/// The checked byte range of one accessor.
struct AccessorSpan {
  const std::uint8_t* base = nullptr;  ///< nullptr: no bufferView, every element is zero
  std::size_t count = 0;
  std::size_t stride = 0;
  int component_type = 0;
  int components = 0;
  bool normalized = false;
};

class AccessorReader {
 public:
  AccessorReader(const tinygltf::Model& model, std::string file) : model_(model), file_(std::move(file)) {}

  /// `element` names the primitive, `semantic` the attribute; both go into every message.
  AccessorSpan locate(int index, const std::string& element, const std::string& semantic) const {
    const std::string what = "accessor " + std::to_string(index) + " (" + semantic + ")";
    if (index < 0 || static_cast<std::size_t>(index) >= model_.accessors.size())
      throw file_error(file_, element, what + " does not exist");
    const tinygltf::Accessor& a = model_.accessors[static_cast<std::size_t>(index)];
    if (a.sparse.isSparse) throw file_error(file_, element, what + " is sparse; sparse accessors are not supported");
    AccessorSpan span;
    span.count = a.count;
    span.component_type = a.componentType;
    span.components = component_count(a.type);
    span.normalized = a.normalized;
    const std::size_t element_size = component_size(a.componentType) * static_cast<std::size_t>(span.components);
    if (element_size == 0) throw file_error(file_, element, what + " has an unknown type");
    if (a.bufferView < 0) return span;
    if (static_cast<std::size_t>(a.bufferView) >= model_.bufferViews.size())
      throw file_error(file_, element, what + " refers to missing bufferView " + std::to_string(a.bufferView));
    const tinygltf::BufferView& view = model_.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const std::string view_name = "bufferView " + std::to_string(a.bufferView);
    if (view.buffer < 0 || static_cast<std::size_t>(view.buffer) >= model_.buffers.size())
      throw file_error(file_, element, what + ": " + view_name + " refers to missing buffer " + std::to_string(view.buffer));
    const std::vector<unsigned char>& data = model_.buffers[static_cast<std::size_t>(view.buffer)].data;
    const std::string buffer_name = "buffer " + std::to_string(view.buffer);
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      throw file_error(file_, element, what + ": " + view_name + " extends past the end of " + buffer_name);
    span.stride = view.byteStride != 0 ? view.byteStride : element_size;
    if (span.stride < element_size)
      throw file_error(file_, element,
                       what + ": byteStride " + std::to_string(span.stride) + " of " + view_name +
                           " is smaller than one element (" + std::to_string(element_size) + " bytes)");
    // needed = byteOffset + stride * (count - 1) + element_size, computed without overflow.
    const std::size_t available = view.byteLength;
    const bool fits =
        span.count == 0 || (a.byteOffset <= available && span.count - 1 <= (available - a.byteOffset) / span.stride &&
                            element_size <= available - a.byteOffset - (span.count - 1) * span.stride);
    if (!fits)
      throw file_error(file_, element,
                       what + " reads past the end of " + view_name + " of " + buffer_name + " (" + std::to_string(span.count) +
                           " elements of " + std::to_string(element_size) + " bytes, stride " + std::to_string(span.stride) +
                           ", from byte " + std::to_string(a.byteOffset) + " of " + std::to_string(available) + ")");
    span.base = data.data() + view.byteOffset + a.byteOffset;
    return span;
  }

  /// Floats of an attribute; `allow_normalized` admits normalized UNSIGNED_BYTE / UNSIGNED_SHORT.
  std::vector<float> floats(int index, const std::string& element, const std::string& semantic,
                            std::initializer_list<int> components, bool allow_normalized) const {
    const AccessorSpan span = locate(index, element, semantic);
    const bool type_ok = std::find(components.begin(), components.end(), span.components) != components.end();
    const bool component_ok =
        span.component_type == TINYGLTF_COMPONENT_TYPE_FLOAT || (allow_normalized && span.normalized &&
                                                                 (span.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                                                                  span.component_type == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT));
    if (!type_ok || !component_ok) {
      std::string expected;
      for (const int c : components) expected += (expected.empty() ? "" : " or ") + type_name(c);
      expected += allow_normalized ? " of FLOAT or normalized UNSIGNED_BYTE/UNSIGNED_SHORT" : " of FLOAT";
      throw file_error(file_, element,
                       "accessor " + std::to_string(index) + " (" + semantic + ") must be " + expected + ", got " +
                           type_name(span.components) + " of " + (span.normalized ? "normalized " : "") +
                           component_type_name(span.component_type));
    }
    const auto n = static_cast<std::size_t>(span.components);
    std::vector<float> out(span.count * n, 0.f);
    if (span.base == nullptr) return out;
    const std::size_t size = component_size(span.component_type);
    for (std::size_t i = 0; i < span.count; ++i) {
      const std::uint8_t* p = span.base + i * span.stride;
      for (std::size_t c = 0; c < n; ++c) {
        const std::uint8_t* q = p + c * size;
        float v = 0.f;
        switch (span.component_type) {
          case TINYGLTF_COMPONENT_TYPE_FLOAT:
            v = std::bit_cast<float>(load_u32(q));
            break;
          case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
            v = static_cast<float>(*q) / 255.f;
            break;
          default:
            v = static_cast<float>(load_u16(q)) / 65535.f;
            break;
        }
        out[i * n + c] = v;
      }
    }
    return out;
  }

  std::vector<std::uint32_t> indices(int index, const std::string& element) const {
    const AccessorSpan span = locate(index, element, "indices");
    const std::string what = "accessor " + std::to_string(index) + " (indices)";
    if (span.components != 1 || span.normalized ||
        (span.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
         span.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
         span.component_type != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT))
      throw file_error(file_, element,
                       what + " must be SCALAR of UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT, got " +
                           type_name(span.components) + " of " + component_type_name(span.component_type));
    std::vector<std::uint32_t> out(span.count, 0);
    if (span.base == nullptr) return out;
    for (std::size_t i = 0; i < span.count; ++i) {
      const std::uint8_t* p = span.base + i * span.stride;
      switch (span.component_type) {
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          out[i] = *p;
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
          out[i] = load_u16(p);
          break;
        default:
          out[i] = load_u32(p);
          break;
      }
    }
    return out;
  }

 private:
  const tinygltf::Model& model_;
  std::string file_;
};

// ---------------------------------------------------------------------------------------------
// Images and textures

struct DecodedImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
};

/// 1 to 4 channels of 8 or 16 bits to 8-bit RGBA. tinygltf's decoder hands over RGBA today;
/// the other layouts are what it returns when it preserves channels, so they are handled too.
/// Grey replicates into RGB; a missing alpha is opaque; 16-bit values are rounded to 8 bits.
std::optional<DecodedImage> to_rgba8(const tinygltf::Image& image, std::string& reason) {
  const int comp = image.component;
  const int bits = image.bits;
  if (image.width <= 0 || image.height <= 0 || comp < 1 || comp > 4 || (bits != 8 && bits != 16)) {
    reason = "decoded to an unsupported layout (" + std::to_string(comp) + " channels of " + std::to_string(bits) + " bits)";
    return std::nullopt;
  }
  const std::size_t pixels = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  const auto channels = static_cast<std::size_t>(comp);
  const std::size_t bytes_per_channel = static_cast<std::size_t>(bits) / 8;
  if (image.image.size() != pixels * channels * bytes_per_channel) {
    reason = "decoder returned " + std::to_string(image.image.size()) + " bytes for " + std::to_string(image.width) + "x" +
             std::to_string(image.height);
    return std::nullopt;
  }
  auto channel = [&](std::size_t pixel, std::size_t c) -> std::uint8_t {
    const std::size_t i = pixel * channels + c;
    if (bits == 8) return image.image[i];
    std::uint16_t v = 0;  // stb leaves 16-bit samples in host order
    std::memcpy(&v, image.image.data() + 2 * i, 2);
    return static_cast<std::uint8_t>((static_cast<std::uint32_t>(v) * 255u + 32767u) / 65535u);
  };
  DecodedImage out;
  out.width = image.width;
  out.height = image.height;
  out.rgba.resize(pixels * 4);
  for (std::size_t p = 0; p < pixels; ++p) {
    std::uint8_t* dst = out.rgba.data() + 4 * p;
    if (comp <= 2) {
      dst[0] = dst[1] = dst[2] = channel(p, 0);
      dst[3] = comp == 2 ? channel(p, 1) : 255;
    } else {
      for (std::size_t c = 0; c < 3; ++c) dst[c] = channel(p, c);
      dst[3] = comp == 4 ? channel(p, 3) : 255;
    }
  }
  return out;
}

Wrap to_wrap(int mode, const std::string& where, std::vector<std::string>& warnings) {
  switch (mode) {
    case TINYGLTF_TEXTURE_WRAP_REPEAT:
      return Wrap::kRepeat;
    case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
      return Wrap::kClampToEdge;
    case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
      return Wrap::kMirroredRepeat;
    default:
      warnings.push_back(where + ": wrap mode " + std::to_string(mode) + " is not a glTF wrap mode; REPEAT is used");
      return Wrap::kRepeat;
  }
}

// ---------------------------------------------------------------------------------------------
// The conversion of a parsed document into a Scene

class Converter {
 public:
  Converter(const tinygltf::Model& model, const Json& images, const gltf::PunctualLights& lights, const std::string& file,
            const fs::path& dir, const LoadOptions& options, Scene& scene)
      : model_(model), images_(images), lights_(lights), file_(file), dir_(dir), options_(options), scene_(scene),
        reader_(model, file) {}

  void run() {
    convert_materials();
    traverse(roots());
  }

 private:
  [[noreturn]] void fail(const std::string& element, const std::string& reason) const {
    throw file_error(file_, element, reason);
  }
  void warn(const std::string& element, const std::string& reason) {
    scene_.warnings.push_back(file_ + ": " + element + ": " + reason);
  }

  // -- materials ------------------------------------------------------------------------------

  void convert_materials() {
    for (std::size_t i = 0; i < model_.materials.size(); ++i) {
      const tinygltf::Material& gm = model_.materials[i];
      const std::string element = describe("material", i, gm.name);
      Material m;
      m.name = gm.name.empty() ? "material[" + std::to_string(i) + "]" : gm.name;
      const std::vector<double>& f = gm.pbrMetallicRoughness.baseColorFactor;
      if (f.size() != 4) fail(element, "baseColorFactor must have 4 components");
      for (std::size_t c = 0; c < 4; ++c) {
        if (!std::isfinite(f[c])) fail(element, "baseColorFactor is not finite");
        m.base_color[static_cast<Eigen::Index>(c)] = static_cast<float>(f[c]);
      }
      if (gm.extensions.count("KHR_materials_pbrSpecularGlossiness") != 0)
        warn(element, "KHR_materials_pbrSpecularGlossiness is ignored; the metallic-roughness base colour is used");
      const tinygltf::TextureInfo& info = gm.pbrMetallicRoughness.baseColorTexture;
      if (info.index >= 0) {
        if (info.texCoord != 0 && info.texCoord != 1) {
          warn(element, "baseColorTexture reads TEXCOORD_" + std::to_string(info.texCoord) +
                            ", only 0 and 1 are supported; texture dropped");
        } else {
          m.base_color_texture = texture(info.index, element);
          m.texcoord = info.texCoord;
        }
      }
      convert_metallic_roughness(gm.pbrMetallicRoughness, gm.extensions, element, m);
      scene_.materials.push_back(std::move(m));
    }
  }

  /// glTF 2.0 §3.9.2: metallicFactor and roughnessFactor in [0, 1] (default 1); the texture's
  /// G channel scales roughness and B metallic, its texels linear. KHR_materials_specular's
  /// specularFactor weights the dielectric lobe (its specularColor and textures are ignored).
  void convert_metallic_roughness(const tinygltf::PbrMetallicRoughness& pbr, const tinygltf::ExtensionMap& extensions,
                                  const std::string& element, Material& m) {
    const auto factor = [&](double v, const char* key) {
      if (!std::isfinite(v) || v < 0.0 || v > 1.0) fail(element, std::string(key) + " must be in [0, 1]");
      return static_cast<float>(v);
    };
    m.metallic = factor(pbr.metallicFactor, "metallicFactor");
    m.roughness = factor(pbr.roughnessFactor, "roughnessFactor");
    if (const auto it = extensions.find("KHR_materials_specular"); it != extensions.end() && it->second.Has("specularFactor")) {
      const tinygltf::Value& v = it->second.Get("specularFactor");
      if (!v.IsNumber()) fail(element, "KHR_materials_specular specularFactor must be a number");
      m.specular = factor(v.GetNumberAsDouble(), "KHR_materials_specular specularFactor");
    }
    const tinygltf::TextureInfo& info = pbr.metallicRoughnessTexture;
    if (info.index < 0) return;
    if (info.texCoord != 0 && info.texCoord != 1) {
      warn(element, "metallicRoughnessTexture reads TEXCOORD_" + std::to_string(info.texCoord) +
                        ", only 0 and 1 are supported; texture dropped");
      return;
    }
    m.metallic_roughness_texture = texture(info.index, element);
    m.metallic_roughness_texcoord = info.texCoord;
  }

  /// Index into Scene::textures for glTF texture `index`, or -1 when its image is dropped.
  int texture(int index, const std::string& material) {
    if (const auto it = texture_index_.find(index); it != texture_index_.end()) return it->second;
    if (index < 0 || static_cast<std::size_t>(index) >= model_.textures.size())
      fail(material, "texture " + std::to_string(index) + " does not exist");
    const tinygltf::Texture& gt = model_.textures[static_cast<std::size_t>(index)];
    const std::string element = "texture " + std::to_string(index);
    int result = -1;
    std::string name;
    if (gt.source < 0) {
      missing_texture(element, "has no image source");
    } else if (const DecodedImage* image = decode_image(gt.source, name); image != nullptr) {
      Texture t;
      t.name = name;
      t.width = image->width;
      t.height = image->height;
      t.rgba = image->rgba;
      if (gt.sampler >= 0) {
        if (static_cast<std::size_t>(gt.sampler) >= model_.samplers.size())
          fail(element, "sampler " + std::to_string(gt.sampler) + " does not exist");
        const tinygltf::Sampler& s = model_.samplers[static_cast<std::size_t>(gt.sampler)];
        const std::string where = file_ + ": sampler " + std::to_string(gt.sampler);
        t.wrap_s = to_wrap(s.wrapS, where, scene_.warnings);
        t.wrap_t = to_wrap(s.wrapT, where, scene_.warnings);
        t.nearest = s.magFilter == TINYGLTF_TEXTURE_FILTER_NEAREST;
      }
      result = static_cast<int>(scene_.textures.size());
      scene_.textures.push_back(std::move(t));
    }
    texture_index_[index] = result;
    return result;
  }

  void missing_texture(const std::string& element, const std::string& reason) {
    if (!options_.allow_missing_textures) fail(element, reason);
    warn(element, reason + "; the texture is dropped and the material keeps its base colour");
  }

  /// Decoded pixels of image `index` (cached), or nullptr once missing_texture() has let it go.
  const DecodedImage* decode_image(int index, std::string& name) {
    const auto i = static_cast<std::size_t>(index);
    if (i >= images_.size()) fail("image " + std::to_string(index), "does not exist");
    const Json& info = images_[i];
    const std::string uri = info.contains("uri") ? info["uri"].get<std::string>() : std::string();
    const std::string label = info.contains("name") ? info["name"].get<std::string>() : std::string();
    const std::string element = describe("image", i, label.empty() && uri.rfind("data:", 0) != 0 ? uri : label);
    name = !uri.empty() && uri.rfind("data:", 0) != 0 ? percent_decode(uri)
           : !label.empty()                           ? label
                                                      : "image[" + std::to_string(i) + "]";
    if (const auto it = images_done_.find(index); it != images_done_.end()) return it->second ? &*it->second : nullptr;
    std::string reason;
    std::optional<DecodedImage> decoded = load_image(i, info, uri, reason);
    if (!decoded) missing_texture(element, reason);
    auto& slot = images_done_[index];
    slot = std::move(decoded);
    return slot ? &*slot : nullptr;
  }

  std::optional<DecodedImage> load_image(std::size_t index, const Json& info, const std::string& uri, std::string& reason) const {
    const auto failed = [&reason](std::string why) {
      reason = std::move(why);
      return std::optional<DecodedImage>();
    };
    Bytes owned;
    const std::uint8_t* data = nullptr;
    std::size_t size = 0;
    if (info.contains("bufferView")) {
      const auto v = info["bufferView"].get<std::size_t>();
      if (v >= model_.bufferViews.size()) return failed("bufferView " + std::to_string(v) + " does not exist");
      const tinygltf::BufferView& view = model_.bufferViews[v];
      if (view.buffer < 0 || static_cast<std::size_t>(view.buffer) >= model_.buffers.size())
        return failed("bufferView " + std::to_string(v) + " has no buffer");
      const auto& buffer = model_.buffers[static_cast<std::size_t>(view.buffer)].data;
      if (view.byteOffset > buffer.size() || view.byteLength > buffer.size() - view.byteOffset)
        return failed("bufferView " + std::to_string(v) + " extends past the end of its buffer");
      data = buffer.data() + view.byteOffset;
      size = view.byteLength;
    } else if (uri.rfind("data:", 0) == 0) {
      static const std::string kBase64 = ";base64";
      const std::size_t comma = uri.find(',');
      if (comma == std::string::npos || comma < 5 + kBase64.size() ||
          uri.compare(comma - kBase64.size(), kBase64.size(), kBase64) != 0)
        return failed("data URI is not base64-encoded");
      std::size_t decoded = 0;
      if (!base64_decode(uri, comma + 1, &owned, &decoded)) return failed("data URI is not valid base64");
      data = owned.data();
      size = owned.size();
    } else {
      if (has_uri_scheme(uri)) return failed("URI is not a relative file reference");
      std::string refused;
      const std::optional<fs::path> resolved =
          resolve_reference({dir_, options_.allow_outside_references}, percent_decode(uri), refused);
      if (!resolved) return failed(refused + outside_reference_hint());
      const fs::path& path = *resolved;
      std::error_code ec;
      if (!fs::is_regular_file(path, ec)) return failed("file '" + path.string() + "' not found");
      std::optional<Bytes> bytes = read_whole_file(path);
      if (!bytes) return failed("cannot read file '" + path.string() + "'");
      owned = std::move(*bytes);
      data = owned.data();
      size = owned.size();
    }
    if (size == 0) return failed("image data is empty");
    if (size > static_cast<std::size_t>(INT_MAX)) return failed("image data is larger than 2 GiB");
    // tinygltf's stb_image decoder (no options: it expands every layout to RGBA, 8 or 16 bits).
    tinygltf::Image image;
    std::string err, warn;
    if (!tinygltf::LoadImageData(&image, static_cast<int>(index), &err, &warn, 0, 0, data, static_cast<int>(size), nullptr))
      return failed("cannot decode the image: " + printable(err));
    return to_rgba8(image, reason);
  }

  // -- nodes ----------------------------------------------------------------------------------

  std::vector<int> roots() const {
    if (model_.defaultScene >= 0 || !model_.scenes.empty()) {
      const auto s = static_cast<std::size_t>(std::max(model_.defaultScene, 0));
      if (s >= model_.scenes.size()) fail("document", "default scene " + std::to_string(s) + " does not exist");
      return model_.scenes[s].nodes;
    }
    std::vector<bool> is_child(model_.nodes.size(), false);
    for (const tinygltf::Node& n : model_.nodes)
      for (const int c : n.children)
        if (c >= 0 && static_cast<std::size_t>(c) < is_child.size()) is_child[static_cast<std::size_t>(c)] = true;
    std::vector<int> out;
    for (std::size_t i = 0; i < model_.nodes.size(); ++i)
      if (!is_child[i]) out.push_back(static_cast<int>(i));
    return out;
  }

  /// glTF: a column-major matrix, or T * R * S with a unit quaternion (x, y, z, w).
  Mat4d local_transform(std::size_t index) const {
    const tinygltf::Node& n = model_.nodes[index];
    const std::string element = describe("node", index, n.name);
    Mat4d T_parent_node = Mat4d::Identity();
    auto all_finite = [](const std::vector<double>& v) {
      return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
    };
    if (!n.matrix.empty()) {
      if (n.matrix.size() != 16 || !all_finite(n.matrix)) fail(element, "'matrix' must be 16 finite numbers");
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) T_parent_node(r, c) = n.matrix[static_cast<std::size_t>(4 * c + r)];
      if ((T_parent_node.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6)
        fail(element, "'matrix' is not affine (its last row must be 0 0 0 1)");
      T_parent_node.row(3) = Eigen::RowVector4d(0, 0, 0, 1);
      return T_parent_node;
    }
    Vec3d t = Vec3d::Zero(), s = Vec3d::Ones();
    Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
    if (!n.translation.empty()) {
      if (n.translation.size() != 3 || !all_finite(n.translation)) fail(element, "'translation' must be 3 finite numbers");
      t = Vec3d(n.translation[0], n.translation[1], n.translation[2]);
    }
    if (!n.rotation.empty()) {
      if (n.rotation.size() != 4 || !all_finite(n.rotation)) fail(element, "'rotation' must be 4 finite numbers");
      q = Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
      if (!(q.norm() > 1e-12)) fail(element, "'rotation' is a zero quaternion");
      q.normalize();  // exporters write unit quaternions to a few digits only
    }
    if (!n.scale.empty()) {
      if (n.scale.size() != 3 || !all_finite(n.scale)) fail(element, "'scale' must be 3 finite numbers");
      s = Vec3d(n.scale[0], n.scale[1], n.scale[2]);
    }
    T_parent_node.topLeftCorner<3, 3>() = q.toRotationMatrix() * s.asDiagonal();
    T_parent_node.topRightCorner<3, 1>() = t;
    return T_parent_node;
  }

  /// Depth-first, pre-order, without recursion (so a deep hierarchy cannot overflow the stack).
  void traverse(const std::vector<int>& roots) {
    struct Frame {
      int node;
      Mat4d T_world_parent;
      bool leaving;
    };
    const std::size_t n = model_.nodes.size();
    std::vector<bool> visited(n, false), on_path(n, false);
    std::vector<Frame> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, Mat4d::Identity(), false});
    while (!stack.empty()) {
      const Frame frame = stack.back();
      stack.pop_back();
      if (frame.node < 0 || static_cast<std::size_t>(frame.node) >= n)
        fail("document", "node " + std::to_string(frame.node) + " does not exist");
      const auto index = static_cast<std::size_t>(frame.node);
      if (frame.leaving) {
        on_path[index] = false;
        continue;
      }
      const tinygltf::Node& node = model_.nodes[index];
      const std::string element = describe("node", index, node.name);
      if (visited[index]) fail(element, "is reached twice from the scene (a node may have only one parent)");
      visited[index] = on_path[index] = true;
      const Mat4d T_world_node = frame.T_world_parent * local_transform(index);
      if (node.mesh >= 0) add_instance(index, T_world_node);
      if (index < lights_.node_light.size() && lights_.node_light[index] >= 0)
        scene_.lights.push_back(gltf::place_light(lights_.definitions[static_cast<std::size_t>(lights_.node_light[index])],
                                                  T_world_node, file_, element));
      stack.push_back({frame.node, Mat4d::Identity(), true});
      for (auto it = node.children.rbegin(); it != node.children.rend(); ++it) {
        const int c = *it;
        if (c < 0 || static_cast<std::size_t>(c) >= n) fail(element, "child " + std::to_string(c) + " does not exist");
        if (on_path[static_cast<std::size_t>(c)])
          fail(element, "lists node " + std::to_string(c) + " as a child, but node " + std::to_string(c) +
                            " is its ancestor (cyclic node hierarchy)");
        stack.push_back({c, T_world_node, false});
      }
    }
  }

  void add_instance(std::size_t node_index, const Mat4d& T_world_node) {
    const tinygltf::Node& node = model_.nodes[node_index];
    const std::string node_element = describe("node", node_index, node.name);
    if (static_cast<std::size_t>(node.mesh) >= model_.meshes.size())
      fail(node_element, "mesh " + std::to_string(node.mesh) + " does not exist");
    if (scene_.instance_names.size() >= std::numeric_limits<std::uint16_t>::max())
      fail(node_element, "more than 65535 mesh nodes: instance ids are 16-bit");
    scene_.instance_names.push_back(node.name.empty() ? "node[" + std::to_string(node_index) + "]" : node.name);
    const auto instance_id = static_cast<std::uint16_t>(scene_.instance_names.size());
    if (node.skin >= 0) warn(node_element, "has a skin; the mesh is placed by the node transform in its bind pose");
    const auto mesh_index = static_cast<std::size_t>(node.mesh);
    const tinygltf::Mesh& mesh = model_.meshes[mesh_index];
    for (std::size_t p = 0; p < mesh.primitives.size(); ++p) add_primitive(node_index, mesh_index, p, T_world_node, instance_id);
  }

  // -- primitives -----------------------------------------------------------------------------

  /// Triangle list of a TRIANGLES / TRIANGLE_STRIP / TRIANGLE_FAN vertex sequence (glTF 2.0
  /// spec, section 3.7.2.1: strip p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}, fan p_i = {v_{i+1}, v_{i+2}, v_0}).
  static std::vector<std::uint32_t> triangulate(const std::vector<std::uint32_t>& v, int mode) {
    std::vector<std::uint32_t> out;
    if (mode == TINYGLTF_MODE_TRIANGLES) return v;
    if (v.size() < 3) return out;
    out.reserve(3 * (v.size() - 2));
    for (std::size_t i = 0; i + 2 < v.size(); ++i) {
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP)
        out.insert(out.end(), {v[i], v[i + 1 + i % 2], v[i + 2 - i % 2]});
      else
        out.insert(out.end(), {v[i + 1], v[i + 2], v[0]});
    }
    return out;
  }

  void add_primitive(std::size_t node_index, std::size_t mesh_index, std::size_t prim_index, const Mat4d& T_world_node,
                     std::uint16_t instance_id) {
    const tinygltf::Node& node = model_.nodes[node_index];
    const tinygltf::Mesh& gmesh = model_.meshes[mesh_index];
    const tinygltf::Primitive& prim = gmesh.primitives[prim_index];
    const std::string element = describe("mesh", mesh_index, gmesh.name) + " primitive " + std::to_string(prim_index);
    static const std::array<const char*, 4> kSkipped = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"};
    if (prim.mode >= 0 && prim.mode <= 3) {
      warn(element,
           std::string("mode ") + kSkipped[static_cast<std::size_t>(prim.mode)] + " is not a surface; primitive skipped");
      return;
    }
    if (prim.mode < 0 || prim.mode > 6) fail(element, "mode " + std::to_string(prim.mode) + " is not a glTF primitive mode");
    if (!prim.targets.empty()) warn(element, "morph targets are ignored; the base shape is used");

    const auto attribute = [&](const char* name) -> int {
      const auto it = prim.attributes.find(name);
      return it == prim.attributes.end() ? -1 : it->second;
    };
    const int position_accessor = attribute("POSITION");
    if (position_accessor < 0) fail(element, "has no POSITION attribute");
    const std::vector<float> positions = reader_.floats(position_accessor, element, "POSITION", {3}, false);
    const std::size_t vertex_count = positions.size() / 3;
    if (vertex_count > std::numeric_limits<std::uint32_t>::max()) fail(element, "has more than 2^32 vertices");
    for (std::size_t i = 0; i < positions.size(); ++i)
      if (!std::isfinite(positions[i]))
        fail(element,
             "accessor " + std::to_string(position_accessor) + " (POSITION) element " + std::to_string(i / 3) + " is not finite");

    std::vector<std::uint32_t> sequence;
    if (prim.indices >= 0) {
      sequence = reader_.indices(prim.indices, element);
      for (std::size_t i = 0; i < sequence.size(); ++i)
        if (sequence[i] >= vertex_count)
          fail(element, "accessor " + std::to_string(prim.indices) + " (indices) element " + std::to_string(i) + " = " +
                            std::to_string(sequence[i]) + " is out of range (" + std::to_string(vertex_count) + " vertices)");
    } else {
      sequence.resize(vertex_count);
      for (std::size_t i = 0; i < vertex_count; ++i) sequence[i] = static_cast<std::uint32_t>(i);
    }
    if (prim.mode == TINYGLTF_MODE_TRIANGLES && sequence.size() % 3 != 0)
      fail(element, "TRIANGLES primitive has " + std::to_string(sequence.size()) +
                        (prim.indices >= 0 ? " indices" : " vertices") + ", which is not a multiple of 3");

    Mesh mesh;
    const std::string node_label = node.name.empty() ? "node[" + std::to_string(node_index) + "]" : node.name;
    const std::string mesh_label = gmesh.name.empty() ? "mesh[" + std::to_string(mesh_index) + "]" : gmesh.name;
    mesh.name = node_label + "/" + mesh_label + "#" + std::to_string(prim_index);
    mesh.instance_id = instance_id;
    mesh.indices = triangulate(sequence, prim.mode);
    if (mesh.indices.empty()) warn(element, "has no complete triangle");

    const Eigen::Matrix3d A = T_world_node.topLeftCorner<3, 3>();
    const Vec3d t = T_world_node.topRightCorner<3, 1>();
    const double det = A.determinant();
    // A mirroring transform turns counter-clockwise into clockwise; swapping two corners keeps
    // the front face the one the file meant (glTF 2.0, section 3.5.3).
    if (det < 0)
      for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3) std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);

    mesh.positions.resize(vertex_count);
    for (std::size_t i = 0; i < vertex_count; ++i) {
      const Vec3d p = A * Vec3d(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]) + t;
      mesh.positions[i] = p.cast<float>();
      if (!mesh.positions[i].allFinite())
        fail(element, "vertex " + std::to_string(i) + " is not finite after the node transform");
    }
    if (const int a = attribute("NORMAL"); a >= 0) mesh.normals = normals(a, element, vertex_count, A, det);
    if (const int a = attribute("TEXCOORD_0"); a >= 0) mesh.uv0 = texcoords(a, element, "TEXCOORD_0", vertex_count);
    if (const int a = attribute("TEXCOORD_1"); a >= 0) mesh.uv1 = texcoords(a, element, "TEXCOORD_1", vertex_count);
    if (const int a = attribute("COLOR_0"); a >= 0) mesh.colors = colors(a, element, vertex_count);

    if (prim.material >= 0) {
      if (static_cast<std::size_t>(prim.material) >= scene_.materials.size())
        fail(element, "material " + std::to_string(prim.material) + " does not exist");
      mesh.material = prim.material;
      const Material& m = scene_.materials[static_cast<std::size_t>(prim.material)];
      if (m.base_color_texture >= 0 && (m.texcoord == 0 ? mesh.uv0.empty() : mesh.uv1.empty()))
        warn(element, "material '" + m.name + "' is textured but the primitive has no TEXCOORD_" + std::to_string(m.texcoord));
    }
    scene_.meshes.push_back(std::move(mesh));
  }

  void check_count(std::size_t count, std::size_t vertex_count, int accessor, const std::string& element,
                   const char* semantic) const {
    if (count != vertex_count)
      fail(element, "accessor " + std::to_string(accessor) + " (" + semantic + ") has " + std::to_string(count) +
                        " elements, POSITION has " + std::to_string(vertex_count));
  }

  std::vector<Vec3f> normals(int accessor, const std::string& element, std::size_t vertex_count, const Eigen::Matrix3d& A,
                             double det) {
    const std::vector<float> raw = reader_.floats(accessor, element, "NORMAL", {3}, false);
    check_count(raw.size() / 3, vertex_count, accessor, element, "NORMAL");
    // Normals transform by the inverse-transpose; the cofactor matrix is det(A) A^-T, which
    // exists for singular A too, and only its direction matters since normals are renormalised.
    Eigen::Matrix3d N;
    N.col(0) = A.col(1).cross(A.col(2));
    N.col(1) = A.col(2).cross(A.col(0));
    N.col(2) = A.col(0).cross(A.col(1));
    if (det < 0) N = -N;
    if (const double scale = N.cwiseAbs().maxCoeff(); scale > 0) N /= scale;
    std::vector<Vec3f> out(vertex_count);
    for (std::size_t i = 0; i < vertex_count; ++i) {
      const Vec3d n = N * Vec3d(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]);
      const double length = n.norm();
      if (!std::isfinite(length) || length < 1e-12) {
        warn(element, "NORMAL " + std::to_string(i) +
                          " is zero or not finite after the node transform; the primitive's normals are dropped");
        return {};
      }
      out[i] = (n / length).cast<float>();
    }
    return out;
  }

  std::vector<Eigen::Vector2f> texcoords(int accessor, const std::string& element, const char* semantic,
                                         std::size_t vertex_count) const {
    const std::vector<float> raw = reader_.floats(accessor, element, semantic, {2}, true);
    check_count(raw.size() / 2, vertex_count, accessor, element, semantic);
    std::vector<Eigen::Vector2f> out(vertex_count);
    for (std::size_t i = 0; i < vertex_count; ++i) {
      out[i] = Eigen::Vector2f(raw[2 * i], raw[2 * i + 1]);  // glTF's v already points down the image
      if (!out[i].allFinite())
        fail(element,
             "accessor " + std::to_string(accessor) + " (" + semantic + ") element " + std::to_string(i) + " is not finite");
    }
    return out;
  }

  std::vector<Vec4f> colors(int accessor, const std::string& element, std::size_t vertex_count) const {
    const AccessorSpan span = reader_.locate(accessor, element, "COLOR_0");
    const std::vector<float> raw = reader_.floats(accessor, element, "COLOR_0", {3, 4}, true);
    const auto n = static_cast<std::size_t>(span.components);
    check_count(raw.size() / n, vertex_count, accessor, element, "COLOR_0");
    std::vector<Vec4f> out(vertex_count);
    for (std::size_t i = 0; i < vertex_count; ++i) {
      out[i] = Vec4f(raw[n * i], raw[n * i + 1], raw[n * i + 2], n == 4 ? raw[n * i + 3] : 1.f);
      if (!out[i].allFinite())
        fail(element, "accessor " + std::to_string(accessor) + " (COLOR_0) element " + std::to_string(i) + " is not finite");
    }
    return out;
  }

  const tinygltf::Model& model_;
  const Json& images_;
  const gltf::PunctualLights& lights_;
  const std::string& file_;
  const fs::path& dir_;
  const LoadOptions& options_;
  Scene& scene_;
  AccessorReader reader_;
  std::map<int, int> texture_index_;
  std::map<int, std::optional<DecodedImage>> images_done_;
};

Scene load_gltf_checked(const fs::path& path, const LoadOptions& options) {
  const std::string file = path.string();
  std::optional<Bytes> bytes = read_whole_file(path);
  if (!bytes) throw file_error(file, "", "cannot read the file");
  if (bytes->empty()) throw file_error(file, "", "the file is empty");
  const bool binary = bytes->size() >= 4 && load_u32(bytes->data()) == kGlbMagic;
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".glb" && !binary) throw file_error(file, "GLB header", "not a binary glTF file (bad magic)");
  Document doc =
      binary ? parse_glb(*bytes, file) : Document{parse_json(bytes->data(), bytes->data() + bytes->size(), file), {}, false};
  bytes.reset();

  Scene scene;
  const fs::path dir = path.parent_path();
  const std::map<std::size_t, fs::path> buffer_paths =
      DocumentChecker(doc.json, file, dir, doc, options.allow_outside_references).run(scene.warnings);
  const gltf::PunctualLights lights = gltf::read_punctual_lights(doc.json, file);

  // What tinygltf parses: no images (read below, under our policy) and absolute buffer paths.
  Json images = Json::array();
  if (const auto it = doc.json.find("images"); it != doc.json.end()) {
    images = std::move(*it);
    doc.json.erase("images");
  }
  for (const auto& [index, buffer_path] : buffer_paths)
    doc.json["buffers"][index]["uri"] = escape_for_tinygltf(buffer_path.string());
  const tinygltf::Model model = run_tinygltf(doc.json, doc, file, scene.warnings);
  doc = Document{};

  Converter(model, images, lights, file, dir, options, scene).run();
  scene.source = path;
  return scene;
}

}  // namespace

Scene load_gltf(const std::filesystem::path& path, const LoadOptions& options) {
  try {
    return load_gltf_checked(path, options);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw file_error(path.string(), "", std::string("glTF loading failed: ") + printable(e.what()));
  }
}

}  // namespace synthreg
