// A sweep over the glTF 2.0, OBJ and PLY models of Debian's assimp-testmodels: each one either
// loads into a Scene that passes Scene::validate, or is rejected with a synthreg::Error whose
// message names the file. Nothing else may escape, and nothing may crash (the CI runs this
// under ASan + UBSan). The deliberately broken glTF models must be among the rejected ones,
// and two well-formed ones must load with the triangle counts of their JSON (counted with
// python3 from the accessor counts, summed over the mesh nodes of the default scene).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "synthreg/error.hpp"
#include "synthreg/scene.hpp"

namespace synthreg {
namespace {

namespace fs = std::filesystem;

const fs::path kModels = "/usr/share/assimp/models";

struct Outcome {
  fs::path path;
  bool loaded = false;
  std::size_t triangles = 0;
  std::size_t instances = 0;
  std::size_t textures = 0;
  std::string message;  ///< the Error's message, or what went wrong
  bool clean = true;    ///< false: something other than a proper synthreg::Error escaped
};

bool has_model_extension(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".gltf" || ext == ".glb" || ext == ".obj" || ext == ".ply";
}

std::vector<fs::path> model_files() {
  std::vector<fs::path> files;
  for (const char* folder : {"glTF2", "OBJ", "PLY"}) {
    const fs::path root = kModels / folder;
    std::error_code ec;
    if (!fs::is_directory(root, ec)) continue;
    for (const auto& entry : fs::recursive_directory_iterator(root))
      if (entry.is_regular_file() && has_model_extension(entry.path())) files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

Outcome try_load(const fs::path& path) {
  Outcome out;
  out.path = path;
  try {
    const Scene scene = load_scene(path);
    scene.validate(path.string());
    out.loaded = true;
    out.triangles = scene.triangle_count();
    out.instances = scene.instance_names.size();
    out.textures = scene.textures.size();
  } catch (const Error& e) {
    out.message = e.what();
    out.clean = !out.message.empty() && out.message.find(path.string()) != std::string::npos;
  } catch (const std::exception& e) {
    out.message = std::string("non-synthreg exception: ") + e.what();
    out.clean = false;
  } catch (...) {
    out.message = "unknown exception";
    out.clean = false;
  }
  return out;
}

/// Every model is loaded once, shared by the tests below.
const std::vector<Outcome>& outcomes() {
  static const std::vector<Outcome> all = [] {
    std::vector<Outcome> v;
    for (const fs::path& p : model_files()) v.push_back(try_load(p));
    return v;
  }();
  return all;
}

const Outcome* find(const fs::path& relative) {
  for (const Outcome& o : outcomes())
    if (o.path == kModels / relative) return &o;
  return nullptr;
}

bool have_models() {
  std::error_code ec;
  return fs::is_directory(kModels / "glTF2", ec) || fs::is_directory(kModels / "OBJ", ec) ||
         fs::is_directory(kModels / "PLY", ec);
}

TEST(AssimpModels, EveryFileLoadsOrIsRejectedWithItsName) {
  if (!have_models()) GTEST_SKIP() << kModels << " is not installed (Debian package assimp-testmodels)";
  ASSERT_FALSE(outcomes().empty());
  std::size_t loaded = 0;
  for (const Outcome& o : outcomes()) {
    const std::string rel = fs::relative(o.path, kModels).string();
    if (o.loaded) {
      ++loaded;
      std::cout << "  loaded    " << rel << ": " << o.triangles << " triangles, " << o.instances << " instances, " << o.textures
                << " textures\n";
    } else {
      std::cout << "  rejected  " << rel << ": " << o.message << "\n";
    }
    EXPECT_TRUE(o.clean) << rel << ": " << o.message;
  }
  std::cout << "  " << loaded << " of " << outcomes().size() << " files loaded\n";
  EXPECT_GT(loaded, 0u);
}

TEST(AssimpModels, DeliberatelyBrokenGltfModelsAreRejected) {
  if (!have_models()) GTEST_SKIP() << kModels << " is not installed";
  for (const char* folder : {"IncorrectVertexArrays", "IndexOutOfRange", "MissingBin", "SchemaFailures",
                             "BoxWithInfinites-glTF-Binary", "RecursiveNodes"}) {
    const fs::path dir = kModels / "glTF2" / folder;
    std::size_t covered = 0;
    for (const Outcome& o : outcomes()) {
      if (o.path.parent_path() != dir) continue;
      ++covered;
      EXPECT_FALSE(o.loaded) << o.path << " is broken on purpose but loaded";
      EXPECT_TRUE(o.clean) << o.path << ": " << o.message;
    }
    EXPECT_GT(covered, 0u) << "no model of " << dir << " was part of the sweep";
  }
}

TEST(AssimpModels, BrokenModelsAreRejectedForTheRightReason) {
  if (!have_models()) GTEST_SKIP() << kModels << " is not installed";
  const std::vector<std::pair<const char*, const char*>> expected = {
      {"glTF2/IndexOutOfRange/IndexOutOfRange.gltf", "out of range"},
      {"glTF2/IndexOutOfRange/AllIndicesOutOfRange.gltf", "out of range"},
      {"glTF2/MissingBin/BoxTextured.gltf", "not found"},
      {"glTF2/SchemaFailures/sceneWrongType.gltf", "'scene'"},
      {"glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "not finite"},
      {"glTF2/RecursiveNodes/RecursiveNodes.gltf", "cyclic"},
      {"glTF2/IncorrectVertexArrays/Cube.gltf", "extend past the end of buffer 0"},
      {"glTF2/draco/2CylinderEngine.gltf", "KHR_draco_mesh_compression"},
  };
  for (const auto& [relative, reason] : expected) {
    const Outcome* o = find(relative);
    if (o == nullptr) {
      ADD_FAILURE() << relative << " is missing from the sweep";
      continue;
    }
    EXPECT_FALSE(o->loaded) << relative;
    EXPECT_NE(o->message.find(reason), std::string::npos) << relative << ": " << o->message;
  }
}

TEST(AssimpModels, WellFormedModelsLoadWithTheirTriangleCounts) {
  if (!have_models()) GTEST_SKIP() << kModels << " is not installed";
  struct Expected {
    const char* path;
    std::size_t triangles;
    std::size_t instances;
    std::size_t textures;
  };
  // Triangle counts: the index accessor counts / 3 over the mesh nodes of scene 0 (python3 on
  // the JSON). 2CylinderEngine instances 29 meshes through 67 nodes.
  for (const Expected& e : {Expected{"glTF2/BoxTextured-glTF/BoxTextured.gltf", 12, 1, 1},
                            Expected{"glTF2/BoxTextured-glTF-Binary/BoxTextured.glb", 12, 1, 1},
                            Expected{"glTF2/BoxTextured-glTF-Embedded/BoxTextured.gltf", 12, 1, 1},
                            Expected{"glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb", 121496, 67, 0}}) {
    const Outcome* o = find(e.path);
    if (o == nullptr) {
      ADD_FAILURE() << e.path << " is missing from the sweep";
      continue;
    }
    ASSERT_TRUE(o->loaded) << e.path << ": " << o->message;
    EXPECT_EQ(o->triangles, e.triangles) << e.path;
    EXPECT_EQ(o->instances, e.instances) << e.path;
    EXPECT_EQ(o->textures, e.textures) << e.path;
  }
}

}  // namespace
}  // namespace synthreg
