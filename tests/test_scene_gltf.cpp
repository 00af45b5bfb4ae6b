// glTF loading: every scene is written by the test itself (a small builder below), so each
// expected number is worked out by hand next to the data that produces it.
#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"
#include "synthreg/texture.hpp"
#include "test_support.hpp"

namespace synthreg {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using test::base64;
using test::expect_load_error;
using test::has_warning;
using test::Bytes;
using test::read_bytes;
using test::write_text;
using test::TempDir;

static_assert(std::endian::native == std::endian::little, "the builder writes host-order floats as glTF little-endian data");

constexpr int kByte = 5121, kShort = 5123, kInt = 5125, kFloat = 5126;

// ---------------------------------------------------------------------------------------------
// Encoders the tests need: base64 for data URIs, and an uncompressed PNG for every layout

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void put_be32(Bytes& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}

/// PNG with stored (uncompressed) deflate blocks. `samples` are row-major, channel-interleaved.
Bytes encode_png(int width, int height, int channels, int bits, const std::vector<std::uint16_t>& samples) {
  static const std::array<std::uint8_t, 5> kColorType = {0, 0, 4, 2, 6};  // by channel count
  Bytes raw;
  const auto row = static_cast<std::size_t>(width * channels);
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);  // filter: none
    for (std::size_t i = 0; i < row; ++i) {
      const std::uint16_t s = samples[static_cast<std::size_t>(y) * row + i];
      if (bits == 16) raw.push_back(static_cast<std::uint8_t>(s >> 8));
      raw.push_back(static_cast<std::uint8_t>(s & 0xFF));
    }
  }
  Bytes z = {0x78, 0x01};
  for (std::size_t off = 0; off < raw.size() || off == 0; off += 65535) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - off);
    z.push_back(off + n >= raw.size() ? 1 : 0);
    z.push_back(static_cast<std::uint8_t>(n & 0xFF));
    z.push_back(static_cast<std::uint8_t>(n >> 8));
    z.push_back(static_cast<std::uint8_t>(~n & 0xFF));
    z.push_back(static_cast<std::uint8_t>((~n >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(off), raw.begin() + static_cast<std::ptrdiff_t>(off + n));
    if (raw.empty()) break;
  }
  std::uint32_t a = 1, b = 0;
  for (const std::uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  put_be32(z, (b << 16) | a);
  Bytes png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  auto chunk = [&png](const char* type, const Bytes& data) {
    put_be32(png, static_cast<std::uint32_t>(data.size()));
    Bytes body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    png.insert(png.end(), body.begin(), body.end());
    put_be32(png, crc32(body.data(), body.size()));
  };
  Bytes header;
  put_be32(header, static_cast<std::uint32_t>(width));
  put_be32(header, static_cast<std::uint32_t>(height));
  header.insert(header.end(), {static_cast<std::uint8_t>(bits), kColorType[static_cast<std::size_t>(channels)], 0, 0, 0});
  chunk("IHDR", header);
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

void write_bytes(const fs::path& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

// ---------------------------------------------------------------------------------------------
// A glTF document under construction, with one binary buffer

class GltfBuilder {
 public:
  enum class Buffers { kExternal, kDataUri };

  Json doc = {{"asset", {{"version", "2.0"}}}};
  Bytes bin;

  int push(const char* key, Json value) {
    Json& array = doc[key];
    if (array.is_null()) array = Json::array();
    array.push_back(std::move(value));
    return static_cast<int>(array.size()) - 1;
  }

  int view(const void* data, std::size_t size, std::size_t stride = 0) {
    while (bin.size() % 4 != 0) bin.push_back(0);
    const std::size_t offset = bin.size();
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), p, p + size);
    Json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", size}};
    if (stride != 0) v["byteStride"] = stride;
    return push("bufferViews", v);
  }

  int accessor(int view_index, int component_type, std::size_t count, const std::string& type, std::size_t byte_offset = 0,
               bool normalized = false) {
    Json a = {{"bufferView", view_index}, {"componentType", component_type}, {"count", count}, {"type", type}};
    if (byte_offset != 0) a["byteOffset"] = byte_offset;
    if (normalized) a["normalized"] = true;
    return push("accessors", a);
  }

  int floats(const std::vector<float>& values, const std::string& type) {
    const std::size_t n = type == "SCALAR" ? 1 : static_cast<std::size_t>(type.back() - '0');
    return accessor(view(values.data(), values.size() * sizeof(float)), kFloat, values.size() / n, type);
  }

  int indices(const std::vector<std::uint32_t>& values, int component_type = kInt, std::size_t byte_offset = 0) {
    Bytes bytes(byte_offset, 0xEE);  // junk in front of the accessor, which it must skip
    for (const std::uint32_t v : values) {
      for (std::size_t k = 0; k < (component_type == kByte ? 1u : component_type == kShort ? 2u : 4u); ++k)
        bytes.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
    }
    return accessor(view(bytes.data(), bytes.size()), component_type, values.size(), "SCALAR", byte_offset);
  }

  int mesh(const Json& primitives, const std::string& name = "") {
    Json m = {{"primitives", primitives}};
    if (!name.empty()) m["name"] = name;
    return push("meshes", m);
  }

  int node(const Json& n) { return push("nodes", n); }

  void scene(const std::vector<int>& roots) {
    doc["scenes"] = Json::array({Json{{"nodes", roots}}});
    doc["scene"] = 0;
  }

  [[nodiscard]] Json with_buffer(const std::string& uri) const {
    Json d = doc;
    if (!bin.empty()) {
      Json b = {{"byteLength", bin.size()}};
      if (!uri.empty()) b["uri"] = uri;
      d["buffers"] = Json::array({b});
    }
    return d;
  }

  fs::path write_gltf(const fs::path& dir, const std::string& stem, Buffers mode = Buffers::kExternal) const {
    std::string uri;
    if (mode == Buffers::kExternal) {
      write_bytes(dir / (stem + ".bin"), bin);
      uri = stem + ".bin";
    } else {
      uri = "data:application/octet-stream;base64," + base64(bin);
    }
    const fs::path path = dir / (stem + ".gltf");
    write_text(path, with_buffer(bin.empty() ? "" : uri).dump(2));
    return path;
  }

  fs::path write_glb(const fs::path& dir, const std::string& stem) const {
    std::string json = with_buffer("").dump();
    while (json.size() % 4 != 0) json += ' ';
    Bytes payload = bin;
    while (payload.size() % 4 != 0) payload.push_back(0);
    Bytes out;
    auto u32 = [&out](std::size_t v) {
      for (int k = 0; k < 4; ++k) out.push_back(static_cast<std::uint8_t>(v >> (8 * k)));
    };
    u32(0x46546C67);
    u32(2);
    u32(12 + 8 + json.size() + (payload.empty() ? 0 : 8 + payload.size()));
    u32(json.size());
    u32(0x4E4F534A);
    out.insert(out.end(), json.begin(), json.end());
    if (!payload.empty()) {
      u32(payload.size());
      u32(0x004E4942);
      out.insert(out.end(), payload.begin(), payload.end());
    }
    const fs::path path = dir / (stem + ".glb");
    write_bytes(path, out);
    return path;
  }
};

/// One primitive over a fresh POSITION accessor; `extra` adds or overrides properties.
Json primitive(GltfBuilder& b, const std::vector<float>& positions, const Json& extra = Json::object()) {
  Json p = {{"attributes", {{"POSITION", b.floats(positions, "VEC3")}}}};
  for (auto it = extra.begin(); it != extra.end(); ++it) {
    if (it.key() == "attributes")
      for (auto a = it->begin(); a != it->end(); ++a) p["attributes"][a.key()] = a.value();
    else
      p[it.key()] = it.value();
  }
  return p;
}

const std::vector<float> kTriangle = {1, 0, 0, 0, 1, 0, 0, 0, 1};

/// A file with one triangle mesh node: the smallest scene that loads.
GltfBuilder one_triangle() {
  GltfBuilder b;
  b.mesh(Json::array({primitive(b, kTriangle)}), "Tri");
  b.scene({b.node({{"mesh", 0}, {"name", "only"}})});
  return b;
}

void expect_vec(const Vec3f& actual, const Vec3f& expected, float tol = 1e-5f) {
  EXPECT_NEAR(actual.x(), expected.x(), tol);
  EXPECT_NEAR(actual.y(), expected.y(), tol);
  EXPECT_NEAR(actual.z(), expected.z(), tol);
}

Vec3f geometric_normal(const Mesh& m, std::size_t tri) {
  const Vec3f& a = m.positions[m.indices[3 * tri]];
  const Vec3f& b = m.positions[m.indices[3 * tri + 1]];
  const Vec3f& c = m.positions[m.indices[3 * tri + 2]];
  return (b - a).cross(c - a).normalized();
}

/// Loads `path` expecting a synthreg::Error whose message names the file and says `fragment`.
// ---------------------------------------------------------------------------------------------
// Geometry and transforms

TEST(SceneGltf, NestedTrsAndMatrixTransformsPlaceVerticesWhereTheAlgebraSays) {
  TempDir dir("gltf_nested");
  GltfBuilder b;
  const float r = std::sqrt(0.5f);
  Json prim = primitive(b, kTriangle, {{"attributes", {{"NORMAL", b.floats({r, r, 0, r, r, 0, r, r, 0}, "VEC3")}}}});
  b.mesh(Json::array({prim}), "Tri");
  // parent: T = (1, 2, 3), R = 90 degrees about +z (quaternion x y z w), S = 2
  b.node({{"name", "parent"}, {"translation", {1, 2, 3}}, {"rotation", {0, 0, r, r}}, {"scale", {2, 2, 2}}, {"children", {1}}});
  // child: column-major matrix = translate(0, 0, 5) * scale(3, 1, 1)
  b.node({{"name", "child"}, {"mesh", 0}, {"matrix", {3, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1}}});
  b.node({{"name", "second"}, {"mesh", 0}, {"translation", {10, 0, 0}}});
  b.scene({0, 2});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "nested"));

  ASSERT_EQ(scene.meshes.size(), 2u);
  ASSERT_EQ(scene.instance_names, (std::vector<std::string>{"child", "second"}));
  const Mesh& child = scene.meshes[0];
  EXPECT_EQ(child.instance_id, 1);
  EXPECT_NE(child.name.find("child"), std::string::npos);
  EXPECT_NE(child.name.find("Tri"), std::string::npos);
  // (1,0,0): child -> (3,0,5); S -> (6,0,10); R: (x,y) -> (-y,x) -> (0,6,10); T -> (1,8,13)
  // (0,1,0): child -> (0,1,5); S -> (0,2,10); R -> (-2,0,10); T -> (-1,2,13)
  // (0,0,1): child -> (0,0,6); S -> (0,0,12); R -> (0,0,12); T -> (1,2,15)
  ASSERT_EQ(child.positions.size(), 3u);
  expect_vec(child.positions[0], {1, 8, 13});
  expect_vec(child.positions[1], {-1, 2, 13});
  expect_vec(child.positions[2], {1, 2, 15});
  EXPECT_EQ(child.indices, (std::vector<std::uint32_t>{0, 1, 2}));
  // Normal (1,1,0)/sqrt2 by the inverse-transposes: diag(1/3,1,1) -> (1,3,0); R/2 -> (-3,1,0).
  ASSERT_EQ(child.normals.size(), 3u);
  for (const Vec3f& n : child.normals) expect_vec(n, Vec3f(-3, 1, 0) / std::sqrt(10.f));

  const Mesh& second = scene.meshes[1];
  EXPECT_EQ(second.instance_id, 2);
  expect_vec(second.positions[0], {11, 0, 0});
  expect_vec(second.positions[1], {10, 1, 0});
  expect_vec(second.positions[2], {10, 0, 1});
  expect_vec(second.normals[0], {r, r, 0});
}

TEST(SceneGltf, MirroringTransformsFlipWindingAndKeepNormalsConsistent) {
  TempDir dir("gltf_mirror");
  GltfBuilder b;
  // Counter-clockwise seen from +z: its geometric normal is +z, and so is its NORMAL.
  Json prim =
      primitive(b, {0, 0, 0, 1, 0, 0, 0, 1, 0}, {{"attributes", {{"NORMAL", b.floats({0, 0, 1, 0, 0, 1, 0, 0, 1}, "VEC3")}}}});
  b.mesh(Json::array({prim}));
  b.node({{"mesh", 0}});                                                                 // identity
  b.node({{"mesh", 0}, {"scale", {-1, 1, 1}}});                                          // mirror in x
  b.node({{"mesh", 0}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1}}});  // mirror in z
  b.scene({0, 1, 2});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "mirror"));
  ASSERT_EQ(scene.meshes.size(), 3u);

  EXPECT_EQ(scene.meshes[0].indices, (std::vector<std::uint32_t>{0, 1, 2}));
  expect_vec(geometric_normal(scene.meshes[0], 0), {0, 0, 1});

  // x mirror: the triangle still lies in z = 0 facing +z, so the winding must be flipped back.
  const Mesh& mx = scene.meshes[1];
  expect_vec(mx.positions[1], {-1, 0, 0});
  EXPECT_EQ(mx.indices, (std::vector<std::uint32_t>{0, 2, 1}));
  expect_vec(geometric_normal(mx, 0), {0, 0, 1});
  expect_vec(mx.normals[0], {0, 0, 1});

  // z mirror: the front face now faces -z, by the winding and by the transformed NORMAL alike.
  const Mesh& mz = scene.meshes[2];
  expect_vec(geometric_normal(mz, 0), {0, 0, -1});
  expect_vec(mz.normals[0], {0, 0, -1});
}

TEST(SceneGltf, StripsAndFansTriangulateAsTheSpecSays) {
  TempDir dir("gltf_modes");
  GltfBuilder b;
  // A planar zigzag v0..v4; every strip triangle faces -z with this vertex order.
  const std::vector<float> zigzag = {0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0};
  b.mesh(Json::array({primitive(b, zigzag, {{"mode", 5}})}), "strip");
  b.mesh(Json::array({primitive(b, zigzag, {{"mode", 6}})}), "fan");
  b.mesh(Json::array({primitive(b, zigzag, {{"mode", 5}, {"indices", b.indices({4, 3, 2, 1, 0}, kShort)}})}), "indexed_strip");
  b.scene({b.node({{"mesh", 0}}), b.node({{"mesh", 1}}), b.node({{"mesh", 2}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "modes"));
  ASSERT_EQ(scene.meshes.size(), 3u);
  // strip p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}
  EXPECT_EQ(scene.meshes[0].indices, (std::vector<std::uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4}));
  for (std::size_t t = 0; t < 3; ++t) expect_vec(geometric_normal(scene.meshes[0], t), {0, 0, -1});
  // fan p_i = {v_{i+1}, v_{i+2}, v_0}
  EXPECT_EQ(scene.meshes[1].indices, (std::vector<std::uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0}));
  // the strip rule applies to the index sequence 4 3 2 1 0
  EXPECT_EQ(scene.meshes[2].indices, (std::vector<std::uint32_t>{4, 3, 2, 3, 1, 2, 2, 1, 0}));
  for (std::size_t t = 0; t < 3; ++t) expect_vec(geometric_normal(scene.meshes[2], t), {0, 0, 1});
}

class SceneGltfIndexType : public ::testing::TestWithParam<int> {};

TEST_P(SceneGltfIndexType, EveryIndexComponentTypeReadsTheSameIndices) {
  TempDir dir("gltf_index_type");
  GltfBuilder b;
  const std::vector<float> quad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  const std::vector<std::uint32_t> indices = {0, 1, 2, 0, 2, 3, 3, 2, 0};
  const std::size_t size = GetParam() == kByte ? 1 : GetParam() == kShort ? 2 : 4;
  b.mesh(Json::array({primitive(b, quad, {{"indices", b.indices(indices, GetParam(), 2 * size)}})}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "indices"));
  ASSERT_EQ(scene.meshes.size(), 1u);
  EXPECT_EQ(scene.meshes[0].indices, indices);
  expect_vec(scene.meshes[0].positions[2], {1, 1, 0});
}

INSTANTIATE_TEST_SUITE_P(SceneGltf, SceneGltfIndexType, ::testing::Values(kByte, kShort, kInt));

TEST(SceneGltf, InterleavedAccessorsHonourByteStrideAndByteOffset) {
  TempDir dir("gltf_interleaved");
  GltfBuilder b;
  // 3 vertices of {position xyz, normal xyz, uv, 4 bytes padding} = 36-byte stride
  const std::vector<float> data = {0, 0, 0, 0, 0, 1, 0.1f, 0.2f, -1,  //
                                   2, 0, 0, 0, 1, 0, 0.3f, 0.4f, -1,  //
                                   0, 3, 0, 1, 0, 0, 0.5f, 0.6f, -1};
  const int view = b.view(data.data(), data.size() * sizeof(float), 36);
  Json prim = {{"attributes",
                {{"POSITION", b.accessor(view, kFloat, 3, "VEC3", 0)},
                 {"NORMAL", b.accessor(view, kFloat, 3, "VEC3", 12)},
                 {"TEXCOORD_0", b.accessor(view, kFloat, 3, "VEC2", 24)}}}};
  b.mesh(Json::array({prim}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "interleaved"));
  const Mesh& m = scene.meshes.at(0);
  expect_vec(m.positions[1], {2, 0, 0});
  expect_vec(m.positions[2], {0, 3, 0});
  expect_vec(m.normals[0], {0, 0, 1});
  expect_vec(m.normals[1], {0, 1, 0});
  expect_vec(m.normals[2], {1, 0, 0});
  ASSERT_EQ(m.uv0.size(), 3u);
  EXPECT_FLOAT_EQ(m.uv0[1].x(), 0.3f);
  EXPECT_FLOAT_EQ(m.uv0[2].y(), 0.6f);
}

TEST(SceneGltf, NormalizedTexcoordsAndVertexColoursAreReadAsLinear) {
  TempDir dir("gltf_normalized");
  GltfBuilder b;
  // TEXCOORD_0: normalized UNSIGNED_BYTE in 4-byte strides (vertex attributes are 4-aligned)
  const std::vector<std::uint8_t> uv8 = {0, 255, 0, 0, 51, 102, 0, 0, 255, 0, 0, 0};
  const int uv8_view = b.view(uv8.data(), uv8.size(), 4);
  // TEXCOORD_1: normalized UNSIGNED_SHORT
  const std::vector<std::uint16_t> uv16 = {65535, 0, 0, 32768, 13107, 65535};
  // COLOR_0 as VEC4 normalized UNSIGNED_BYTE
  const std::vector<std::uint8_t> rgba8 = {255, 0, 51, 255, 0, 255, 0, 128, 10, 20, 30, 40};
  Json first = primitive(b, kTriangle,
                         {{"attributes",
                           {{"TEXCOORD_0", b.accessor(uv8_view, kByte, 3, "VEC2", 0, true)},
                            {"TEXCOORD_1", b.accessor(b.view(uv16.data(), uv16.size() * 2), kShort, 3, "VEC2", 0, true)},
                            {"COLOR_0", b.accessor(b.view(rgba8.data(), rgba8.size()), kByte, 3, "VEC4", 0, true)}}}});
  // COLOR_0 as VEC3 FLOAT: alpha becomes 1
  Json second =
      primitive(b, kTriangle, {{"attributes", {{"COLOR_0", b.floats({0.25f, 0.5f, 0.75f, 0, 0, 0, 1, 1, 1}, "VEC3")}}}});
  b.mesh(Json::array({first, second}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "normalized"));
  ASSERT_EQ(scene.meshes.size(), 2u);
  const Mesh& m = scene.meshes[0];
  EXPECT_EQ(m.instance_id, scene.meshes[1].instance_id) << "primitives of one node share its instance id";
  ASSERT_EQ(m.uv0.size(), 3u);
  EXPECT_FLOAT_EQ(m.uv0[0].y(), 1.f);
  EXPECT_FLOAT_EQ(m.uv0[1].x(), 0.2f);
  EXPECT_FLOAT_EQ(m.uv0[1].y(), 0.4f);
  ASSERT_EQ(m.uv1.size(), 3u);
  EXPECT_FLOAT_EQ(m.uv1[0].x(), 1.f);
  EXPECT_FLOAT_EQ(m.uv1[1].y(), 32768.f / 65535.f);
  EXPECT_FLOAT_EQ(m.uv1[2].x(), 0.2f);
  ASSERT_EQ(m.colors.size(), 3u);
  // glTF COLOR_0 is linear already: no transfer function is applied.
  EXPECT_FLOAT_EQ(m.colors[0].x(), 1.f);
  EXPECT_FLOAT_EQ(m.colors[0].z(), 0.2f);
  EXPECT_FLOAT_EQ(m.colors[1].w(), 128.f / 255.f);
  EXPECT_FLOAT_EQ(m.colors[2].y(), 20.f / 255.f);
  const Mesh& f = scene.meshes[1];
  ASSERT_EQ(f.colors.size(), 3u);
  EXPECT_FLOAT_EQ(f.colors[0].x(), 0.25f);
  EXPECT_FLOAT_EQ(f.colors[0].z(), 0.75f);
  EXPECT_FLOAT_EQ(f.colors[0].w(), 1.f);
}

TEST(SceneGltf, DataUriExternalBufferAndGlbGiveIdenticalMeshes) {
  TempDir dir("gltf_containers");
  GltfBuilder b;
  Json prim = primitive(b, {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5f},
                        {{"attributes",
                          {{"NORMAL", b.floats({0, 0, 1, 0, 0, 1, 0, 0.6f, 0.8f, 0, 0, 1}, "VEC3")},
                           {"TEXCOORD_0", b.floats({0, 0, 1, 0, 1, 1, 0, 1}, "VEC2")}}},
                         {"indices", b.indices({0, 1, 2, 0, 2, 3}, kShort)}});
  b.mesh(Json::array({prim}), "Quad");
  b.scene({b.node({{"mesh", 0}, {"name", "q"}, {"translation", {0.5, -1, 2}}})});
  const Scene external = load_scene(b.write_gltf(dir.path(), "external", GltfBuilder::Buffers::kExternal));
  const Scene embedded = load_scene(b.write_gltf(dir.path(), "embedded", GltfBuilder::Buffers::kDataUri));
  const Scene binary = load_scene(b.write_glb(dir.path(), "binary"));
  for (const Scene* other : {&embedded, &binary}) {
    ASSERT_EQ(other->meshes.size(), 1u);
    const Mesh& a = external.meshes[0];
    const Mesh& o = other->meshes[0];
    EXPECT_EQ(a.name, o.name);
    EXPECT_EQ(a.positions, o.positions);
    EXPECT_EQ(a.normals, o.normals);
    EXPECT_EQ(a.uv0, o.uv0);
    EXPECT_EQ(a.indices, o.indices);
    EXPECT_EQ(a.instance_id, o.instance_id);
  }
  expect_vec(external.meshes[0].positions[3], {0.5f, 0, 2.5f});
  expect_vec(external.meshes[0].normals[2], {0, 0.6f, 0.8f});
}

TEST(SceneGltf, DefaultSceneIsChosenAndRootsAreUsedWithoutOne) {
  TempDir dir("gltf_scenes");
  GltfBuilder b = one_triangle();
  b.node({{"mesh", 0}, {"name", "in_scene_1"}, {"translation", {5, 0, 0}}});
  b.doc["scenes"] = Json::array({Json{{"nodes", {0}}}, Json{{"nodes", {1}}}});
  b.doc["scene"] = 1;
  Scene scene = load_scene(b.write_gltf(dir.path(), "scene1"));
  ASSERT_EQ(scene.instance_names, (std::vector<std::string>{"in_scene_1"}));
  EXPECT_NEAR(scene.bounds().lo.x(), 5.0, 1e-9);

  b.doc.erase("scene");  // no default: scene 0
  scene = load_scene(b.write_gltf(dir.path(), "scene0"));
  EXPECT_EQ(scene.instance_names, (std::vector<std::string>{"only"}));

  // No scenes at all: every root node, children only through their parent, unnamed ones by index.
  b.doc.erase("scenes");
  b.doc["nodes"][0]["children"] = {2};
  b.node({{"mesh", 0}});
  scene = load_scene(b.write_gltf(dir.path(), "roots"));
  EXPECT_EQ(scene.instance_names, (std::vector<std::string>{"only", "node[2]", "in_scene_1"}));
}

TEST(SceneGltf, PointsAndLinesAreSkippedWithAWarning) {
  TempDir dir("gltf_points");
  GltfBuilder b;
  b.mesh(Json::array({primitive(b, kTriangle, {{"mode", 0}}), primitive(b, kTriangle, {{"mode", 3}}), primitive(b, kTriangle)}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "mixed"));
  EXPECT_EQ(scene.meshes.size(), 1u);
  EXPECT_EQ(scene.triangle_count(), 1u);
  EXPECT_TRUE(has_warning(scene, "POINTS"));
  EXPECT_TRUE(has_warning(scene, "LINE_STRIP"));

  GltfBuilder lines;
  lines.mesh(Json::array({primitive(lines, kTriangle, {{"mode", 1}})}));
  lines.scene({lines.node({{"mesh", 0}})});
  expect_load_error(lines.write_gltf(dir.path(), "lines"), "no triangles");
}

TEST(SceneGltf, ZeroNormalsAreDroppedWithAWarning) {
  TempDir dir("gltf_bad_normals");
  GltfBuilder b;
  b.mesh(Json::array({primitive(b, kTriangle, {{"attributes", {{"NORMAL", b.floats({0, 0, 1, 0, 0, 0, 0, 0, 1}, "VEC3")}}}})}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "zero_normal"));
  ASSERT_EQ(scene.meshes.size(), 1u);
  EXPECT_TRUE(scene.meshes[0].normals.empty());
  EXPECT_TRUE(has_warning(scene, "NORMAL 1"));
}

// ---------------------------------------------------------------------------------------------
// Materials, images and samplers

TEST(SceneGltf, MaterialsTexturesAndSamplersAreRead) {
  TempDir dir("gltf_materials");
  GltfBuilder b;
  // image 0: 2x2 RGBA, data URI. Row 0 is the top of the image and of Texture::rgba.
  const Bytes rgba = encode_png(2, 2, 4, 8, {255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 255, 10, 20, 30, 0});
  b.push("images", {{"uri", "data:image/png;base64," + base64(rgba)}});
  // image 1: 1x2 grey, external file (name with a space, percent-encoded in the URI)
  write_bytes(dir / "grey tex.png", encode_png(1, 2, 1, 8, {7, 200}));
  b.push("images", {{"uri", "grey%20tex.png"}});
  // image 2: 2x1 16-bit RGB in a bufferView (the .glb below)
  const Bytes rgb16 = encode_png(2, 1, 3, 16, {65535, 32896, 0, 16384, 0, 65535});
  b.push("images", {{"bufferView", b.view(rgb16.data(), rgb16.size())}, {"mimeType", "image/png"}});
  // image 3: grey + alpha
  b.push("images", {{"uri", "data:image/png;base64," + base64(encode_png(1, 1, 2, 8, {90, 60}))}});
  b.push("samplers", {{"wrapS", 33071}, {"wrapT", 33648}, {"magFilter", 9728}});
  b.push("samplers", {{"wrapS", 33648}, {"wrapT", 10497}, {"magFilter", 9729}});
  b.push("textures", {{"source", 0}, {"sampler", 0}});
  b.push("textures", {{"source", 1}});
  b.push("textures", {{"source", 2}, {"sampler", 1}});
  b.push("textures", {{"source", 3}});
  b.push("materials",
         {{"name", "red"},
          {"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.25, 1.0, 0.75}}, {"baseColorTexture", {{"index", 0}}}}}});
  b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 1}, {"texCoord", 1}}}}}});
  b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 2}}}}}});
  b.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 3}}}}}});
  b.push("materials", {{"name", "plain"}});
  Json prims = Json::array();
  for (int m = 0; m < 5; ++m) prims.push_back(primitive(b, kTriangle, {{"material", m}}));
  b.mesh(prims);
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_glb(dir.path(), "materials"));

  ASSERT_EQ(scene.materials.size(), 5u);
  ASSERT_EQ(scene.textures.size(), 4u);
  const Material& red = scene.materials[0];
  EXPECT_EQ(red.name, "red");
  EXPECT_FLOAT_EQ(red.base_color.x(), 0.5f);
  EXPECT_FLOAT_EQ(red.base_color.y(), 0.25f);
  EXPECT_FLOAT_EQ(red.base_color.z(), 1.f);
  EXPECT_FLOAT_EQ(red.base_color.w(), 0.75f);
  EXPECT_EQ(red.texcoord, 0);
  EXPECT_EQ(scene.materials[1].texcoord, 1);
  EXPECT_EQ(scene.materials[1].base_color, Vec4f(1, 1, 1, 1));
  EXPECT_EQ(scene.materials[4].base_color_texture, -1);
  for (int m = 0; m < 5; ++m) EXPECT_EQ(scene.meshes[static_cast<std::size_t>(m)].material, m);

  const Texture& t0 = scene.textures[static_cast<std::size_t>(red.base_color_texture)];
  EXPECT_EQ(t0.width, 2);
  EXPECT_EQ(t0.height, 2);
  EXPECT_EQ(t0.rgba, (std::vector<std::uint8_t>{255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 255, 10, 20, 30, 0}));
  EXPECT_EQ(t0.wrap_s, Wrap::kClampToEdge);
  EXPECT_EQ(t0.wrap_t, Wrap::kMirroredRepeat);
  EXPECT_TRUE(t0.nearest);

  const Texture& t1 = scene.textures[static_cast<std::size_t>(scene.materials[1].base_color_texture)];
  EXPECT_EQ(t1.name, "grey tex.png");
  EXPECT_EQ(t1.width, 1);
  EXPECT_EQ(t1.height, 2);
  EXPECT_EQ(t1.rgba, (std::vector<std::uint8_t>{7, 7, 7, 255, 200, 200, 200, 255}));
  EXPECT_EQ(t1.wrap_s, Wrap::kRepeat);
  EXPECT_EQ(t1.wrap_t, Wrap::kRepeat);
  EXPECT_FALSE(t1.nearest);

  // 16 bits to 8 by rounding v * 255 / 65535: 65535 -> 255, 32896 -> 128, 16384 -> 64
  const Texture& t2 = scene.textures[static_cast<std::size_t>(scene.materials[2].base_color_texture)];
  EXPECT_EQ(t2.rgba, (std::vector<std::uint8_t>{255, 128, 0, 255, 64, 0, 255, 255}));
  EXPECT_EQ(t2.wrap_s, Wrap::kMirroredRepeat);
  EXPECT_EQ(t2.wrap_t, Wrap::kRepeat);
  EXPECT_FALSE(t2.nearest);

  const Texture& t3 = scene.textures[static_cast<std::size_t>(scene.materials[3].base_color_texture)];
  EXPECT_EQ(t3.rgba, (std::vector<std::uint8_t>{90, 90, 90, 60}));
}

// A scene may name only files inside its folder: a buffer or an image outside it is refused
// (and never read), whatever the spelling, unless LoadOptions::allow_outside_references is set.
TEST(SceneGltf, ReferencesOutsideTheScenesFolderAreRefused) {
  TempDir root("gltf_outside");
  const fs::path scene_dir = root.path() / "scene", outside = root.path() / "outside";
  fs::create_directories(scene_dir / "sub");
  fs::create_directories(outside);
  const GltfBuilder b = one_triangle();
  write_bytes(outside / "data.bin", b.bin);
  write_bytes(scene_dir / "sub" / "data.bin", b.bin);
  fs::create_symlink(outside / "data.bin", scene_dir / "link.bin");
  fs::create_directory_symlink(outside, scene_dir / "linkdir");
  struct Case {
    const char* stem;
    std::string uri;
    const char* reason;
  };
  const std::vector<Case> refused = {
      {"dotdot", "../outside/data.bin", "leaves the scene's folder"},
      {"encoded_dotdot", "%2E%2E/outside/data.bin", "leaves the scene's folder"},
      {"deep_dotdot", "sub/../../outside/data.bin", "leaves the scene's folder"},
      {"absolute", (outside / "data.bin").string(), "the absolute path"},
      {"file_link", "link.bin", "symbolic link that leaves"},
      {"dir_link", "linkdir/data.bin", "symbolic link that leaves"},
  };
  LoadOptions lifted;
  lifted.allow_outside_references = true;
  for (const Case& c : refused) {
    SCOPED_TRACE(c.stem);
    const fs::path path = scene_dir / (std::string(c.stem) + ".gltf");
    write_text(path, b.with_buffer(c.uri).dump());
    expect_load_error(path, c.reason);
    expect_load_error(path, "buffer 0");
    expect_load_error(path, "--allow-outside-references");
    EXPECT_EQ(load_scene(path, lifted).triangle_count(), 1u);  // the same file, with the rule lifted
  }
  // Inside the folder, '..' that stays inside is fine.
  const fs::path inside = scene_dir / "inside.gltf";
  write_text(inside, b.with_buffer("sub/../sub/data.bin").dump());
  EXPECT_EQ(load_scene(inside).triangle_count(), 1u);

  // An image outside is refused too: an error, or with --allow-missing-textures a dropped
  // texture whose warning says why (the file is not read either way).
  write_bytes(outside / "tex.png", encode_png(1, 1, 3, 8, {10, 20, 30}));
  GltfBuilder t = one_triangle();
  t.push("images", {{"uri", "../outside/tex.png"}});
  t.push("textures", {{"source", 0}});
  t.push("materials", {{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}});
  t.doc["meshes"][0]["primitives"][0]["material"] = 0;
  const fs::path textured = t.write_gltf(scene_dir, "textured");
  expect_load_error(textured, "leaves the scene's folder");
  expect_load_error(textured, "image 0");
  LoadOptions drop;
  drop.allow_missing_textures = true;
  const Scene dropped = load_scene(textured, drop);
  EXPECT_EQ(dropped.materials[0].base_color_texture, -1);
  EXPECT_TRUE(has_warning(dropped, "leaves the scene's folder"));
  const Scene read = load_scene(textured, lifted);
  ASSERT_EQ(read.textures.size(), 1u);
  EXPECT_EQ(read.textures[0].rgba[0], 10);
}

TEST(SceneGltf, MissingOrBrokenImagesFailUnlessAllowed) {
  TempDir dir("gltf_missing_image");
  struct Case {
    const char* stem;
    Json image;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {"missing_file", {{"uri", "nothere.png"}}, "nothere.png' not found"},
      {"undecodable", {{"uri", "data:image/png;base64," + base64({'h', 'e', 'l', 'l', 'o'})}}, "cannot decode"},
      {"broken_data_uri", {{"uri", "data:image/png;base64,@@@@"}}, "not valid base64"},
  };
  for (const Case& c : cases) {
    GltfBuilder b = one_triangle();
    b.push("images", c.image);
    b.push("textures", {{"source", 0}});
    b.push("materials",
           {{"pbrMetallicRoughness", {{"baseColorFactor", {0.1, 0.2, 0.3, 1.0}}, {"baseColorTexture", {{"index", 0}}}}}});
    b.doc["meshes"][0]["primitives"][0]["material"] = 0;
    const fs::path path = b.write_gltf(dir.path(), c.stem);
    expect_load_error(path, c.reason);
    expect_load_error(path, "image 0");

    LoadOptions allow;
    allow.allow_missing_textures = true;
    const Scene scene = load_scene(path, allow);
    ASSERT_EQ(scene.materials.size(), 1u);
    EXPECT_EQ(scene.materials[0].base_color_texture, -1);
    EXPECT_FLOAT_EQ(scene.materials[0].base_color.y(), 0.2f);
    EXPECT_TRUE(scene.textures.empty());
    EXPECT_TRUE(has_warning(scene, c.reason)) << c.stem;
  }
}

// ---------------------------------------------------------------------------------------------
// Broken files: each one is an Error naming the file and what is wrong

TEST(SceneGltf, OutOfRangeIndexIsAnError) {
  TempDir dir("gltf_bad_index");
  GltfBuilder b;
  const int indices = b.indices({0, 1, 5}, kShort);
  b.mesh(Json::array({primitive(b, kTriangle, {{"indices", indices}})}), "Box");
  b.scene({b.node({{"mesh", 0}})});
  expect_load_error(b.write_gltf(dir.path(), "bad_index"),
               "mesh 0 'Box' primitive 0: accessor 0 (indices) element 2 = 5 is out of range (3 vertices)");
}

TEST(SceneGltf, AccessorsAndBufferViewsAreBoundsChecked) {
  TempDir dir("gltf_bounds");
  {
    GltfBuilder b = one_triangle();
    b.doc["accessors"][0]["count"] = 4;  // 48 bytes from a 36-byte bufferView
    expect_load_error(b.write_gltf(dir.path(), "accessor_past_end"),
                 "accessor 0 (POSITION) reads past the end of bufferView 0 of buffer 0");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["accessors"][0]["byteOffset"] = 4;
    expect_load_error(b.write_gltf(dir.path(), "offset_past_end"), "reads past the end of bufferView 0");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["bufferViews"][0]["byteLength"] = 40;  // the buffer has 36 bytes
    expect_load_error(b.write_gltf(dir.path(), "view_past_buffer"), "bufferView 0: bytes [0, 40) extend past the end of buffer 0");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["bufferViews"][0]["byteStride"] = 8;  // VEC3 FLOAT needs 12
    expect_load_error(b.write_gltf(dir.path(), "small_stride"), "smaller than one element");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 7;
    expect_load_error(b.write_gltf(dir.path(), "missing_accessor"), "refers to a missing entry of 'accessors'");
  }
}

TEST(SceneGltf, MissingBinIsAnError) {
  TempDir dir("gltf_missing_bin");
  const fs::path path = one_triangle().write_gltf(dir.path(), "nobin");
  fs::remove(dir / "nobin.bin");
  expect_load_error(path, "buffer 0: file '" + (dir / "nobin.bin").string() + "' not found");

  GltfBuilder b = one_triangle();
  const fs::path broken = b.write_gltf(dir.path(), "broken_uri", GltfBuilder::Buffers::kDataUri);
  Json doc = Json::parse(std::ifstream(broken));
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64,AAAA!AAA";
  write_text(broken, doc.dump());
  expect_load_error(broken, "buffer 0: data URI is not valid base64");
}

TEST(SceneGltf, NonFinitePositionIsAnError) {
  TempDir dir("gltf_nan");
  GltfBuilder b;
  b.mesh(Json::array({primitive(b, {0, 0, 0, 1, 0, 0, 0, std::numeric_limits<float>::infinity(), 0})}));
  b.scene({b.node({{"mesh", 0}})});
  expect_load_error(b.write_glb(dir.path(), "inf"), "accessor 0 (POSITION) element 2 is not finite");
}

TEST(SceneGltf, ZeroTrianglesIsAnError) {
  TempDir dir("gltf_empty");
  GltfBuilder b = one_triangle();
  b.doc["nodes"][0].erase("mesh");
  expect_load_error(b.write_gltf(dir.path(), "no_mesh_nodes"), "no triangles");
}

TEST(SceneGltf, TruncatedGlbIsAnError) {
  TempDir dir("gltf_truncated");
  const fs::path path = one_triangle().write_glb(dir.path(), "whole");
  Bytes bytes = read_bytes(path);
  for (const std::size_t keep : {bytes.size() - 4, bytes.size() / 2, std::size_t{10}}) {
    const fs::path cut = dir / ("cut" + std::to_string(keep) + ".glb");
    write_bytes(cut, Bytes(bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(keep)));
    expect_load_error(cut, "truncated");
  }
  // A chunk length that lies about the size, with a consistent total: tinygltf alone would read past it.
  const auto json_length = static_cast<std::size_t>(bytes[12] | (bytes[13] << 8));
  const std::size_t bin_header = 20 + json_length;
  bytes[bin_header] = static_cast<std::uint8_t>(bytes[bin_header] + 8);
  const fs::path lying = dir / "lying_chunk.glb";
  write_bytes(lying, bytes);
  expect_load_error(lying, "GLB chunk 1: truncated");
}

TEST(SceneGltf, GarbageBytesAreAnError) {
  TempDir dir("gltf_garbage");
  Bytes garbage(257);
  for (std::size_t i = 0; i < garbage.size(); ++i) garbage[i] = static_cast<std::uint8_t>((i * 7919u + 13u) & 0xFF);
  write_bytes(dir / "garbage.gltf", garbage);
  expect_load_error(dir / "garbage.gltf", "not valid glTF JSON");
  write_bytes(dir / "garbage.glb", garbage);
  expect_load_error(dir / "garbage.glb", "bad magic");
  write_bytes(dir / "empty.gltf", {});
  expect_load_error(dir / "empty.gltf", "empty");
  write_text(dir / "array.gltf", "[1, 2, 3]");
  expect_load_error(dir / "array.gltf", "not a JSON object");
  write_text(dir / "no_asset.gltf", R"({"scenes": []})");
  expect_load_error(dir / "no_asset.gltf", "not a glTF 2.0 document");
}

TEST(SceneGltf, CyclicAndSharedNodesAreErrors) {
  TempDir dir("gltf_cycles");
  GltfBuilder b = one_triangle();
  b.node({{"children", {0}}});
  b.doc["nodes"][0]["children"] = {1};
  b.scene({0});
  expect_load_error(b.write_gltf(dir.path(), "cycle"), "cyclic node hierarchy");

  GltfBuilder self = one_triangle();
  self.doc["nodes"][0]["children"] = {0};
  expect_load_error(self.write_gltf(dir.path(), "self"), "cyclic node hierarchy");

  GltfBuilder shared = one_triangle();
  shared.node({{"children", {0}}});
  shared.node({{"children", {0}}});
  shared.scene({1, 2});
  expect_load_error(shared.write_gltf(dir.path(), "shared"), "reached twice");
}

TEST(SceneGltf, UnsupportedOrMistypedContentIsAnError) {
  TempDir dir("gltf_unsupported");
  {
    GltfBuilder b = one_triangle();
    b.doc["accessors"][0]["sparse"] = {
        {"count", 1}, {"indices", {{"bufferView", 0}, {"componentType", kByte}}}, {"values", {{"bufferView", 0}}}};
    expect_load_error(b.write_gltf(dir.path(), "sparse"), "accessor 0 (POSITION) is sparse");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    expect_load_error(b.write_gltf(dir.path(), "draco"), "requires extension 'KHR_draco_mesh_compression'");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["scene"] = "hello";
    expect_load_error(b.write_gltf(dir.path(), "scene_string"), "'scene' must be a non-negative integer");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["accessors"][0]["type"] = "VEC2";
    b.doc["accessors"][0]["count"] = 4;
    expect_load_error(b.write_gltf(dir.path(), "vec2_positions"), "(POSITION) must be VEC3 of FLOAT, got VEC2 of FLOAT");
  }
  {
    GltfBuilder b;
    b.mesh(Json::array({primitive(b, {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0})}));
    b.scene({b.node({{"mesh", 0}})});
    expect_load_error(b.write_gltf(dir.path(), "four_vertices"), "TRIANGLES primitive has 4 vertices, which is not a multiple of 3");
  }
  {
    GltfBuilder b = one_triangle();
    b.doc["nodes"][0]["matrix"] = {1, 0, 0};
    expect_load_error(b.write_gltf(dir.path(), "short_matrix"), "'matrix' must be an array of 16 numbers");
  }
}

// ---------------------------------------------------------------------------------------------
// What --shading pbr reads: metallic-roughness and KHR_lights_punctual

TEST(SceneGltf, MetallicRoughnessFactorsTextureAndSpecularWeightAreRead) {
  TempDir dir("gltf_metal_rough");
  GltfBuilder b;
  // A 1x1 metallic-roughness texel (R unused, G roughness, B metalness), linear data.
  b.push("images", {{"uri", "data:image/png;base64," + base64(encode_png(1, 1, 3, 8, {9, 128, 64}))}});
  b.push("textures", {{"source", 0}});
  b.push("materials", {{"name", "steel"},
                       {"pbrMetallicRoughness",
                        {{"metallicFactor", 0.25}, {"roughnessFactor", 0.5},
                         {"metallicRoughnessTexture", {{"index", 0}, {"texCoord", 1}}}}},
                       {"extensions", {{"KHR_materials_specular", {{"specularFactor", 0.3}}}}}});
  b.push("materials", {{"name", "defaults"}});  // glTF defaults: metallic 1, roughness 1
  b.mesh(Json::array({primitive(b, kTriangle, {{"material", 0}}), primitive(b, kTriangle, {{"material", 1}})}));
  b.scene({b.node({{"mesh", 0}})});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "mr"));
  ASSERT_EQ(scene.materials.size(), 2u);
  const Material& steel = scene.materials[0];
  EXPECT_FLOAT_EQ(steel.metallic, 0.25f);
  EXPECT_FLOAT_EQ(steel.roughness, 0.5f);
  EXPECT_FLOAT_EQ(steel.specular, 0.3f);
  EXPECT_EQ(steel.metallic_roughness_texcoord, 1);
  ASSERT_GE(steel.metallic_roughness_texture, 0);
  EXPECT_EQ(steel.base_color_texture, -1);
  // Linear, not sRGB-decoded: G = 128/255 (sRGB would give 0.2159), B = 64/255 (0.0513).
  const Vec4f texel =
      sample_texture_linear(scene.textures[static_cast<std::size_t>(steel.metallic_roughness_texture)], {0.5f, 0.5f});
  EXPECT_FLOAT_EQ(texel.y(), 128.f / 255.f);
  EXPECT_FLOAT_EQ(texel.z(), 64.f / 255.f);
  EXPECT_FLOAT_EQ(scene.materials[1].metallic, 1.f);
  EXPECT_FLOAT_EQ(scene.materials[1].roughness, 1.f);
  EXPECT_FLOAT_EQ(scene.materials[1].specular, 1.f);
  EXPECT_EQ(scene.materials[1].metallic_roughness_texture, -1);
  EXPECT_TRUE(scene.lights.empty());
}

TEST(SceneGltf, PunctualLightsArePlacedByTheirNodes) {
  TempDir dir("gltf_lights");
  GltfBuilder b = one_triangle();
  b.doc["extensionsUsed"] = {"KHR_lights_punctual"};
  b.doc["extensions"]["KHR_lights_punctual"]["lights"] = {
      {{"type", "directional"}, {"name", "sun"}, {"color", {1.0, 0.9, 0.8}}, {"intensity", 3.0}},
      {{"type", "point"}, {"intensity", 50.0}, {"range", 10.0}},
      {{"type", "spot"}, {"name", "lamp"}, {"spot", {{"innerConeAngle", 0.2}, {"outerConeAngle", 0.5}}}}};
  const double h = std::sqrt(0.5);
  // node 1: the sun, scaled (scale must not change the direction's length or the intensity)
  const int sun = b.node({{"scale", {2.0, 2.0, 2.0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  // node 2 under node 3: the point light at (1, 2, 3) + (0, 1, 0)
  const int point = b.node({{"translation", {1.0, 2.0, 3.0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  const int parent = b.node({{"translation", {0.0, 1.0, 0.0}}, {"children", {point}}});
  // node 4: the spot, rotated +90 degrees about x: its -Z axis (0, 0, -1) becomes (0, 1, 0)
  const int spot = b.node({{"rotation", {h, 0.0, 0.0, h}}, {"translation", {0.0, 0.0, 2.0}},
                           {"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}});
  b.scene({0, sun, parent, spot});
  const Scene scene = load_scene(b.write_gltf(dir.path(), "lights"));
  ASSERT_EQ(scene.lights.size(), 3u);
  const Light& l0 = scene.lights[0];
  EXPECT_EQ(l0.name, "sun");
  EXPECT_EQ(l0.type, LightType::kDirectional);
  expect_vec(l0.color, {1.f, 0.9f, 0.8f});
  EXPECT_FLOAT_EQ(l0.intensity, 3.f);
  EXPECT_NEAR((l0.direction - Vec3d(0, 0, -1)).norm(), 0.0, 1e-12);
  const Light& l1 = scene.lights[1];
  EXPECT_EQ(l1.name, "light[1]");
  EXPECT_EQ(l1.type, LightType::kPoint);
  EXPECT_FLOAT_EQ(l1.intensity, 50.f);
  EXPECT_FLOAT_EQ(l1.range, 10.f);
  EXPECT_NEAR((l1.position - Vec3d(1, 3, 3)).norm(), 0.0, 1e-12);
  const Light& l2 = scene.lights[2];
  EXPECT_EQ(l2.type, LightType::kSpot);
  EXPECT_FLOAT_EQ(l2.intensity, 1.f);  // the default
  EXPECT_FLOAT_EQ(l2.range, 0.f);      // infinite
  EXPECT_FLOAT_EQ(l2.inner_cone, 0.2f);
  EXPECT_FLOAT_EQ(l2.outer_cone, 0.5f);
  EXPECT_NEAR((l2.position - Vec3d(0, 0, 2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((l2.direction - Vec3d(0, 1, 0)).norm(), 0.0, 1e-12);
}

TEST(SceneGltf, BadLightsAndMaterialFactorsAreErrorsNamingTheField) {
  TempDir dir("gltf_bad_lights");
  const auto with_light = [](const Json& light, int node_light = 0) {
    GltfBuilder b = one_triangle();
    b.doc["extensions"]["KHR_lights_punctual"]["lights"] = Json::array({light});
    b.doc["nodes"][0]["extensions"]["KHR_lights_punctual"]["light"] = node_light;
    return b;
  };
  expect_load_error(with_light({{"type", "point"}, {"intensity", -1.0}}).write_gltf(dir.path(), "negative"),
                    "KHR_lights_punctual light 0: 'intensity' must be >= 0");
  expect_load_error(with_light({{"type", "point"}, {"intensity", "NaN"}}).write_gltf(dir.path(), "nan"),
                    "light 0: 'intensity' must be a number");
  {  // 1e999 (no NaN or infinity can be written in JSON otherwise) is refused by the JSON reader
    const fs::path path = with_light({{"type", "point"}, {"intensity", 12345.5}}).write_gltf(dir.path(), "infinite");
    std::ifstream in(path);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    ASSERT_NE(text.find("12345.5"), std::string::npos);
    text.replace(text.find("12345.5"), 7, "1e999");
    write_text(path, text);
    expect_load_error(path, "number overflow parsing '1e999'");
  }
  expect_load_error(with_light({{"type", "spot"}, {"spot", {{"innerConeAngle", 0.5}, {"outerConeAngle", 0.5}}}})
                        .write_gltf(dir.path(), "cones"),
                    "light 0 spot: needs 0 <= innerConeAngle < outerConeAngle <= pi/2");
  expect_load_error(with_light({{"type", "area"}}).write_gltf(dir.path(), "area"),
                    "light 0: 'type' 'area' is not directional, point or spot");
  expect_load_error(with_light({{"type", "point"}, {"range", 0.0}}).write_gltf(dir.path(), "range"),
                    "light 0: 'range' must be > 0");
  expect_load_error(with_light({{"type", "point"}, {"color", {1.0, -0.5, 1.0}}}).write_gltf(dir.path(), "colour"),
                    "light 0: 'color' must be finite and >= 0");
  expect_load_error(with_light({{"type", "point"}}, 3).write_gltf(dir.path(), "missing"),
                    "node 0 extensions.KHR_lights_punctual: light 3 does not exist (1 lights)");
  GltfBuilder b = one_triangle();
  b.push("materials", {{"pbrMetallicRoughness", {{"metallicFactor", 1.5}}}});
  b.doc["meshes"][0]["primitives"][0]["material"] = 0;
  expect_load_error(b.write_gltf(dir.path(), "metal"), "metallicFactor must be in [0, 1]");
}

}  // namespace
}  // namespace synthreg
