// The PLY scene reader (src/scene_ply.cpp). Every file is written here, in each of PLY's three
// body formats, and checked twice: against the geometry the test wrote (worked out by hand)
// and against assimp's import of the same file (load_with_assimp), which the reader replaces.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"
#include "test_support.hpp"

namespace synthreg {
namespace {

namespace fs = std::filesystem;
using test::expect_load_error;
using test::has_warning;
using test::TempDir;
using test::write_text;

// A unit square (a quad), a pentagon beside it, a line "face" (skipped) between them.
struct Vertex {
  float x, y, z;
  double nx, ny, nz;
  std::uint8_t r, g, b;
  float s, t;
};
const std::vector<Vertex> kVertices = {
    {0, 0, 0, 0, 0, 2, 255, 0, 0, 0, 0},        {1, 0, 0, 0, 0, 1, 0, 255, 0, 1, 0},
    {1, 1, 0, 0, 0, 1, 0, 0, 255, 1, 1},        {0, 1, 0, 0, 0, 1, 128, 128, 128, 0, 1},
    {2, 0, 0.5f, 0, 0, 1, 10, 20, 30, 0.2f, 0.3f}, {3, 0, 0.5f, 0, 0, 1, 40, 50, 60, 0.4f, 0.5f},
    {3.5f, 1, 0.5f, 0, 0, 1, 70, 80, 90, 0.6f, 0.7f}, {2.5f, 2, 0.5f, 0, 0, 1, 100, 110, 120, 0.8f, 0.9f},
    {1.5f, 1, 0.5f, 0, 0, 1, 130, 140, 150, 1.0f, 0.1f},
};
const std::vector<std::vector<int>> kFaces = {{0, 1, 2, 3}, {1, 4}, {4, 5, 6, 7, 8}};
// The fans those faces make: (0 1 2) (0 2 3) and (4 5 6) (4 6 7) (4 7 8).
const std::vector<std::array<int, 3>> kTriangles = {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}, {4, 7, 8}};

enum class Body { kAscii, kLittle, kBig };

template <class T>
void put(std::string& out, T value, Body body) {
  std::array<char, sizeof(T)> bytes;
  std::memcpy(bytes.data(), &value, sizeof(T));
  if ((body == Body::kBig) == (std::endian::native == std::endian::little)) std::reverse(bytes.begin(), bytes.end());
  out.append(bytes.data(), bytes.size());
}

/// The test's PLY: an `edge` element between vertices and faces, a per-face `flags` byte after
/// the index list, faces indexed with `index_type` (int, uint, ushort or uchar).
std::string write_ply(Body body, const std::string& index_type) {
  std::ostringstream h;
  h << "ply\nformat " << (body == Body::kAscii ? "ascii" : body == Body::kLittle ? "binary_little_endian" : "binary_big_endian")
    << " 1.0\ncomment written by test_scene_ply\nelement vertex " << kVertices.size()
    << "\nproperty float x\nproperty float y\nproperty float z\nproperty double nx\nproperty double ny\nproperty double nz\n"
       "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float s\nproperty float t\n"
       "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
    << "element face " << kFaces.size() << "\nproperty list uchar " << index_type << " vertex_indices\nproperty uchar flags\nend_header\n";
  std::string out = h.str();
  if (body == Body::kAscii) {
    std::ostringstream b;
    b.precision(9);
    for (const Vertex& v : kVertices)
      b << v.x << ' ' << v.y << ' ' << v.z << ' ' << v.nx << ' ' << v.ny << ' ' << v.nz << ' ' << int(v.r) << ' ' << int(v.g) << ' '
        << int(v.b) << ' ' << v.s << ' ' << v.t << "\n";
    b << "0 1\n";
    for (const auto& f : kFaces) {
      b << f.size();
      for (int i : f) b << ' ' << i;
      b << " 7\n";
    }
    return out + b.str();
  }
  for (const Vertex& v : kVertices) {
    put(out, v.x, body), put(out, v.y, body), put(out, v.z, body);
    put(out, v.nx, body), put(out, v.ny, body), put(out, v.nz, body);
    put(out, v.r, body), put(out, v.g, body), put(out, v.b, body);
    put(out, v.s, body), put(out, v.t, body);
  }
  put(out, std::int32_t{0}, body), put(out, std::int32_t{1}, body);
  for (const auto& f : kFaces) {
    put(out, static_cast<std::uint8_t>(f.size()), body);
    for (int i : f) {
      if (index_type == "int") put(out, static_cast<std::int32_t>(i), body);
      if (index_type == "uint") put(out, static_cast<std::uint32_t>(i), body);
      if (index_type == "ushort") put(out, static_cast<std::uint16_t>(i), body);
      if (index_type == "uchar") put(out, static_cast<std::uint8_t>(i), body);
    }
    put(out, std::uint8_t{7}, body);
  }
  return out;
}

void expect_written_geometry(const Scene& scene) {
  ASSERT_EQ(scene.meshes.size(), 1u);
  const Mesh& m = scene.meshes[0];
  ASSERT_EQ(m.triangle_count(), kTriangles.size());
  ASSERT_EQ(m.colors.size(), m.positions.size());
  ASSERT_EQ(m.normals.size(), m.positions.size());
  ASSERT_EQ(m.uv0.size(), m.positions.size());
  for (std::size_t t = 0; t < kTriangles.size(); ++t)
    for (std::size_t c = 0; c < 3; ++c) {
      const Vertex& v = kVertices[static_cast<std::size_t>(kTriangles[t][c])];
      const std::uint32_t i = m.indices[3 * t + c];
      EXPECT_EQ(m.positions[i], Vec3f(v.x, v.y, v.z)) << t << " " << c;
      EXPECT_NEAR(m.normals[i].z(), 1.f, 1e-7f);  // (0 0 2) normalised
      EXPECT_FLOAT_EQ(m.colors[i].x(), srgb8_to_linear(v.r));
      EXPECT_FLOAT_EQ(m.colors[i].z(), srgb8_to_linear(v.b));
      EXPECT_FLOAT_EQ(m.colors[i].w(), 1.f);
      EXPECT_FLOAT_EQ(m.uv0[i].x(), v.s);
      EXPECT_FLOAT_EQ(m.uv0[i].y(), 1.f - v.t);
    }
  ASSERT_EQ(scene.materials.size(), 1u);
  EXPECT_EQ(scene.materials[0].base_color, Vec4f(1, 1, 1, 1));  // white under vertex colours
  EXPECT_TRUE(has_warning(scene, "1 point or line faces skipped"));
}

double area(const Mesh& m, std::size_t t) {
  const auto p = [&](std::size_t c) { return m.positions[m.indices[3 * t + c]].cast<double>(); };
  return 0.5 * (p(1) - p(0)).cross(p(2) - p(0)).norm();
}

/// The same triangles with the same attributes as assimp's import: the quad's two corner by
/// corner, in order; the pentagon, which assimp cuts by ear clipping rather than as a fan, as
/// the same area over the same corners.
void expect_same_as_assimp(const Scene& ours, const Scene& assimp) {
  ASSERT_EQ(ours.meshes.size(), assimp.meshes.size());
  ASSERT_EQ(ours.triangle_count(), assimp.triangle_count());
  const Mesh &a = ours.meshes[0], &b = assimp.meshes[0];
  for (std::size_t k = 0; k < a.indices.size(); ++k) {
    const std::uint32_t i = a.indices[k], j = b.indices[k];
    if (k >= 6) {
      std::size_t same = 0;  // b's corner k is one of our corners, with the same attributes
      for (std::size_t q = 6; q < a.indices.size(); ++q) {
        const std::uint32_t i2 = a.indices[q];
        if (a.positions[i2] == b.positions[j]) {
          ++same;
          EXPECT_TRUE(a.colors[i2].isApprox(b.colors[j], 1e-6f)) << k;
          EXPECT_TRUE(a.normals[i2].isApprox(b.normals[j], 1e-6f)) << k;
          EXPECT_TRUE(a.uv0[i2].isApprox(b.uv0[j], 1e-6f)) << k;
        }
      }
      EXPECT_GT(same, 0u) << k;
      continue;
    }
    EXPECT_EQ(a.positions[i], b.positions[j]) << k;
    EXPECT_TRUE(a.colors[i].isApprox(b.colors[j], 1e-6f)) << k;
    EXPECT_TRUE(a.normals[i].isApprox(b.normals[j], 1e-6f)) << k;
    EXPECT_TRUE(a.uv0[i].isApprox(b.uv0[j], 1e-6f)) << k;
  }
  double ours_area = 0, assimp_area = 0;
  for (std::size_t t = 2; t < a.triangle_count(); ++t) ours_area += area(a, t), assimp_area += area(b, t);
  EXPECT_NEAR(ours_area, assimp_area, 1e-6);
  EXPECT_EQ(ours.materials[0].base_color, assimp.materials[static_cast<std::size_t>(b.material)].base_color);
  EXPECT_EQ(ours.instance_names, assimp.instance_names);  // dataset.json's `instances` as before
}

TEST(ScenePly, EveryBodyFormatAndIndexTypeGivesTheWrittenMeshAsAssimpDoes) {
  TempDir dir("ply_formats");
  for (const Body body : {Body::kAscii, Body::kLittle, Body::kBig})
    for (const std::string index : {"int", "uint", "ushort", "uchar"}) {
      const fs::path path = dir / ("mesh_" + std::to_string(static_cast<int>(body)) + "_" + index + ".ply");
      write_text(path, write_ply(body, index));
      SCOPED_TRACE(path.string());
      const Scene scene = load_scene(path);
      expect_written_geometry(scene);
      expect_same_as_assimp(scene, load_with_assimp(path));
    }
}

TEST(ScenePly, WithoutColoursTheMaterialIsWhiteAsAssimpsWas) {
  TempDir dir("ply_grey");
  write_text(dir / "grey.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
             "element face 1\nproperty list uchar int vertex_index\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  const Scene ours = load_scene(dir / "grey.ply"), assimp = load_with_assimp(dir / "grey.ply");
  EXPECT_EQ(ours.materials[0].base_color, Vec4f(1.f, 1.f, 1.f, 1.f));
  EXPECT_EQ(ours.materials[0].base_color, assimp.materials[static_cast<std::size_t>(assimp.meshes[0].material)].base_color);
  EXPECT_TRUE(ours.meshes[0].normals.empty());
  EXPECT_TRUE(ours.meshes[0].colors.empty());
}

TEST(ScenePly, FacesBeforeVerticesAreReadAndChecked) {
  TempDir dir("ply_order");
  const std::string head = "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\n"
                           "property float x\nproperty float y\nproperty float z\nend_header\n";
  write_text(dir / "ok.ply", head + "3 2 1 0\n0 0 0\n1 0 0\n0 1 0\n");
  const Scene scene = load_scene(dir / "ok.ply");
  ASSERT_EQ(scene.triangle_count(), 1u);
  EXPECT_EQ(scene.meshes[0].positions[scene.meshes[0].indices[0]], Vec3f(0, 1, 0));
  write_text(dir / "bad.ply", head + "3 0 1 3\n0 0 0\n1 0 0\n0 1 0\n");
  expect_load_error(dir / "bad.ply", "index 3 is out of range (3 vertices)");
}

TEST(ScenePly, MalformedFilesAreClearErrors) {
  TempDir dir("ply_bad");
  const std::string vertex3 = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string face1 = "element face 1\nproperty list uchar int vertex_indices\n";
  const std::string tri = "0 0 0\n1 0 0\n0 1 0\n";
  struct Case {
    const char* stem;
    std::string text;
    const char* reason;
  };
  std::string truncated_binary = write_ply(Body::kLittle, "int");
  truncated_binary.resize(truncated_binary.size() - 5);
  const std::vector<Case> cases = {
      {"no_magic", "plx\nformat ascii 1.0\nend_header\n", "not 'ply'"},
      {"bad_format", "ply\nformat binary_middle_endian 1.0\n" + vertex3 + "end_header\n", "PLY header line 2"},
      {"bad_type", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float3 x\nend_header\n", "PLY header line 4"},
      {"no_end", "ply\nformat ascii 1.0\n" + vertex3, "no 'end_header'"},
      {"no_xyz", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n0\n", "has no x, y and z"},
      {"truncated_ascii", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n" + tri + "3 0 1\n", "face 0: the file ends early"},
      {"truncated_binary", truncated_binary, "face 2: the file ends early"},
      {"not_a_number", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n0 0 zero\n1 0 0\n0 1 0\n3 0 1 2\n",
       "vertex 0: a value is not a number"},
      {"nan", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n0 0 nan\n1 0 0\n0 1 0\n3 0 1 2\n",
       "vertex 0: has a non-finite position"},
      {"out_of_range", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n" + tri + "3 0 1 3\n",
       "face 0: index 3 is out of range (3 vertices)"},
      {"negative", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n" + tri + "3 0 -1 2\n", "face 0: index -1"},
      {"fraction", "ply\nformat ascii 1.0\n" + vertex3 + face1 + "end_header\n" + tri + "3 0 1.5 2\n", "not an integer"},
      {"float_index", "ply\nformat ascii 1.0\n" + vertex3 + "element face 1\nproperty list uchar float vertex_indices\nend_header\n" +
                          tri + "3 0 1 2\n", "floating-point values"},
      {"huge_count", "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
                     "property float z\nend_header\n0000", "vertex 0: the file ends early"},
      {"points_only", "ply\nformat ascii 1.0\n" + vertex3 + "end_header\n" + tri, "has no triangles"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.stem);
    const fs::path path = dir / (std::string(c.stem) + ".ply");
    write_text(path, c.text);
    expect_load_error(path, c.reason);
  }
}

// Files no project code wrote: assimp's own PLY test models (Debian's assimp-testmodels), read
// here and by assimp. Meshes give the same surface (area), corners and attributes; point clouds
// and a list on the vertex element (no faces) are refused by both.
TEST(ScenePly, AssimpsTestModelsReadAsAssimpReadsThem) {
  const fs::path dir = "/usr/share/assimp/models/PLY";
  if (!fs::exists(dir)) GTEST_SKIP() << dir << " is not installed (scripts/install-deps installs assimp-testmodels)";
  const auto total_area = [](const Mesh& m) {
    double sum = 0;
    for (std::size_t t = 0; t < m.triangle_count(); ++t) sum += area(m, t);
    return sum;
  };
  for (const char* name : {"Wuson.ply", "cube.ply", "cube_binary.ply", "cube_uv.ply", "float-color.ply"}) {
    SCOPED_TRACE(name);
    const Scene ours = load_scene(dir / name), assimp = load_with_assimp(dir / name);
    ASSERT_EQ(ours.meshes.size(), 1u);
    ASSERT_EQ(assimp.meshes.size(), 1u);
    const Mesh &a = ours.meshes[0], &b = assimp.meshes[0];
    ASSERT_EQ(a.triangle_count(), b.triangle_count());
    EXPECT_NEAR(total_area(a), total_area(b), 1e-6 * total_area(b));
    EXPECT_EQ(a.colors.size() > 0, b.colors.size() > 0);
    EXPECT_EQ(a.uv0.size() > 0, b.uv0.size() > 0);
    EXPECT_EQ(a.normals.size() > 0, b.normals.size() > 0);
    // Every corner assimp has is one of ours, with the same colour and texture coordinate.
    for (std::size_t k = 0; k < b.indices.size(); k += 7) {
      const std::uint32_t j = b.indices[k];
      // assimp parses ASCII with its own fast_atof, which can differ from a correctly rounded
      // parse by a few float steps: hence tolerances, not equality.
      const auto match = std::find_if(a.indices.begin(), a.indices.end(), [&](std::uint32_t i) {
        return (a.positions[i] - b.positions[j]).norm() < 1e-6f && (a.uv0.empty() || (a.uv0[i] - b.uv0[j]).norm() < 1e-6f);
      });
      ASSERT_NE(match, a.indices.end()) << k;
      if (!a.colors.empty()) {
        EXPECT_LT((a.colors[*match] - b.colors[j]).norm(), 1e-6f) << k;
      }
    }
    EXPECT_EQ(ours.instance_names, assimp.instance_names);
  }
  for (const char* name : {"points.ply", "pond.0.ply", "issue623.ply"}) {
    SCOPED_TRACE(name);
    EXPECT_THROW((void)load_scene(dir / name), Error);
    EXPECT_THROW((void)load_with_assimp(dir / name), Error);
  }
}

// A PLY that names its texture (MeshLab's `comment TextureFile`) keeps its geometry and
// coordinates; the texture is not read (assimp's PLY reader, which read it before, is not safe on
// malformed files), and a warning says so.
TEST(ScenePly, ATextureFileCommentIsReportedAndTheMeshKept) {
  TempDir dir("ply_texture");
  fs::copy_file(fs::path(SYNTHREG_TEST_DATA_DIR) / "scenes" / "corners.png", dir / "tex.png");
  write_text(dir / "textured.ply",
             "ply\nformat ascii 1.0\ncomment TextureFile tex.png\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nproperty float s\nproperty float t\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n");
  const Scene scene = load_scene(dir / "textured.ply");
  EXPECT_EQ(scene.triangle_count(), 1u);
  EXPECT_TRUE(scene.textures.empty());
  ASSERT_EQ(scene.meshes[0].uv0.size(), 3u);
  EXPECT_FLOAT_EQ(scene.meshes[0].uv0[2].y(), 0.f);  // t = 1 is the top row
  EXPECT_TRUE(has_warning(scene, "'TextureFile' comment names is not read"));
}

}  // namespace
}  // namespace synthreg
