// Loading through assimp: OBJ/MTL, PLY, STL and the node hierarchy path. Geometry is compared
// against the glTF loader on the same shapes, and textures against a 2x2 image whose corners
// say which way is up (tests/data/scenes/corners.png: top row red, green; bottom blue, white).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"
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

const fs::path kData = fs::path(SYNTHREG_TEST_DATA_DIR) / "scenes";
const fs::path kModels = "/usr/share/assimp/models";

template <class T>
void append(Bytes& out, const std::vector<T>& values) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(values.data());
  out.insert(out.end(), p, p + values.size() * sizeof(T));
}

/// A glTF with one mesh (POSITION, optional TEXCOORD_0, UNSIGNED_INT indices) in a data-URI
/// buffer; `nodes` and `scene_roots` place it, `extra` is merged into the document.
fs::path write_gltf(const fs::path& path, const std::vector<float>& positions, const std::vector<float>& uv,
                    const std::vector<std::uint32_t>& indices, const Json& nodes, const std::vector<int>& roots,
                    const Json& extra = Json::object()) {
  Bytes bin;
  append(bin, positions);
  append(bin, uv);
  append(bin, indices);
  const std::size_t pos_bytes = positions.size() * 4, uv_bytes = uv.size() * 4, idx_bytes = indices.size() * 4;
  Json doc = {{"asset", {{"version", "2.0"}}},
              {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}}},
              {"bufferViews", Json::array()},
              {"accessors", Json::array()},
              {"nodes", nodes},
              {"scenes", {{{"nodes", roots}}}},
              {"scene", 0}};
  Json attributes = Json::object();
  auto add = [&doc](std::size_t offset, std::size_t length, int type, std::size_t count, const char* kind) {
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", length}});
    doc["accessors"].push_back(
        {{"bufferView", doc["bufferViews"].size() - 1}, {"componentType", type}, {"count", count}, {"type", kind}});
    return doc["accessors"].size() - 1;
  };
  attributes["POSITION"] = add(0, pos_bytes, 5126, positions.size() / 3, "VEC3");
  if (!uv.empty()) attributes["TEXCOORD_0"] = add(pos_bytes, uv_bytes, 5126, uv.size() / 2, "VEC2");
  const std::size_t idx = add(pos_bytes + uv_bytes, idx_bytes, 5125, indices.size(), "SCALAR");
  doc["meshes"] = {{{"name", "shape"}, {"primitives", {{{"attributes", attributes}, {"indices", idx}}}}}};
  doc.merge_patch(extra);
  write_text(path, doc.dump(1));
  return path;
}

// A unit cube at (2, 3, 4), 12 counter-clockwise outward triangles.
const std::vector<float> kCube = {2, 3, 4, 3, 3, 4, 3, 4, 4, 2, 4, 4, 2, 3, 5, 3, 3, 5, 3, 4, 5, 2, 4, 5};
const std::vector<std::uint32_t> kCubeFaces = {0, 2, 1, 0, 3, 2, 4, 5, 6, 4, 6, 7, 0, 1, 5, 0, 5, 4,
                                               1, 2, 6, 1, 6, 5, 2, 3, 7, 2, 7, 6, 3, 0, 4, 3, 4, 7};

struct Corner {
  Vec3f p;
  Eigen::Vector2f uv;
};
using Triangle = std::array<Corner, 3>;

/// Every triangle of the scene in world space, rotated to start at its smallest corner (which
/// keeps the winding) and sorted, so that two loaders can be compared up to vertex order.
std::vector<Triangle> canonical_triangles(const Scene& scene) {
  auto key = [](const Corner& c) {
    auto q = [](float v) { return std::lround(v * 1e4f); };
    return std::array<long, 5>{q(c.p.x()), q(c.p.y()), q(c.p.z()), q(c.uv.x()), q(c.uv.y())};
  };
  std::vector<Triangle> out;
  for (const Mesh& m : scene.meshes) {
    for (std::size_t t = 0; t < m.triangle_count(); ++t) {
      Triangle tri;
      for (std::size_t k = 0; k < 3; ++k) {
        const std::uint32_t i = m.indices[3 * t + k];
        tri[k] = {m.positions[i], m.uv0.empty() ? Eigen::Vector2f(0, 0) : m.uv0[i]};
      }
      const auto first =
          std::min_element(tri.begin(), tri.end(), [&](const Corner& a, const Corner& b) { return key(a) < key(b); });
      std::rotate(tri.begin(), first, tri.end());
      out.push_back(tri);
    }
  }
  std::sort(out.begin(), out.end(), [&](const Triangle& a, const Triangle& b) {
    return std::array{key(a[0]), key(a[1]), key(a[2])} < std::array{key(b[0]), key(b[1]), key(b[2])};
  });
  return out;
}

void expect_same_triangles(const Scene& a, const Scene& b, float tol = 1e-4f) {
  const std::vector<Triangle> ta = canonical_triangles(a), tb = canonical_triangles(b);
  ASSERT_EQ(ta.size(), tb.size());
  for (std::size_t t = 0; t < ta.size(); ++t) {
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LT((ta[t][k].p - tb[t][k].p).norm(), tol) << "triangle " << t << " corner " << k;
      EXPECT_LT((ta[t][k].uv - tb[t][k].uv).norm(), tol) << "triangle " << t << " corner " << k << " uv";
    }
  }
}

std::array<std::uint8_t, 4> texel(const Texture& t, const Eigen::Vector2f& uv) {
  const int x = std::clamp(static_cast<int>(uv.x() * static_cast<float>(t.width)), 0, t.width - 1);
  const int y = std::clamp(static_cast<int>(uv.y() * static_cast<float>(t.height)), 0, t.height - 1);
  const std::size_t i = 4 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(t.width) + static_cast<std::size_t>(x));
  return {t.rgba[i], t.rgba[i + 1], t.rgba[i + 2], t.rgba[i + 3]};
}

using Rgba = std::array<std::uint8_t, 4>;
const std::vector<std::uint8_t> kCornersRgba = {255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255, 255, 255, 255, 255};

// ---------------------------------------------------------------------------------------------

TEST(SceneAssimp, ObjGivesTheSameWorldTrianglesAsGltf) {
  TempDir dir("assimp_obj_vs_gltf");
  std::string obj = "# cube\no cube\n";
  for (std::size_t i = 0; i < kCube.size(); i += 3)
    obj += "v " + std::to_string(kCube[i]) + " " + std::to_string(kCube[i + 1]) + " " + std::to_string(kCube[i + 2]) + "\n";
  for (std::size_t i = 0; i < kCubeFaces.size(); i += 3)
    obj += "f " + std::to_string(kCubeFaces[i] + 1) + " " + std::to_string(kCubeFaces[i + 1] + 1) + " " +
           std::to_string(kCubeFaces[i + 2] + 1) + "\n";
  write_text(dir / "cube.obj", obj);
  const Scene from_obj = load_scene(dir / "cube.obj");
  const Scene from_gltf = load_scene(write_gltf(dir / "cube.gltf", kCube, {}, kCubeFaces, {{{"mesh", 0}}}, {0}));
  EXPECT_EQ(from_obj.triangle_count(), 12u);
  ASSERT_EQ(from_obj.instance_names.size(), 1u);
  EXPECT_EQ(from_obj.meshes.at(0).instance_id, 1);
  expect_same_triangles(from_obj, from_gltf, 1e-6f);
}

TEST(SceneAssimp, NodeHierarchyMatchesTheGltfLoader) {
  // The same file through both loaders: assimp's row-major aiMatrix4x4 chain, its v-up UVs and
  // the winding flip of a mirrored node must give what the glTF loader gives.
  TempDir dir("assimp_nodes");
  const std::vector<float> positions = {0, 0, 0, 1, 0, 0, 0, 2, 0, 0.5f, 0.5f, 1};
  const std::vector<float> uv = {0.1f, 0.2f, 0.9f, 0.2f, 0.1f, 0.7f, 0.5f, 0.5f};
  const std::vector<std::uint32_t> faces = {0, 1, 2, 0, 1, 3, 1, 2, 3, 2, 0, 3};
  const float r = std::sqrt(0.5f);
  const Json nodes = {
      {{"name", "parent"}, {"translation", {1, 2, 3}}, {"rotation", {0, 0, r, r}}, {"scale", {2, 2, 2}}, {"children", {1, 2}}},
      {{"name", "child"}, {"mesh", 0}, {"matrix", {3, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 5, 1}}},
      {{"name", "mirrored"}, {"mesh", 0}, {"scale", {1, -1, 1}}, {"translation", {-4, 0, 0}}}};
  const fs::path path = write_gltf(dir / "nodes.gltf", positions, uv, faces, nodes, {0});
  const Scene gltf = load_gltf(path);
  const Scene assimp = load_with_assimp(path);
  gltf.validate(path.string());
  assimp.validate(path.string());
  EXPECT_EQ(gltf.triangle_count(), 8u);
  expect_same_triangles(gltf, assimp);
  // (1,0,0) of "child" at (1,8,13), as worked out in test_scene_gltf.
  const auto tris = canonical_triangles(assimp);
  EXPECT_TRUE(std::any_of(tris.begin(), tris.end(), [](const Triangle& t) {
    return std::any_of(t.begin(), t.end(), [](const Corner& c) { return (c.p - Vec3f(1, 8, 13)).norm() < 1e-4f; });
  }));
}

TEST(SceneAssimp, TexturedObjPutsVOneOnTheTopRowOfTheImage) {
  const Scene scene = load_scene(kData / "textured_quad.obj");
  ASSERT_EQ(scene.meshes.size(), 1u);
  ASSERT_EQ(scene.textures.size(), 1u);
  const Mesh& m = scene.meshes[0];
  ASSERT_GE(m.material, 0);
  const Material& mat = scene.materials[static_cast<std::size_t>(m.material)];
  EXPECT_EQ(mat.name, "corners");
  // MTL Kd and d, taken as the linear base colour as assimp gives them.
  EXPECT_FLOAT_EQ(mat.base_color.x(), 0.2f);
  EXPECT_FLOAT_EQ(mat.base_color.y(), 0.4f);
  EXPECT_FLOAT_EQ(mat.base_color.z(), 0.6f);
  EXPECT_FLOAT_EQ(mat.base_color.w(), 0.5f);
  ASSERT_EQ(mat.base_color_texture, 0);
  const Texture& t = scene.textures[0];
  EXPECT_EQ(t.width, 2);
  EXPECT_EQ(t.height, 2);
  EXPECT_EQ(t.rgba, kCornersRgba);
  EXPECT_EQ(t.wrap_s, Wrap::kRepeat);

  ASSERT_EQ(m.uv0.size(), m.positions.size());
  ASSERT_EQ(m.positions.size(), 4u);
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3f& p = m.positions[i];
    // vt v = 1 (the OBJ quad's top edge, y = 1) is the image's top row, Scene v = 0.
    EXPECT_NEAR(m.uv0[i].y(), 1.f - p.y(), 1e-6f);
    EXPECT_NEAR(m.uv0[i].x(), p.x(), 1e-6f);
    const Rgba expected = p.y() > 0.5f ? (p.x() < 0.5f ? Rgba{255, 0, 0, 255} : Rgba{0, 255, 0, 255})
                                       : (p.x() < 0.5f ? Rgba{0, 0, 255, 255} : Rgba{255, 255, 255, 255});
    EXPECT_EQ(texel(t, m.uv0[i]), expected) << "vertex " << i;
  }
  ASSERT_EQ(m.normals.size(), 4u);
  for (const Vec3f& n : m.normals) EXPECT_NEAR(n.z(), 1.f, 1e-6f);
}

// Texture decoding lives in a plugin (src/image_plugin.hpp, OpenImageIO loaded on first use).
// A program that finds none, or finds a file that is not one, fails the scene load with a
// message saying so; it never crashes. (A copy of synthgen outside the build tree finds no
// plugin beside it; SYNTHREG_PLUGIN_DIR is searched first.)
TEST(SceneAssimp, AMissingOrBrokenImagePluginIsAClearError) {
  const test::TempDir dir("plugin");
  fs::create_directories(dir / "bin");
  fs::copy_file(SYNTHREG_SYNTHGEN, dir / "bin" / "synthgen");
  const std::string args = std::string(" ") + (kData / "textured_quad.obj").string() + " --views 2 --width 16 --height 12 -q -o ";
  const test::RunResult missing =
      test::run_command("SYNTHREG_PLUGIN_DIR= " + (dir / "bin" / "synthgen").string() + args + (dir / "a").string(), dir / "log.txt");
  EXPECT_EQ(missing.code, 1) << missing.out;
  EXPECT_NE(missing.out.find("the image plugin libsynthreg_oiio_images.so (OpenImageIO) was not found"), std::string::npos)
      << missing.out;
  fs::create_directories(dir / "plugins");
  test::write_text(dir / "plugins" / "libsynthreg_oiio_images.so", "not a shared library");
  const test::RunResult broken = test::run_command("SYNTHREG_PLUGIN_DIR=" + (dir / "plugins").string() + " " +
                                                       (dir / "bin" / "synthgen").string() + args + (dir / "b").string(),
                                                   dir / "log.txt");
  EXPECT_EQ(broken.code, 1) << broken.out;
  EXPECT_NE(broken.out.find((dir / "plugins" / "libsynthreg_oiio_images.so").string() + ": cannot load"), std::string::npos)
      << broken.out;
  EXPECT_FALSE(fs::exists(dir / "a"));
  EXPECT_FALSE(fs::exists(dir / "b"));
}

TEST(SceneAssimp, MissingTextureIsAnErrorUnlessAllowed) {
  TempDir dir("assimp_missing_texture");
  write_text(dir / "m.mtl", "newmtl m\nKd 0.5 0.5 0.5\nmap_Kd missing.png\n");
  write_text(dir / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n");
  expect_load_error(dir / "m.obj", "texture 'missing.png': file '" + (dir / "missing.png").string() + "' not found");
  LoadOptions allow;
  allow.allow_missing_textures = true;
  const Scene scene = load_scene(dir / "m.obj", allow);
  EXPECT_TRUE(scene.textures.empty());
  ASSERT_FALSE(scene.materials.empty());
  for (const Material& m : scene.materials) EXPECT_EQ(m.base_color_texture, -1);
  EXPECT_TRUE(has_warning(scene, "missing.png"));
}

// The model's folder bounds what assimp may open (an OBJ's material library) and what a
// material may name as its texture; an exporter's absolute path still finds the file beside
// the model, as before.
TEST(SceneAssimp, ReferencesOutsideTheModelsFolderAreRefused) {
  TempDir root("assimp_outside");
  const fs::path dir = root.path() / "scene", outside = root.path() / "outside";
  fs::create_directories(dir);
  fs::create_directories(outside);
  const std::string triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n";
  write_text(outside / "m.mtl", "newmtl m\nKd 0.9 0.1 0.1\n");
  fs::copy_file(kData / "corners.png", outside / "tex.png");
  LoadOptions lifted;
  lifted.allow_outside_references = true;

  write_text(dir / "lib.obj", "mtllib ../outside/m.mtl\n" + triangle);
  expect_load_error(dir / "lib.obj", "the model refers to '");
  expect_load_error(dir / "lib.obj", "m.mtl', which is not inside the scene's folder");
  const Scene lib = load_scene(dir / "lib.obj", lifted);
  ASSERT_FALSE(lib.materials.empty());
  EXPECT_TRUE(std::any_of(lib.materials.begin(), lib.materials.end(),
                          [](const Material& m) { return m.base_color.x() > 5 * m.base_color.y(); }));

  write_text(dir / "up.mtl", "newmtl m\nmap_Kd ../outside/tex.png\n");
  write_text(dir / "up.obj", "mtllib up.mtl\n" + triangle);
  expect_load_error(dir / "up.obj", "texture '../outside/tex.png': '../outside/tex.png' leaves the scene's folder");
  EXPECT_EQ(load_scene(dir / "up.obj", lifted).textures.size(), 1u);

  write_text(dir / "abs.mtl", "newmtl m\nmap_Kd " + (outside / "tex.png").string() + "\n");
  write_text(dir / "abs.obj", "mtllib abs.mtl\n" + triangle);
  expect_load_error(dir / "abs.obj", "the absolute path '" + (outside / "tex.png").string() + "'");
  fs::copy_file(kData / "corners.png", dir / "tex.png");  // the file of that name beside the model
  EXPECT_EQ(load_scene(dir / "abs.obj").textures.size(), 1u);
}

TEST(SceneAssimp, PlyVertexColoursAreSrgbConvertedToLinear) {
  TempDir dir("assimp_ply");
  write_text(dir / "tri.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
             "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
             "property list uchar int vertex_indices\nend_header\n"
             "0 0 0 255 128 0\n1 0 0 0 0 0\n0 1 0 64 191 255\n3 0 1 2\n");
  const Scene scene = load_scene(dir / "tri.ply");
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& m = scene.meshes[0];
  ASSERT_EQ(m.colors.size(), m.positions.size());
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const Vec3f& p = m.positions[i];
    const std::array<std::uint8_t, 3> srgb = p.x() > 0.5f   ? std::array<std::uint8_t, 3>{0, 0, 0}
                                             : p.y() > 0.5f ? std::array<std::uint8_t, 3>{64, 191, 255}
                                                            : std::array<std::uint8_t, 3>{255, 128, 0};
    for (Eigen::Index c = 0; c < 3; ++c)
      EXPECT_NEAR(m.colors[i][c], srgb8_to_linear(srgb[static_cast<std::size_t>(c)]), 1e-6f) << i;
    EXPECT_FLOAT_EQ(m.colors[i].w(), 1.f);
  }
  // 128 is mid-grey in sRGB, about 0.216 linear: the conversion really happened.
  EXPECT_NEAR(srgb8_to_linear(128), 0.2158605f, 1e-5f);
}

TEST(SceneAssimp, StlLoadsThroughTheSamePath) {
  TempDir dir("assimp_stl");
  write_text(dir / "t.stl",
             "solid t\n facet normal 0 0 1\n  outer loop\n   vertex 1 1 0\n   vertex -1 1 0\n   vertex 0 -1 0\n  endloop\n "
             "endfacet\nendsolid t\n");
  const Scene scene = load_scene(dir / "t.stl");
  ASSERT_EQ(scene.triangle_count(), 1u);
  const Mesh& m = scene.meshes[0];
  const Vec3f a = m.positions[m.indices[0]], b = m.positions[m.indices[1]], c = m.positions[m.indices[2]];
  EXPECT_NEAR((b - a).cross(c - a).normalized().z(), 1.f, 1e-6f) << "winding kept";
  EXPECT_EQ(scene.instance_names.size(), 1u);
}

TEST(SceneAssimp, EmbeddedCompressedTextureDecodesFromMemory) {
  // assimp's glTF importer turns a data-URI image into the embedded texture "*0".
  TempDir dir("assimp_embedded");
  const Json extra = {{"images", {{{"uri", "data:image/png;base64," + base64(read_bytes(kData / "corners.png"))}}}},
                      {"textures", {{{"source", 0}}}},
                      {"materials", {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}}},
                      {"meshes", {{{"name", "quad"}}}}};
  const fs::path path =
      write_gltf(dir / "embedded.gltf", {0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 1, 1, 1, 1, 0}, {0, 1, 2}, {{{"mesh", 0}}}, {0});
  Json doc = Json::parse(std::ifstream(path));
  doc.merge_patch({{"images", extra["images"]}, {"textures", extra["textures"]}, {"materials", extra["materials"]}});
  doc["meshes"][0]["primitives"][0]["material"] = 0;
  write_text(path, doc.dump());
  const Scene assimp = load_with_assimp(path);
  const Scene gltf = load_gltf(path);
  ASSERT_EQ(assimp.textures.size(), 1u);
  EXPECT_EQ(assimp.textures[0].rgba, kCornersRgba);
  EXPECT_EQ(assimp.textures[0].rgba, gltf.textures.at(0).rgba);
  expect_same_triangles(gltf, assimp);
}

TEST(SceneAssimp, RawEmbeddedTexelsAreRead) {
  const fs::path mdl = kModels / "MDL" / "MDL (HL1)" / "alpha_test.mdl";
  if (!fs::exists(mdl)) GTEST_SKIP() << mdl << " is not installed (assimp-testmodels)";
  // Half-Life 1 models carry palette textures, which assimp expands into aiTexel arrays.
  const Scene scene = load_scene(mdl);
  ASSERT_EQ(scene.textures.size(), 1u);
  const Texture& t = scene.textures[0];
  EXPECT_GT(t.width, 0);
  EXPECT_EQ(t.rgba.size(), static_cast<std::size_t>(t.width * t.height * 4));
  EXPECT_TRUE(std::any_of(t.rgba.begin(), t.rgba.end(), [](std::uint8_t v) { return v != 0; }));
}

TEST(SceneAssimp, ColladaAndFbxLoadThroughTheSamePath) {
  const fs::path duck = kModels / "Collada" / "duck.dae";
  const fs::path box = kModels / "FBX" / "box.fbx";
  if (!fs::exists(duck) || !fs::exists(box)) GTEST_SKIP() << "assimp-testmodels is not installed";
  // 4212 = the sum of (vcount - 2) over duck.dae's one <polylist> (python3 on the XML).
  const Scene d = load_scene(duck);
  EXPECT_EQ(d.triangle_count(), 4212u);
  EXPECT_EQ(d.textures.size(), 1u);
  const Scene b = load_scene(box);
  EXPECT_EQ(b.triangle_count(), 12u);
}

TEST(SceneAssimp, NonFiniteVertexIsAnError) {
  TempDir dir("assimp_nan");
  // Binary PLY: ASCII parsers differ on "nan", the bytes do not.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::vector<float> v = {0, 0, 0, 1, 0, 0, 0, std::numeric_limits<float>::quiet_NaN(), 0};
  ply.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  const std::vector<std::int32_t> face = {0, 1, 2};
  ply += '\x03';
  ply.append(reinterpret_cast<const char*>(face.data()), face.size() * sizeof(std::int32_t));
  write_text(dir / "nan.ply", ply);
  expect_load_error(dir / "nan.ply", "non-finite position");
}

TEST(SceneAssimp, BrokenFilesAreErrorsNamingTheFile) {
  TempDir dir("assimp_broken");
  write_text(dir / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\np 1 2 3\n");
  expect_load_error(dir / "points.obj", "no triangles");
  write_text(dir / "lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n");
  expect_load_error(dir / "lines.obj", "no triangles");
  std::string garbage;
  for (int i = 0; i < 300; ++i) garbage += static_cast<char>((i * 7919 + 13) & 0xFF);
  write_text(dir / "garbage.ply", garbage);
  expect_load_error(dir / "garbage.ply", "assimp");
  write_text(dir / "garbage.fbx", garbage);
  expect_load_error(dir / "garbage.fbx", "assimp");
  write_text(dir / "index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
  expect_load_error(dir / "index.obj", "out of range");
}

TEST(SceneAssimp, TruncatedPlyIsAnErrorNotAHangOrAnAbort) {
  TempDir dir("assimp_truncated_ply");
  const std::string header =
      "ply\nformat ascii 1.0\nelement vertex 8\nproperty float32 x\nproperty float32 y\nproperty float32 z\n"
      "element face 6\nproperty list uint8 int32 vertex_index\n";
  // assimp 5.2 never returns from a header without end_header.
  write_text(dir / "no_end.ply", header);
  expect_load_error(dir / "no_end.ply", "no 'end_header' line");
  write_text(dir / "orphan_property.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n");
  expect_load_error(dir / "orphan_property.ply", "PLY header line 3");
  // Truncated data trips one of assimp's internal assertions, whose default handler aborts.
  write_text(dir / "short_data.ply", header + "end_header\n0 0 0\n0 0 1\n0");
  expect_load_error(dir / "short_data.ply", "assimp");
}

// OBJ's PBR extension (MTL Pr, Pm) reaches the material through assimp's roughness and metallic
// factors; a material without them is a rough dielectric.
TEST(SceneAssimp, ObjPbrRoughnessAndMetallicAreRead) {
  TempDir dir("assimp_pbr");
  write_text(dir / "m.mtl", "newmtl shiny\nKd 0.5 0.5 0.5\nPr 0.25\nPm 0.75\nnewmtl plain\nKd 0.2 0.2 0.2\n");
  write_text(dir / "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nusemtl shiny\nf 1 2 3\nusemtl plain\nf 1 3 4\n");
  const Scene scene = load_scene(dir / "m.obj");
  bool seen_shiny = false, seen_plain = false;
  for (const Material& m : scene.materials) {
    if (m.name == "shiny") {
      seen_shiny = true;
      EXPECT_FLOAT_EQ(m.roughness, 0.25f);
      EXPECT_FLOAT_EQ(m.metallic, 0.75f);
    } else if (m.name == "plain") {
      seen_plain = true;
      EXPECT_FLOAT_EQ(m.roughness, 1.f);
      EXPECT_FLOAT_EQ(m.metallic, 0.f);
    }
  }
  EXPECT_TRUE(seen_shiny);
  EXPECT_TRUE(seen_plain);
}

}  // namespace
}  // namespace synthreg
