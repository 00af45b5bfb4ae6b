// The same geometry through three containers and two loaders renders the same depth: a .glb,
// an embedded (data-URI) .gltf, an external-buffer .gltf (tinygltf), and an OBJ of the same
// world-space triangles (assimp).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "synthreg/generator/rig.hpp"
#include "synthreg/raycaster.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace synthreg;

namespace {

const fs::path kBox = "/usr/share/assimp/models/glTF2";

std::vector<Mat4d> ring_of(const RayCaster& caster, const PinholeIntrinsics& k) {
  RigSpec spec;
  spec.views = 5;
  return make_rig(spec, caster, k, 0).T_world_camera;
}

// Writes the loaded world-space triangles as an OBJ, with enough digits to round-trip floats.
void write_obj(const Scene& scene, const fs::path& path) {
  std::ofstream out(path);
  std::size_t base = 1;
  for (const Mesh& m : scene.meshes) {
    char line[128];
    for (const Vec3f& p : m.positions) {
      std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", double(p.x()), double(p.y()), double(p.z()));
      out << line;
    }
    for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3)
      out << "f " << base + m.indices[t] << ' ' << base + m.indices[t + 1] << ' ' << base + m.indices[t + 2] << '\n';
    base += m.positions.size();
  }
}

}  // namespace

TEST(SceneEquivalence, GlbEmbeddedExternalGltfAndObjGiveIdenticalDepth) {
  const fs::path external = kBox / "BoxTextured-glTF/BoxTextured.gltf";
  const fs::path embedded = kBox / "BoxTextured-glTF-Embedded/BoxTextured.gltf";
  const fs::path binary = kBox / "BoxTextured-glTF-Binary/BoxTextured.glb";
  if (!fs::exists(external) || !fs::exists(embedded) || !fs::exists(binary)) GTEST_SKIP() << "assimp-testmodels not installed";
  test::TempDir dir("equiv");
  const Scene reference = load_scene(external);
  write_obj(reference, dir / "box.obj");
  const PinholeIntrinsics k{320, 240, 260.0, 260.0, 159.5, 119.5};
  const RayCaster ref_caster(reference, 2);
  const std::vector<Mat4d> poses = ring_of(ref_caster, k);
  std::vector<std::vector<float>> ref_depth;
  std::size_t hits = 0;
  for (const Mat4d& pose : poses) {
    ref_depth.push_back(ref_caster.render(k, pose).depth);
    for (float d : ref_depth.back()) hits += d > 0.f;
  }
  ASSERT_GT(hits, poses.size() * k.pixel_count() / 20);  // the box is in view
  for (const fs::path& other : {embedded, binary, dir / "box.obj"}) {
    const Scene scene = load_scene(other);
    EXPECT_EQ(scene.triangle_count(), reference.triangle_count()) << other;
    const RayCaster caster(scene, 2);
    for (std::size_t v = 0; v < poses.size(); ++v) {
      const std::vector<float> depth = caster.render(k, poses[v]).depth;
      std::size_t differ = 0;
      for (std::size_t i = 0; i < depth.size(); ++i) differ += depth[i] != ref_depth[v][i];
      EXPECT_EQ(differ, 0u) << other << " view " << v;
    }
  }
}
