// Every mesh format but glTF (OBJ + MTL, PLY, STL, DAE, FBX, ...) through assimp 5.2.
//
// The formats disagree on colour and texture conventions; these are the rules here:
// - Material base colour is AI_MATKEY_BASE_COLOR when the importer sets it, else
//   AI_MATKEY_COLOR_DIFFUSE, with AI_MATKEY_OPACITY multiplied into alpha. It is taken as
//   linear, exactly as assimp hands it over: OBJ/MTL "Kd" values are arguably sRGB-ish, but no
//   standard says so and assimp does not convert them.
// - Metallic and roughness are AI_MATKEY_METALLIC_FACTOR / AI_MATKEY_ROUGHNESS_FACTOR when the
//   importer sets them (clamped to [0, 1]), else 0 and 1: a rough dielectric.
// - Vertex colours (mColors[0]) are taken as sRGB in [0, 1] and converted to linear: PLY, their
//   main source, stores 8-bit sRGB colours in practice; OBJ and the others follow the same rule.
// - UVs: assimp gives v up (v = 0 at the bottom of the image, OpenGL); a Scene has v down like
//   glTF (v = 0 is texel row 0, the top), so v' = 1 - v.
// - Textures are read with OpenImageIO (through the image plugin, src/image_plugin.hpp) relative to the model file (or embedded, "*N"). Integer
//   images are taken as sRGB-encoded; floating-point images as linear, and encoded to sRGB.
// Normals and winding follow the same rules as the glTF loader (see scene_gltf.cpp).

#include <algorithm>
#include <array>
#include <assimp/DefaultIOSystem.h>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <unordered_set>
#include <vector>

#include "image_plugin.hpp"
#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"
#include "synthreg/scene_references.hpp"

namespace Assimp {

// Debian builds assimp with its internal assertions on, and their default handler aborts the
// process on malformed input (a truncated ASCII PLY trips one in the triangulation step).
// libassimp calls this through the PLT, so this definition replaces its own and turns the
// abort into an exception, which Importer::ReadFile reports as a failed import.
void aiAssertViolation(const char* expression, const char* file, int line);
void aiAssertViolation(const char* expression, const char* file, int line) {
  throw std::runtime_error(std::string("internal assertion '") + (expression ? expression : "?") + "' failed at " +
                           (file ? file : "?") + ":" + std::to_string(line));
}

}  // namespace Assimp

namespace synthreg {

namespace {

using detail::DecodedImage;
using detail::decode_image;

namespace fs = std::filesystem;

std::string describe(const char* kind, std::size_t index, const std::string& name) {
  std::string s = std::string(kind) + " " + std::to_string(index);
  if (!name.empty()) s += " '" + name + "'";
  return s;
}

// ---------------------------------------------------------------------------------------------
// Images through the image plugin (OpenImageIO, loaded on first use: image_plugin.hpp)

struct Rgba8Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;
};

// Keeps one bad header from asking for gigabytes.
constexpr int kMaxTextureSide = 32768;
constexpr std::size_t kMaxTexturePixels = std::size_t{1} << 28;

std::uint8_t float_to_u8(float v) {
  if (!(v > 0.f)) return 0;
  if (v >= 1.f) return 255;
  return static_cast<std::uint8_t>(std::lround(v * 255.f));
}

// The decoded pixels (8-bit, or float and linear) as 8-bit sRGB RGBA.
Rgba8Image to_rgba8(const DecodedImage& image) {
  const std::size_t pixels = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  const auto channels = static_cast<std::size_t>(image.channels);
  const bool linear = image.is_float;
  auto colour = [&](std::size_t p, std::size_t c) -> std::uint8_t {
    return linear ? linear_to_srgb8(image.floats()[p * channels + c]) : image.bytes[p * channels + c];
  };
  auto alpha = [&](std::size_t p, std::size_t c) -> std::uint8_t {
    return linear ? float_to_u8(image.floats()[p * channels + c]) : image.bytes[p * channels + c];
  };
  Rgba8Image out;
  out.width = image.width;
  out.height = image.height;
  out.rgba.resize(pixels * 4);
  for (std::size_t p = 0; p < pixels; ++p) {
    std::uint8_t* dst = out.rgba.data() + 4 * p;
    if (channels <= 2) {
      dst[0] = dst[1] = dst[2] = colour(p, 0);
      dst[3] = channels == 2 ? alpha(p, 1) : 255;
    } else {
      for (std::size_t c = 0; c < 3; ++c) dst[c] = colour(p, c);
      dst[3] = channels >= 4 ? alpha(p, 3) : 255;
    }
  }
  return out;
}

std::optional<Rgba8Image> decode_file(const fs::path& path, std::string& reason) {
  const auto image = decode_image(path, nullptr, 0, "", kMaxTextureSide, kMaxTexturePixels, reason);
  if (!image) return std::nullopt;
  return to_rgba8(*image);
}

/// OpenImageIO picks its reader by file extension, so an embedded image needs a plausible one:
/// assimp's format hint if it has one, else a guess from the first bytes.
std::string guess_extension(const std::uint8_t* data, std::size_t size, const std::string& hint) {
  static const std::array<std::string, 10> kKnown = {"png", "jpg", "jpeg", "bmp", "tga", "tif", "tiff", "gif", "dds", "exr"};
  std::string h = hint;
  std::transform(h.begin(), h.end(), h.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (std::find(kKnown.begin(), kKnown.end(), h) != kKnown.end()) return h;
  if (size >= 4 && data[0] == 0x89 && data[1] == 'P' && data[2] == 'N' && data[3] == 'G') return "png";
  if (size >= 3 && data[0] == 0xFF && data[1] == 0xD8 && data[2] == 0xFF) return "jpg";
  if (size >= 2 && data[0] == 'B' && data[1] == 'M') return "bmp";
  if (size >= 4 && data[0] == 'D' && data[1] == 'D' && data[2] == 'S' && data[3] == ' ') return "dds";
  return "tga";  // the one common format without a signature
}

std::optional<Rgba8Image> decode_memory(const std::uint8_t* data, std::size_t size, const std::string& hint,
                                        std::string& reason) {
  const auto image = decode_image({}, data, size, guess_extension(data, size, hint), kMaxTextureSide, kMaxTexturePixels, reason);
  if (!image) return std::nullopt;
  return to_rgba8(*image);
}

std::optional<Rgba8Image> decode_embedded(const aiTexture& texture, std::string& reason) {
  if (texture.pcData == nullptr) {
    reason = "embedded texture has no data";
    return std::nullopt;
  }
  if (texture.mHeight == 0) {  // compressed: mWidth is the byte count, achFormatHint the format
    const std::string hint(texture.achFormatHint, strnlen(texture.achFormatHint, sizeof(texture.achFormatHint)));
    return decode_memory(reinterpret_cast<const std::uint8_t*>(texture.pcData), texture.mWidth, hint, reason);
  }
  if (texture.mWidth > static_cast<unsigned>(kMaxTextureSide) || texture.mHeight > static_cast<unsigned>(kMaxTextureSide)) {
    reason = "embedded texture is too large";
    return std::nullopt;
  }
  Rgba8Image out;
  out.width = static_cast<int>(texture.mWidth);
  out.height = static_cast<int>(texture.mHeight);
  const std::size_t pixels = static_cast<std::size_t>(texture.mWidth) * texture.mHeight;
  out.rgba.resize(pixels * 4);
  for (std::size_t p = 0; p < pixels; ++p) {
    const aiTexel& t = texture.pcData[p];
    out.rgba[4 * p + 0] = t.r;
    out.rgba[4 * p + 1] = t.g;
    out.rgba[4 * p + 2] = t.b;
    out.rgba[4 * p + 3] = t.a;
  }
  return out;
}

Wrap to_wrap(aiTextureMapMode mode) {
  switch (mode) {
    case aiTextureMapMode_Clamp:
    case aiTextureMapMode_Decal:
      return Wrap::kClampToEdge;
    case aiTextureMapMode_Mirror:
      return Wrap::kMirroredRepeat;
    default:
      return Wrap::kRepeat;
  }
}

Mat4d to_eigen(const aiMatrix4x4& m) {
  // aiMatrix4x4 is row-major with the translation in a4, b4, c4.
  Mat4d out;
  out << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3, m.d4;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Conversion of an imported aiScene

class Converter {
 public:
  Converter(const aiScene& ai, const std::string& file, const fs::path& dir, const LoadOptions& options, Scene& scene)
      : ai_(ai), file_(file), dir_(dir), options_(options), scene_(scene) {}

  void run() {
    convert_materials();
    traverse();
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
    if (ai_.mNumMaterials > 0 && ai_.mMaterials == nullptr) fail("materials", "material table is missing");
    for (unsigned i = 0; i < ai_.mNumMaterials; ++i) {
      const aiMaterial* mat = ai_.mMaterials[i];
      Material m;
      if (mat == nullptr) {
        m.name = "material[" + std::to_string(i) + "]";
        scene_.materials.push_back(m);
        continue;
      }
      aiString name;
      m.name =
          mat->Get(AI_MATKEY_NAME, name) == AI_SUCCESS && name.length > 0 ? name.C_Str() : "material[" + std::to_string(i) + "]";
      const std::string element = describe("material", i, m.name);
      aiColor4D c(1.f, 1.f, 1.f, 1.f);
      if (mat->Get(AI_MATKEY_BASE_COLOR, c) != AI_SUCCESS) {
        c = aiColor4D(1.f, 1.f, 1.f, 1.f);
        mat->Get(AI_MATKEY_COLOR_DIFFUSE, c);
      }
      float opacity = 1.f;
      if (mat->Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) c.a *= opacity;
      m.base_color = Vec4f(c.r, c.g, c.b, c.a);
      if (!m.base_color.allFinite()) fail(element, "diffuse colour is not finite");
      const aiTextureType type =
          mat->GetTextureCount(aiTextureType_BASE_COLOR) > 0 ? aiTextureType_BASE_COLOR : aiTextureType_DIFFUSE;
      if (mat->GetTextureCount(type) > 0) {
        aiString path;
        unsigned uv_index = 0;
        aiTextureMapMode modes[3] = {aiTextureMapMode_Wrap, aiTextureMapMode_Wrap, aiTextureMapMode_Wrap};
        if (mat->GetTexture(type, 0, &path, nullptr, &uv_index, nullptr, nullptr, modes) == AI_SUCCESS) {
          if (uv_index > 1) {
            warn(element, "texture reads UV set " + std::to_string(uv_index) + ", only 0 and 1 are supported; texture dropped");
          } else {
            m.base_color_texture = texture(path.C_Str(), to_wrap(modes[0]), to_wrap(modes[1]), element);
            m.texcoord = static_cast<int>(uv_index);
          }
        }
      }
      // PBR factors when the importer offers them (glTF-like formats, OBJ's Pr/Pm), clamped to
      // [0, 1] as formats without a range may exceed it; else a rough dielectric.
      float factor = 0.f;
      if (mat->Get(AI_MATKEY_METALLIC_FACTOR, factor) == AI_SUCCESS && std::isfinite(factor))
        m.metallic = std::clamp(factor, 0.f, 1.f);
      if (mat->Get(AI_MATKEY_ROUGHNESS_FACTOR, factor) == AI_SUCCESS && std::isfinite(factor))
        m.roughness = std::clamp(factor, 0.f, 1.f);
      scene_.materials.push_back(std::move(m));
    }
  }

  const aiTexture* embedded(const std::string& reference) const {
    if (ai_.mTextures == nullptr) return nullptr;
    if (!reference.empty() && reference[0] == '*') {
      // Parsed here rather than by aiScene::GetEmbeddedTexture, whose atoi overflows on junk.
      const std::string digits = reference.substr(1);
      if (digits.empty() || digits.size() > 9 ||
          !std::all_of(digits.begin(), digits.end(), [](unsigned char ch) { return std::isdigit(ch); }))
        return nullptr;
      const auto index = static_cast<unsigned>(std::stoul(digits));
      return index < ai_.mNumTextures ? ai_.mTextures[index] : nullptr;
    }
    // Embedded textures may keep the name they had on disk, with either separator.
    const auto short_name = [](const std::string& name) { return name.substr(name.find_last_of("/\\") + 1); };
    const std::string wanted = short_name(reference);
    for (unsigned i = 0; i < ai_.mNumTextures; ++i) {
      const aiTexture* t = ai_.mTextures[i];
      if (t != nullptr && t->mFilename.length > 0 && short_name(t->mFilename.C_Str()) == wanted) return t;
    }
    return nullptr;
  }

  /// The texture file a material names, under the rule that it lies in the model's folder.
  /// Exporters often keep the absolute path of another machine; the file of that name next to
  /// the model wins then (and is the only one tried when the path itself is refused).
  std::optional<Rgba8Image> decode_referenced(const fs::path& given, std::string& reason) const {
    std::string refused;
    const std::optional<fs::path> primary =
        resolve_reference({dir_, options_.allow_outside_references}, given, refused);
    const fs::path beside = fs::absolute(dir_ / given.filename());
    for (const std::optional<fs::path>& candidate : {primary, std::optional<fs::path>(beside)}) {
      std::error_code ec;
      if (candidate && fs::is_regular_file(*candidate, ec)) return decode_file(*candidate, reason);
    }
    reason = primary ? "file '" + primary->string() + "' not found" : refused + outside_reference_hint();
    return std::nullopt;
  }

  /// Index into Scene::textures, or -1 once missing_texture() has let a missing one go.
  int texture(const std::string& raw_reference, Wrap wrap_s, Wrap wrap_t, const std::string& material) {
    std::string reference = raw_reference;
    std::replace(reference.begin(), reference.end(), '\\', '/');  // Windows exporters
    const std::string key = reference + "|" + std::to_string(static_cast<int>(wrap_s)) + std::to_string(static_cast<int>(wrap_t));
    if (const auto it = texture_index_.find(key); it != texture_index_.end()) return it->second;
    const std::string element = material + " texture '" + reference + "'";
    std::string reason;
    std::optional<Rgba8Image> image;
    if (const aiTexture* t = embedded(reference); t != nullptr) {
      image = decode_embedded(*t, reason);
    } else if (!reference.empty() && reference[0] == '*') {
      reason = "embedded texture does not exist";
    } else if (reference.empty()) {
      reason = "texture reference is empty";
    } else {
      image = decode_referenced(fs::path(reference), reason);
    }
    int result = -1;
    if (image) {
      Texture t;
      t.name = reference;
      t.width = image->width;
      t.height = image->height;
      t.rgba = std::move(image->rgba);
      t.wrap_s = wrap_s;
      t.wrap_t = wrap_t;
      result = static_cast<int>(scene_.textures.size());
      scene_.textures.push_back(std::move(t));
    } else if (!options_.allow_missing_textures) {
      fail(element, reason);
    } else {
      warn(element, reason + "; the texture is dropped and the material keeps its base colour");
    }
    texture_index_[key] = result;
    return result;
  }

  // -- nodes ----------------------------------------------------------------------------------

  /// Depth-first, pre-order, without recursion; a node seen twice is an error, not a loop.
  void traverse() {
    if (ai_.mRootNode == nullptr) fail("scene", "has no root node");
    struct Frame {
      const aiNode* node;
      Mat4d T_world_parent;
    };
    std::vector<Frame> stack = {{ai_.mRootNode, Mat4d::Identity()}};
    std::unordered_set<const aiNode*> visited;
    std::size_t counter = 0;
    while (!stack.empty()) {
      const Frame frame = stack.back();
      stack.pop_back();
      const aiNode& node = *frame.node;
      const std::size_t index = counter++;
      const std::string label = node.mName.length > 0 ? node.mName.C_Str() : "node[" + std::to_string(index) + "]";
      const std::string element = "node '" + label + "'";
      if (!visited.insert(frame.node).second) fail(element, "is reached twice (cyclic node hierarchy)");
      const Mat4d T_world_node = frame.T_world_parent * to_eigen(node.mTransformation);
      if (!T_world_node.allFinite()) fail(element, "transform is not finite");
      if (node.mNumMeshes > 0) {
        if (node.mMeshes == nullptr) fail(element, "mesh list is missing");
        if (scene_.instance_names.size() >= std::numeric_limits<std::uint16_t>::max())
          fail(element, "more than 65535 mesh nodes: instance ids are 16-bit");
        scene_.instance_names.push_back(label);
        const auto instance_id = static_cast<std::uint16_t>(scene_.instance_names.size());
        for (unsigned k = 0; k < node.mNumMeshes; ++k) add_mesh(node.mMeshes[k], label, T_world_node, instance_id);
      }
      if (node.mNumChildren > 0 && node.mChildren == nullptr) fail(element, "child list is missing");
      for (unsigned k = node.mNumChildren; k-- > 0;) {
        if (node.mChildren[k] == nullptr) fail(element, "child " + std::to_string(k) + " is missing");
        stack.push_back({node.mChildren[k], T_world_node});
      }
    }
  }

  // -- meshes ---------------------------------------------------------------------------------

  void add_mesh(unsigned mesh_index, const std::string& node_label, const Mat4d& T_world_node, std::uint16_t instance_id) {
    if (mesh_index >= ai_.mNumMeshes || ai_.mMeshes == nullptr || ai_.mMeshes[mesh_index] == nullptr)
      fail("node '" + node_label + "'", "mesh " + std::to_string(mesh_index) + " does not exist");
    const aiMesh& m = *ai_.mMeshes[mesh_index];
    const std::string mesh_label = m.mName.length > 0 ? m.mName.C_Str() : "mesh[" + std::to_string(mesh_index) + "]";
    const std::string element = describe("mesh", mesh_index, m.mName.C_Str());
    if ((m.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) {
      warn(element, "has only point or line primitives; skipped");
      return;
    }
    if (m.mNumVertices == 0 || m.mVertices == nullptr || m.mFaces == nullptr) {
      warn(element, "has no vertices or faces; skipped");
      return;
    }
    const std::size_t n = m.mNumVertices;
    Mesh mesh;
    mesh.name = node_label + "/" + mesh_label;
    mesh.instance_id = instance_id;

    std::size_t skipped = 0;
    mesh.indices.reserve(3 * static_cast<std::size_t>(m.mNumFaces));
    for (unsigned f = 0; f < m.mNumFaces; ++f) {
      const aiFace& face = m.mFaces[f];
      if (face.mNumIndices != 3 || face.mIndices == nullptr) {
        ++skipped;
        continue;
      }
      for (unsigned k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= n)
          fail(element, "face " + std::to_string(f) + " index " + std::to_string(face.mIndices[k]) + " is out of range (" +
                            std::to_string(n) + " vertices)");
        mesh.indices.push_back(face.mIndices[k]);
      }
    }
    if (skipped > 0) warn(element, std::to_string(skipped) + " point or line faces skipped");

    const Eigen::Matrix3d A = T_world_node.topLeftCorner<3, 3>();
    const Vec3d t = T_world_node.topRightCorner<3, 1>();
    const double det = A.determinant();
    // A mirroring transform turns counter-clockwise into clockwise; swap two corners back.
    if (det < 0)
      for (std::size_t i = 0; i + 2 < mesh.indices.size(); i += 3) std::swap(mesh.indices[i + 1], mesh.indices[i + 2]);

    mesh.positions.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const aiVector3D& v = m.mVertices[i];
      if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
        fail(element, "vertex " + std::to_string(i) + " has a non-finite position (" + std::to_string(v.x) + ", " +
                          std::to_string(v.y) + ", " + std::to_string(v.z) + ")");
      mesh.positions[i] = (A * Vec3d(v.x, v.y, v.z) + t).cast<float>();
      if (!mesh.positions[i].allFinite())
        fail(element, "vertex " + std::to_string(i) + " is not finite after the node transform");
    }
    if (m.mNormals != nullptr) mesh.normals = normals(m, element, A, det);
    for (unsigned set = 0; set < 2; ++set) {
      if (m.mTextureCoords[set] == nullptr) continue;
      std::vector<Eigen::Vector2f>& uv = set == 0 ? mesh.uv0 : mesh.uv1;
      uv.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const aiVector3D& c = m.mTextureCoords[set][i];
        uv[i] = Eigen::Vector2f(c.x, 1.f - c.y);
        if (!uv[i].allFinite())
          fail(element, "UV set " + std::to_string(set) + " element " + std::to_string(i) + " is not finite");
      }
    }
    if (m.mColors[0] != nullptr) {
      mesh.colors.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        const aiColor4D& c = m.mColors[0][i];
        mesh.colors[i] = Vec4f(srgb_to_linear(c.r), srgb_to_linear(c.g), srgb_to_linear(c.b), c.a);
        if (!mesh.colors[i].allFinite()) fail(element, "vertex colour " + std::to_string(i) + " is not finite");
      }
    }
    if (m.mMaterialIndex < scene_.materials.size()) mesh.material = static_cast<int>(m.mMaterialIndex);
    if (mesh.indices.empty()) {
      warn(element, "has no triangles; skipped");
      return;
    }
    scene_.meshes.push_back(std::move(mesh));
  }

  std::vector<Vec3f> normals(const aiMesh& m, const std::string& element, const Eigen::Matrix3d& A, double det) {
    // Inverse-transpose through the cofactor matrix (det(A) A^-T), which exists for singular A
    // too; only the direction matters as the result is renormalised.
    Eigen::Matrix3d N;
    N.col(0) = A.col(1).cross(A.col(2));
    N.col(1) = A.col(2).cross(A.col(0));
    N.col(2) = A.col(0).cross(A.col(1));
    if (det < 0) N = -N;
    if (const double scale = N.cwiseAbs().maxCoeff(); scale > 0) N /= scale;
    std::vector<Vec3f> out(m.mNumVertices);
    for (std::size_t i = 0; i < out.size(); ++i) {
      const aiVector3D& v = m.mNormals[i];
      const Vec3d nw = N * Vec3d(v.x, v.y, v.z);
      const double length = nw.norm();
      if (!std::isfinite(length) || length < 1e-12) {
        warn(element, "normal " + std::to_string(i) + " is zero or not finite; the mesh's normals are dropped");
        return {};
      }
      out[i] = (nw / length).cast<float>();
    }
    return out;
  }

  const aiScene& ai_;
  const std::string& file_;
  const fs::path& dir_;
  const LoadOptions& options_;
  Scene& scene_;
  std::map<std::string, int> texture_index_;
};

/// assimp 5.2's PLY reader loops forever on a header without its end_header line and crashes
/// on properties that belong to no element, so the header is checked here first: the magic (any
/// case, as assimp accepts it), a format line, well-formed element and property lines with every
/// property after an element, and an exact end_header line. Other lines are skipped, as assimp
/// skips them (exporters write free text there).
void check_ply_header(const fs::path& path, const std::string& file) {
  std::ifstream in(path, std::ios::binary);
  std::string magic(3, '\0');
  in.read(magic.data(), 3);
  std::transform(magic.begin(), magic.end(), magic.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (in.gcount() != 3 || magic != "ply") return;  // not PLY: assimp decides by content
  in.seekg(0);
  static const std::array<std::string, 16> kTypes = {"char", "uchar", "short", "ushort", "int",   "uint",   "float",   "double",
                                                     "int8", "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  const auto is_type = [](const std::string& t) { return std::find(kTypes.begin(), kTypes.end(), t) != kTypes.end(); };
  const auto is_count = [](const std::string& t) {
    return !t.empty() && t.size() < 19 && std::all_of(t.begin(), t.end(), [](unsigned char c) { return std::isdigit(c); });
  };
  std::string line;
  std::size_t bytes = 0;
  bool have_element = false;
  for (std::size_t number = 0; std::getline(in, line); ++number) {
    bytes += line.size() + 1;
    if (bytes > (std::size_t{1} << 16)) break;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string word; words >> word;) w.push_back(word);
    const std::string element = "PLY header line " + std::to_string(number + 1);
    bool ok = false;
    if (number == 0) {
      ok = w.size() == 1;
    } else if (number == 1) {
      ok =
          w.size() == 3 && w[0] == "format" && (w[1] == "ascii" || w[1] == "binary_little_endian" || w[1] == "binary_big_endian");
    } else if (!w.empty() && w[0] == "element") {
      ok = w.size() == 3 && is_count(w[2]);
      have_element = true;
    } else if (!w.empty() && w[0] == "property") {
      ok = have_element &&
           ((w.size() == 3 && is_type(w[1])) || (w.size() == 5 && w[1] == "list" && is_type(w[2]) && is_type(w[3])));
    } else if (!w.empty() && w[0] == "end_header") {
      if (w.size() == 1) return;
    } else {
      ok = true;
    }
    if (!ok) throw file_error(file, element, "is not a valid PLY header line");
  }
  throw file_error(file, "PLY header", "no 'end_header' line in the first 64 KiB (truncated or not PLY)");
}

/// The files assimp opens besides the model (an OBJ's material library, a glTF's buffers…),
/// held to the rule that they lie in the model's folder. A refused file is not opened; the
/// import then fails or goes on without it, and either way the refusal is the error.
class FolderIOSystem : public Assimp::DefaultIOSystem {
 public:
  FolderIOSystem(fs::path model, ReferenceFolder where) : model_(fs::absolute(model).lexically_normal()), where_(std::move(where)) {}

  bool Exists(const char* file) const override { return allowed(file) && Assimp::DefaultIOSystem::Exists(file); }
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    return allowed(file) ? Assimp::DefaultIOSystem::Open(file, mode) : nullptr;
  }
  /// The first refusal, or empty.
  [[nodiscard]] const std::string& refused() const { return refused_; }

 private:
  bool allowed(const char* file) const {
    const fs::path path = fs::absolute(file).lexically_normal();
    if (path == model_) return true;
    // assimp hands over paths it made from the model's folder; judge them relative to it.
    const fs::path relative = path.lexically_relative(fs::absolute(where_.folder).lexically_normal());
    std::string reason;
    if (!relative.empty() && resolve_reference(where_, relative, reason)) return true;
    if (refused_.empty())
      refused_ = "the model refers to '" + std::string(file) + "', which is not inside the scene's folder '" +
                 fs::absolute(where_.folder).lexically_normal().string() + "'";
    return false;
  }

  fs::path model_;
  ReferenceFolder where_;
  mutable std::string refused_;
};

Scene import(const fs::path& path, const LoadOptions& options) {
  const std::string file = path.string();
  check_ply_header(path, file);  // whatever the extension: assimp detects PLY by content too
  Assimp::Importer importer;
  auto* io = new FolderIOSystem(path, {path.parent_path(), options.allow_outside_references});
  importer.SetIOHandler(io);  // the importer owns it
  // Points and lines are kept through SortByPType so that dropping them can be reported.
  const unsigned flags =
      aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType | aiProcess_ValidateDataStructure;
  const aiScene* ai = importer.ReadFile(file, flags);
  if (!io->refused().empty()) throw file_error(file, "", io->refused() + outside_reference_hint());
  if (ai == nullptr) {
    const std::string why = importer.GetErrorString();
    throw file_error(file, "", "assimp: " + (why.empty() ? std::string("import failed") : why));
  }
  if ((ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0)
    throw file_error(file, "", "assimp imported an incomplete scene (no meshes)");
  Scene scene;
  Converter(*ai, file, path.parent_path(), options, scene).run();
  scene.source = path;
  return scene;
}

}  // namespace

Scene load_with_assimp(const std::filesystem::path& path, const LoadOptions& options) {
  try {
    return import(path, options);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw file_error(path.string(), "", std::string("assimp: ") + e.what());
  }
}

}  // namespace synthreg
